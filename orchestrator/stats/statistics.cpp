#include "orchestrator/stats/statistics.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>

namespace tetragel::stats {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// A strain as it appears in scalar names: 0.3 -> "0.3", 0.075 -> "0.075".
std::string strain_label(double strain) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%g", strain);
  return buffer;
}

// Snapshots are taken at the first sample past each requested strain (0.1 -> 0.10001...): name
// them by the requested strain (the config's output.snapshot_strains), so that realisations
// line up.
double nominal_snapshot_strain(const nlohmann::json& config, double strain) {
  std::vector<double> requested;
  if (config.is_object() && config.contains("output") && config["output"].is_object()) {
    const auto& output = config["output"];
    if (const auto it = output.find("snapshot_strains"); it != output.end() && it->is_array()) {
      for (const auto& v : *it) {
        if (v.is_number()) requested.push_back(v.get<double>());
      }
    }
  }
  double best = strain;
  double distance = std::numeric_limits<double>::infinity();
  for (double r : requested) {
    if (std::abs(r - strain) < distance) {
      distance = std::abs(r - strain);
      best = r;
    }
  }
  // More than a sample interval away: not one of the requested strains; keep the real one.
  return distance <= 0.01 ? best : strain;
}

void add_number(std::vector<std::pair<std::string, double>>& out, const nlohmann::json& object,
                const char* key, const std::string& name) {
  if (!object.is_object()) return;
  const auto it = object.find(key);
  if (it == object.end() || !it->is_number()) return;
  const double value = it->get<double>();
  if (std::isfinite(value)) out.emplace_back(name, value);
}

}  // namespace

Summary summarize(std::span<const double> values) {
  Summary out;
  double sum = 0.0;
  for (double v : values) {
    if (!std::isfinite(v)) continue;
    ++out.n;
    sum += v;
    out.min = out.min ? std::min(*out.min, v) : v;
    out.max = out.max ? std::max(*out.max, v) : v;
  }
  if (out.n == 0) return out;
  const double mean = sum / static_cast<double>(out.n);
  out.mean = mean;
  if (out.n < 2) return out;
  // Two passes: the sum of squared deviations from the mean, not E[x^2] - E[x]^2, which cancels
  // catastrophically for forces that differ in their fourth digit.
  double squares = 0.0;
  for (double v : values) {
    if (std::isfinite(v)) squares += (v - mean) * (v - mean);
  }
  out.s = std::sqrt(squares / static_cast<double>(out.n - 1));
  if (mean != 0.0) out.cv = *out.s / mean;
  return out;
}

StrainGrid StrainGrid::spanning(double start, double stop, double step) {
  if (!(step > 0.0) || !(stop >= start)) {
    throw std::invalid_argument("strain grid needs step > 0 and stop >= start");
  }
  StrainGrid grid;
  grid.start = start;
  grid.step = step;
  grid.points = static_cast<std::size_t>(std::floor((stop - start) / step + 1e-9)) + 1;
  return grid;
}

double interpolate(std::span<const double> x, std::span<const double> y, double at) {
  const std::size_t n = std::min(x.size(), y.size());
  if (n == 0) return kNaN;
  constexpr double kSnap = 1e-9;
  if (at < x[0] - kSnap || at > x[n - 1] + kSnap) return kNaN;
  const auto upper = std::lower_bound(x.begin(), x.begin() + static_cast<std::ptrdiff_t>(n), at);
  std::size_t hi = static_cast<std::size_t>(upper - x.begin());
  if (hi < n && std::abs(x[hi] - at) <= kSnap) return y[hi];
  if (hi > 0 && std::abs(x[hi - 1] - at) <= kSnap) return y[hi - 1];
  if (hi == 0 || hi >= n) return kNaN;
  const std::size_t lo = hi - 1;
  const double t = (at - x[lo]) / (x[hi] - x[lo]);
  return y[lo] + t * (y[hi] - y[lo]);
}

std::vector<double> resample(std::span<const double> x, std::span<const double> y,
                             const StrainGrid& grid) {
  std::vector<double> out(grid.points);
  for (std::size_t i = 0; i < grid.points; ++i) out[i] = interpolate(x, y, grid.strain(i));
  return out;
}

std::optional<double> hertz_reduced_modulus(std::span<const double> strain,
                                            std::span<const double> force, double diameter_m,
                                            double max_strain) {
  if (!(diameter_m > 0.0)) return std::nullopt;
  double fx = 0.0, xx = 0.0;
  std::size_t points = 0;
  for (std::size_t i = 0; i < strain.size() && i < force.size(); ++i) {
    if (!(strain[i] > 0.0) || strain[i] > max_strain + 1e-12 || !std::isfinite(force[i])) {
      continue;
    }
    const double x = std::pow(strain[i] * diameter_m, 1.5);
    fx += force[i] * x;
    xx += x * x;
    ++points;
  }
  if (points < 3 || xx <= 0.0) return std::nullopt;
  const double k = fx / xx;  // F = k H^{3/2}
  return 3.0 * k / std::sqrt(diameter_m);
}

std::vector<std::pair<std::string, double>> table4_scalars(const ResultFile& r) {
  std::vector<std::pair<std::string, double>> out;
  add_number(out, r.packing_stats, "n_tetrapods", "n_tetrapods");
  add_number(out, r.packing_stats, "n_water", "n_water");
  add_number(out, r.packing_stats, "alginate_mass_fraction", "alginate_mass_fraction");
  for (const char* key : {"force_at_0.2", "force_at_0.4", "force_at_0.5"}) {
    add_number(out, r.derived, key, key);
  }
  add_number(out, r.derived, "tar30", "tar30");
  add_number(out, r.derived, "poisson_apparent_7_5", "poisson_apparent_7_5");
  add_number(out, r.derived, "initial_height", "initial_height_m");
  add_number(out, r.derived, "max_strain_reached", "max_strain_reached");
  add_number(out, r.preparation, "bead_diameter", "bead_diameter_m");
  if (r.derived.is_object()) {
    if (const auto it = r.derived.find("initial_height");
        it != r.derived.end() && it->is_number()) {
      if (const auto y = hertz_reduced_modulus(r.curve_strain, r.curve_force, it->get<double>())) {
        out.emplace_back("reduced_modulus_apparent_pa", *y);
      }
    }
    if (const auto it = r.derived.find("ended_early"); it != r.derived.end() && it->is_string()) {
      out.emplace_back("ended_early", it->get<std::string>().empty() ? 0.0 : 1.0);
    }
    if (const auto it = r.derived.find("time_scale_check");
        it != r.derived.end() && it->is_object()) {
      add_number(out, *it, "min_wave_times", "time_scale_wave_times");
      if (const auto resolved = it->find("resolved");
          resolved != it->end() && resolved->is_boolean())
        out.emplace_back("time_scale_unresolved", resolved->get<bool>() ? 0.0 : 1.0);
    }
    if (const auto it = r.derived.find("contact_force_shares");
        it != r.derived.end() && it->is_array()) {
      for (const auto& share : *it) {
        if (!share.is_object() || !share.contains("strain") || !share["strain"].is_number()) {
          continue;
        }
        const std::string at =
            "_at_" + strain_label(nominal_snapshot_strain(r.config, share["strain"].get<double>()));
        add_number(out, share, "tetrapod_tetrapod", "contact_share_tt" + at);
        add_number(out, share, "tetrapod_water", "contact_share_tw" + at);
        add_number(out, share, "water_water", "contact_share_ww" + at);
      }
    }
  }
  return out;
}

bool same_rate(double a, double b) { return std::abs(a - b) <= 1e-9 * std::max(1.0, std::abs(b)); }

}  // namespace tetragel::stats
