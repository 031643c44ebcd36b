#pragma once
// Small numerical helpers shared by the analysis steps.
#include <cstddef>
#include <optional>
#include <span>
#include <vector>

namespace tetragel::recordings {

// Centred running average over `window` samples (an odd window is centred exactly; an even
// one has one sample more before than after). Near the ends the window shrinks to the
// samples that exist, so the output has the input's length and no padding values.
std::vector<double> running_average(std::span<const double> values, std::size_t window);

double median(std::vector<double> values);

// Sample statistics: mean, standard deviation s (n - 1 in the denominator), CV = s / mean,
// and the range; mean, min and max are meaningful for n >= 1.
struct Stats {
  std::size_t n = 0;
  double mean = 0.0;
  double min = 0.0;
  double max = 0.0;
  std::optional<double> s;   // needs n >= 2
  std::optional<double> cv;  // needs n >= 2 and mean != 0
};
Stats describe(std::span<const double> values);

// Linear interpolation in a table with strictly increasing x; nullopt outside [x.front(),
// x.back()].
std::optional<double> interpolate(std::span<const double> x, std::span<const double> y, double at);

// Trapezoidal integral of y dx over consecutive samples (x need not be monotonic: a
// loading-unloading path integrates each segment with its own sign).
double trapezoid(std::span<const double> x, std::span<const double> y);

}  // namespace tetragel::recordings
