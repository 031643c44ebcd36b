#include "orchestrator/recordings/analysis/relaxation.h"

#include <algorithm>
#include <cmath>

#include "orchestrator/recordings/analysis/least_squares.h"
#include "orchestrator/recordings/analysis/signal.h"

namespace tetragel::recordings {
namespace {

// At most this many points enter a relaxation fit: a 130 s hold at 500 Hz has 65,000, and
// equally spaced thinning keeps the early fast decay as well resolved as the late tail needs.
constexpr std::size_t kMaxFitPoints = 4000;

void thin(std::span<const double> t, std::span<const double> y, std::vector<double>& tx,
          std::vector<double>& ty) {
  const std::size_t stride = std::max<std::size_t>(1, t.size() / kMaxFitPoints);
  for (std::size_t i = 0; i < t.size(); i += stride) {
    tx.push_back(t[i]);
    ty.push_back(y[i]);
  }
}

// Where the probe stopped: the plateau's level (the median travel from the first sample within
// the tolerance to the hold's end) and the time the loading reached it, by a straight line
// through the loading samples of the 10 tolerances below the band. The first sample within the
// tolerance is up to a tolerance early, and on a mN bead the force still rises over that travel
// (2 um at 0.3 mm/s: 7 ms and several per cent of the force on the proof's 1.3 mm beads), which
// F(t0) would count and the hold then "relax" upwards. Without a usable line (too few samples,
// a probe not moving), the first sample within the tolerance.
std::size_t stop_index(std::span<const double> time, std::span<const double> travel,
                       std::size_t first, std::size_t end, double tolerance) {
  std::vector<double> plateau(travel.begin() + static_cast<std::ptrdiff_t>(first),
                              travel.begin() + static_cast<std::ptrdiff_t>(end) + 1);
  const double level = median(std::move(plateau));
  double n = 0.0, st = 0.0, sx = 0.0, stt = 0.0, stx = 0.0;
  for (std::size_t i = first; i-- > 0;) {
    if (travel[i] < level - 10.0 * tolerance) break;
    if (travel[i] > level - tolerance) continue;
    const double t = time[i] - time[first];
    n += 1.0;
    st += t;
    sx += travel[i];
    stt += t * t;
    stx += t * travel[i];
  }
  const double det = n * stt - st * st;
  if (n < 3.0 || !(det > 0.0)) return first;
  const double speed = (n * stx - st * sx) / det;
  if (!(speed > 0.0)) return first;
  const double at_stop = time[first] + (level - (sx - speed * st) / n) / speed;
  // The sample nearest the stop.
  std::size_t i = first;
  while (i < end && time[i] < at_stop) ++i;
  if (i > first && at_stop - time[i - 1] < time[i] - at_stop) --i;
  return i;
}

}  // namespace

std::optional<double> drop_time(std::span<const double> t, std::span<const double> f,
                                double fraction) {
  if (t.size() < 2 || t.size() != f.size()) return std::nullopt;
  const double f0 = f.front();
  const double drop = f0 - f.back();
  if (!(drop > 0.0)) return std::nullopt;
  const double level = f0 - fraction * drop;
  for (std::size_t i = 1; i < f.size(); ++i) {
    if (f[i] <= level) {
      const double w = (f[i - 1] - level) / (f[i - 1] - f[i]);
      return (t[i - 1] + w * (t[i] - t[i - 1])) - t.front();
    }
  }
  return std::nullopt;
}

std::optional<TwoTermExponential> fit_two_term_exponential(std::span<const double> time,
                                                           std::span<const double> ratio) {
  if (time.size() < 8) return std::nullopt;
  std::vector<double> t, y;
  thin(time, ratio, t, y);
  const double t0 = t.front();
  for (double& v : t) v -= t0;
  const double span = std::max(t.back(), 1e-9);
  const double c0 = y.back();
  std::optional<TwoTermExponential> best;
  // Two starts, since the split between fast and slow term is not unique from one guess.
  for (const double fast : {0.01, 0.05}) {
    const auto fit = levenberg_marquardt(
        [&](std::span<const double> p, std::vector<double>& r) {
          r.resize(t.size());
          const double tau1 = std::exp(p[2]), tau2 = std::exp(p[4]);
          for (std::size_t i = 0; i < t.size(); ++i) {
            r[i] = p[0] + p[1] * std::exp(-t[i] / tau1) + p[3] * std::exp(-t[i] / tau2) - y[i];
          }
        },
        {c0, 0.5 * (1.0 - c0), std::log(fast * span), 0.5 * (1.0 - c0), std::log(0.4 * span)});
    const auto& p = fit.parameters;
    TwoTermExponential out{
        p[0], p[1],           std::exp(p[2]),
        p[3], std::exp(p[4]), std::sqrt(fit.sum_of_squares / static_cast<double>(t.size()))};
    if (out.tau1_s > out.tau2_s) {
      std::swap(out.a1, out.a2);
      std::swap(out.tau1_s, out.tau2_s);
    }
    if (std::isfinite(out.rmse) && (!best || out.rmse < best->rmse)) best = out;
  }
  return best;
}

std::optional<StretchedExponential> fit_stretched_exponential(std::span<const double> time,
                                                              std::span<const double> ratio) {
  if (time.size() < 6) return std::nullopt;
  std::vector<double> t, y;
  thin(time, ratio, t, y);
  const double t0 = t.front();
  for (double& v : t) v -= t0;
  const double span = std::max(t.back(), 1e-9);
  // beta = 1 / (1 + exp(-q)) keeps 0 < beta < 1 without bounds in the solver.
  const auto beta_of = [](double q) { return 1.0 / (1.0 + std::exp(-q)); };
  const auto fit = levenberg_marquardt(
      [&](std::span<const double> p, std::vector<double>& r) {
        r.resize(t.size());
        const double tau = std::exp(p[1]), beta = beta_of(p[2]);
        for (std::size_t i = 0; i < t.size(); ++i) {
          r[i] = p[0] + (1.0 - p[0]) * std::exp(-std::pow(t[i] / tau, beta)) - y[i];
        }
      },
      {y.back(), std::log(0.2 * span), 0.85});
  const auto& p = fit.parameters;
  StretchedExponential out{p[0], std::exp(p[1]), beta_of(p[2]),
                           std::sqrt(fit.sum_of_squares / static_cast<double>(t.size()))};
  if (!std::isfinite(out.rmse)) return std::nullopt;
  return out;
}

std::optional<RelaxationMetrics> analyse_relaxation(std::span<const double> time,
                                                    std::span<const double> travel,
                                                    std::span<const double> force,
                                                    const RelaxationOptions& options) {
  if (time.size() < 10) return std::nullopt;
  // The raw travel, not a smoothed one: a running average reaches the plateau up to half a
  // window early, while the instrument's 1 um steps are well inside the tolerance.
  const std::span<const double> s = travel;
  const double top = *std::max_element(s.begin(), s.end());
  std::size_t start = 0;
  while (start < s.size() && s[start] < top - options.hold_tolerance_mm) ++start;
  // The hold ends where the probe leaves the plateau for good (some protocols unload after the
  // hold): the last sample within the tolerance. Not the first one below it: on a slow approach
  // the travel dwells on each 1 um step for many samples, and the instrument's noise flickers it
  // between two steps, so the first sample within the tolerance is often followed by one below.
  std::size_t end = s.size() - 1;
  while (end > start && s[end] < top - options.hold_tolerance_mm) --end;
  if (end <= start + 8) return std::nullopt;
  start = stop_index(time, s, start, end, options.hold_tolerance_mm);
  if (end <= start + 8) return std::nullopt;

  const std::vector<double> smooth =
      running_average(force.subspan(start, end - start + 1), options.window);
  const std::span<const double> t = time.subspan(start, end - start + 1);
  RelaxationMetrics m;
  m.hold_start_index = start;
  m.hold_start_time_s = time[start];
  m.hold_duration_s = time[end] - time[start];
  // F(t0): the mean of the hold's samples over its first t0_fraction (no loading sample enters).
  // A window in time, not in samples, so that a recording and a simulated series sampled 20 x
  // more coarsely on the real clock read the start of the same hold alike.
  double sum = 0.0;
  std::size_t count = 0;
  for (std::size_t i = 0; i < t.size(); ++i) {
    if (count > 0 && t[i] - t.front() > options.t0_fraction * m.hold_duration_s) break;
    sum += force[start + i];
    ++count;
  }
  m.peak_force_n = sum / static_cast<double>(count);
  if (!(m.peak_force_n > 0.0)) return std::nullopt;
  std::vector<double> ratio(smooth.size());
  for (std::size_t i = 0; i < smooth.size(); ++i) ratio[i] = smooth[i] / m.peak_force_n;
  ratio.front() = 1.0;  // F(t0) itself: the drop times count from it
  m.final_ratio = ratio.back();
  m.t50_s = drop_time(t, ratio, 0.5);
  m.t80_s = drop_time(t, ratio, 0.8);
  m.two_term = fit_two_term_exponential(t, ratio);
  m.stretched = fit_stretched_exponential(t, ratio);
  return m;
}

}  // namespace tetragel::recordings
