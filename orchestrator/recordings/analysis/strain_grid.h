#pragma once
// Force-strain curves on a common strain grid, the representation simulation envelopes use
// too (default 0.000-0.600 in steps of 0.005), so that recordings and realisations compare
// point by point.
#include <cstddef>
#include <optional>
#include <span>
#include <vector>

#include "orchestrator/recordings/analysis/signal.h"

namespace tetragel::recordings {

struct StrainGrid {
  double start = 0.0;
  double stop = 0.6;
  double step = 0.005;

  std::size_t size() const;
  double at(std::size_t i) const { return start + static_cast<double>(i) * step; }
  // Index of the grid point nearest to `strain`, nullopt when it lies off the grid.
  std::optional<std::size_t> index_of(double strain) const;
};

// The force at each grid point from a local straight-line fit of the samples within one step
// of it (a loading branch sampled at 500 Hz has several samples per point at slow rates and
// about two at 3 mm/s; the fit averages noise without the bias of a wider smoother: for
// F = a exp(b eps) with b = 6.55 its curvature error is ~2e-4 relative). nullopt where the
// samples do not straddle the point (beyond the end of the test). Samples need not be sorted.
std::vector<std::optional<double>> resample_to_grid(std::span<const double> strain,
                                                    std::span<const double> force_n,
                                                    const StrainGrid& grid);

// Replicate statistics per grid point: n counts the replicates that reach the point.
std::vector<Stats> replicate_statistics(
    const std::vector<std::vector<std::optional<double>>>& curves);

struct StrainWindow {
  double lo = 0.10;
  double hi = 0.50;
  bool contains(double strain) const;
};

// F = a exp(b eps), least squares on F (not on log F: like the paper's R^2, the fit weighs
// the large forces, which the exponential form describes well), started from the log-linear
// regression. R^2 = 1 - SSE/SST on F.
struct ExponentialFit {
  double a_n = 0.0;
  double b = 0.0;
  double r_squared = 0.0;
  std::size_t points = 0;
};

// Fits the points with strain in `window` and positive force; nullopt with fewer than three.
std::optional<ExponentialFit> fit_exponential(std::span<const double> strain,
                                              std::span<const double> force_n,
                                              const StrainWindow& window = {});
// The same on a grid curve.
std::optional<ExponentialFit> fit_exponential(const StrainGrid& grid,
                                              const std::vector<std::optional<double>>& force_n,
                                              const StrainWindow& window = {});

// RMSLE between two force curves on the same grid, over the grid points of `window` where
// both have a value:
//   standard (log1p):  sqrt(mean((ln(1 + F_a) - ln(1 + F_b))^2)), forces in N. For forces well
//                      below 1 N this is close to the RMSE in N, so its value depends on the
//                      force unit;
//   relative (log):    sqrt(mean((ln F_a - ln F_b)^2)), the RMS of the log ratio; unit-free
//                      and equally sensitive at small and large strain; needs F > 0.
// nullopt when no grid point of the window has both values (or, for the relative form, a
// force is not positive).
enum class RmsleForm { kLog1p, kRelative };
std::optional<double> rmsle(const StrainGrid& grid, const std::vector<std::optional<double>>& a,
                            const std::vector<std::optional<double>>& b, RmsleForm form,
                            const StrainWindow& window = {});
// The same on paired samples (a[i] against b[i]).
std::optional<double> rmsle(std::span<const double> a, std::span<const double> b, RmsleForm form);

}  // namespace tetragel::recordings
