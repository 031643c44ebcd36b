#pragma once
// The statistics of an ensemble of realisations: sample summaries, the force envelope on a
// strain grid, and the scalars of the paper's Table 4 taken from one result file.
#include <cstddef>
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "orchestrator/stats/result_reader.h"

namespace tetragel::stats {

// n, mean, sample standard deviation s (n - 1 in the denominator), CV = s / mean, min, max.
// Non-finite values are left out: they mark strains a realisation did not reach. mean, min and
// max need n >= 1; s and CV need n >= 2, and CV a non-zero mean.
struct Summary {
  std::size_t n = 0;
  std::optional<double> mean, s, cv, min, max;
};
Summary summarize(std::span<const double> values);

// A uniform strain grid; the default is 0.000, 0.005, ..., 0.600 (121 points).
struct StrainGrid {
  double start = 0.0;
  double step = 0.005;
  std::size_t points = 121;
  // Computed from the index, not accumulated, so that grid point 60 is 0.3 to the last bit of
  // 60 x 0.005.
  double strain(std::size_t i) const { return start + step * static_cast<double>(i); }
  // The grid from start to stop (inclusive) in steps of `step`.
  static StrainGrid spanning(double start, double stop, double step);
};

// Two rates [mm/s] are the same within 1e-9 relative (rates come back from JSON and SQLite).
bool same_rate(double a, double b);

// Linear interpolation of y(x) at `at`, x increasing; NaN outside [x.front(), x.back()] or where a
// neighbouring y is NaN. An `at` within 1e-9 of a node takes that node's value (grids written by
// accumulating a step differ from the exact multiples by a few ulps).
double interpolate(std::span<const double> x, std::span<const double> y, double at);

// y(x) on every grid point.
std::vector<double> resample(std::span<const double> x, std::span<const double> y,
                             const StrainGrid& grid);

// The apparent reduced modulus Y* from the Hertz law for a sphere between rigid plates (the
// paper's Eq. 4-5, F = (Y*/3) sqrt(d) H^{3/2}) fitted by least squares through the origin over
// 0 < strain <= max_strain, with H = strain x d. The simulation's strain starts at first contact,
// so the onset is not fitted (the recordings' analysis has to fit it). nullopt with fewer than 3
// points in the window.
std::optional<double> hertz_reduced_modulus(std::span<const double> strain,
                                            std::span<const double> force, double diameter_m,
                                            double max_strain = 0.075);

// The per-realisation scalars aggregated into the Table-4 statistics, by name:
//   n_tetrapods, n_water, alginate_mass_fraction     (packing_stats)
//   force_at_0.2, force_at_0.4, force_at_0.5 [N]      (derived)
//   tar30, poisson_apparent_7_5                       (derived)
//   reduced_modulus_apparent_pa                       (hertz_reduced_modulus over 7.5 % strain)
//   initial_height_m, max_strain_reached, ended_early (1 when the protocol stopped early)
//   bead_diameter_m                                   (preparation)
//   contact_share_{tt,tw,ww}_at_S                     (derived contact_force_shares at the
//                                                      snapshot strain S requested in the config)
//   time_scale_wave_times, time_scale_unresolved      (derived time_scale_check: a mechanism's
//                                                      shortest half-time in the bead's wave
//                                                      times, and 1 when the solver found it
//                                                      not resolved)
// Values the file does not have (null: a strain not reached) are left out.
std::vector<std::pair<std::string, double>> table4_scalars(const ResultFile& result);

}  // namespace tetragel::stats
