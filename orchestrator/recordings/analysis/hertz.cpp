#include "orchestrator/recordings/analysis/hertz.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace tetragel::recordings {
namespace {

// Least squares of F = c + k max(0, s - onset)^{3/2} over [lo, hi] for a given onset: c (a
// residual baseline offset) and k have a closed form, the sum of squares follows. With
// `with_offset` false, c = 0.
struct OnsetFit {
  double c = 0.0;  // N
  double k = 0.0;  // N / mm^{3/2}
  double sse = std::numeric_limits<double>::infinity();
};

OnsetFit fit_k(std::span<const double> s, std::span<const double> f, std::size_t lo, std::size_t hi,
               double onset, bool with_offset) {
  double n = 0.0, sx = 0.0, sy = 0.0, sxx = 0.0, sxy = 0.0, syy = 0.0;
  for (std::size_t i = lo; i <= hi; ++i) {
    const double h = s[i] - onset;
    const double x = h > 0.0 ? h * std::sqrt(h) : 0.0;
    n += 1.0;
    sx += x;
    sy += f[i];
    sxx += x * x;
    sxy += x * f[i];
    syy += f[i] * f[i];
  }
  if (sxx <= 0.0) return {};
  if (!with_offset) {
    const double k = sxy / sxx;
    return {0.0, k, std::max(0.0, syy - k * sxy)};
  }
  const double det = n * sxx - sx * sx;
  if (det <= 0.0) return {};
  const double c = (sy * sxx - sx * sxy) / det;
  const double k = (n * sxy - sx * sy) / det;
  return {c, k, std::max(0.0, syy - c * sy - k * sxy)};
}

// The onset in [a, b] that minimises the sum of squares: a grid brackets the minimum (the sum
// of squares is not unimodal in general, noise makes shallow local minima), golden-section
// search refines it.
double best_onset(std::span<const double> s, std::span<const double> f, std::size_t lo,
                  std::size_t hi, double a, double b) {
  const auto sse = [&](double onset) { return fit_k(s, f, lo, hi, onset, true).sse; };
  constexpr int kGrid = 60;
  double best = a;
  double best_sse = std::numeric_limits<double>::infinity();
  const double dx = (b - a) / kGrid;
  for (int g = 0; g <= kGrid; ++g) {
    const double onset = a + g * dx;
    const double value = sse(onset);
    if (value < best_sse) {
      best_sse = value;
      best = onset;
    }
  }
  double left = std::max(a, best - dx), right = std::min(b, best + dx);
  const double ratio = (std::sqrt(5.0) - 1.0) / 2.0;
  double c = right - ratio * (right - left), d = left + ratio * (right - left);
  double fc = sse(c), fd = sse(d);
  for (int iteration = 0; iteration < 40; ++iteration) {
    if (fc < fd) {
      right = d;
      d = c;
      fd = fc;
      c = right - ratio * (right - left);
      fc = sse(c);
    } else {
      left = c;
      c = d;
      fc = fd;
      d = left + ratio * (right - left);
      fd = sse(d);
    }
  }
  const double refined = 0.5 * (left + right);
  return sse(refined) <= best_sse ? refined : best;
}

// Last index in [from, n) whose travel does not exceed `limit` (travel grows on the loading
// branch up to smoothing noise, so a forward scan is enough); nullopt when the branch ends
// before `limit`.
std::optional<std::size_t> last_below(std::span<const double> s, std::size_t from, double limit) {
  for (std::size_t i = from; i < s.size(); ++i) {
    if (s[i] > limit) {
      if (i == 0) return std::nullopt;
      return i - 1;
    }
  }
  return std::nullopt;
}

}  // namespace

double hertz_force(double reduced_modulus_pa, double diameter_m, double compression_m) {
  if (compression_m <= 0.0) return 0.0;
  return reduced_modulus_pa / 3.0 * std::sqrt(diameter_m) * compression_m *
         std::sqrt(compression_m);
}

double reduced_modulus(double youngs_modulus_pa, double poisson_ratio) {
  return youngs_modulus_pa / (1.0 - poisson_ratio * poisson_ratio);
}

double youngs_modulus(double reduced_modulus_pa, double poisson_ratio) {
  return reduced_modulus_pa * (1.0 - poisson_ratio * poisson_ratio);
}

std::optional<HertzFit> fit_hertz(std::span<const double> s, std::span<const double> f,
                                  std::size_t trigger,
                                  const std::function<double(double)>& diameter_at,
                                  const HertzOptions& options) {
  if (s.size() != f.size() || trigger >= s.size()) return std::nullopt;
  const double trigger_travel = s[trigger];
  const double d_trigger = diameter_at(trigger_travel);

  std::size_t lo = trigger;
  if (options.free_onset) {
    const double bound = trigger_travel - options.onset_search_strain * d_trigger;
    while (lo > 0 && s[lo - 1] >= bound) --lo;
  }
  const double search_from = s[lo];

  double anchor = trigger_travel;
  if (options.free_onset) {
    const auto pre_hi =
        last_below(s, trigger, trigger_travel + options.preliminary_window_strain * d_trigger);
    if (!pre_hi || *pre_hi <= lo + 2) return std::nullopt;
    anchor = best_onset(s, f, lo, *pre_hi, search_from, trigger_travel);
  }
  const double d_anchor = diameter_at(anchor);

  std::optional<HertzFit> best;
  const int steps = static_cast<int>(std::floor(
      (options.max_window_strain - options.min_window_strain) / options.window_step_strain + 1e-9));
  for (int step = 0; step <= steps; ++step) {
    const double window = options.min_window_strain + step * options.window_step_strain;
    const auto hi = last_below(s, trigger, anchor + window * d_anchor);
    if (!hi) break;
    const double onset = options.free_onset ? best_onset(s, f, lo, *hi, search_from, trigger_travel)
                                            : trigger_travel;
    const OnsetFit fit = fit_k(s, f, lo, *hi, onset, options.free_onset);
    double sse = 0.0;
    std::size_t in_contact = 0;
    for (std::size_t i = lo; i <= *hi; ++i) {
      const double h = s[i] - onset;
      if (h <= 0.0) continue;
      const double r = f[i] - fit.c - fit.k * h * std::sqrt(h);
      sse += r * r;
      ++in_contact;
    }
    const std::size_t parameters = options.free_onset ? 3 : 1;
    if (in_contact <= parameters + 2) continue;
    const double rmse = std::sqrt(sse / static_cast<double>(in_contact - parameters));
    if (!best || rmse < best->rmse_n) {
      const double d = diameter_at(onset);
      // k [N/mm^1.5] = (Y*/3) sqrt(d) with d in mm and Y* in N/mm^2 = MPa.
      best =
          HertzFit{onset,      d,    3.0 * fit.k / std::sqrt(d) * 1e6, (s[*hi] - onset) / d, rmse,
                   in_contact, fit.c};
    }
  }
  return best;
}

}  // namespace tetragel::recordings
