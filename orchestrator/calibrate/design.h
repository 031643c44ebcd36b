#pragma once
// Two-level full factorial designs (stage 1 of a calibration, paper §2.2.2) and the mapping
// between coded factor levels and natural parameter values.
//
// Coded level c in [-1, 1] and natural value v of a parameter with range [min, max]:
//   v = mid + c * half,  mid = (min + max) / 2,  half = (max - min) / 2.
// Runs are in standard (Yates) order: in run r (0-based) factor i is at +1 when bit i of r is set,
// so the first factor alternates fastest: (1), a, b, ab, c, ac, bc, abc, ...
#include <cstddef>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <span>
#include <string>
#include <vector>

namespace tetragel::calibrate {

// A calibrated parameter and its range in natural units (the unit is the caller's; Table 2).
// A log-scaled one is searched in log10 of its value (search_space below): for a range of decades,
// such as a permeability, where a linear design would put every start point in the top decade.
struct Parameter {
  std::string name;
  double min = 0.0;
  double max = 0.0;
  bool log_scale = false;
};
void to_json(nlohmann::json& j, const Parameter& p);
void from_json(const nlohmann::json& j, Parameter& p);

using Point = std::vector<double>;  // one value per parameter, in the parameters' order

// Throws std::invalid_argument unless there is at least one parameter, names are non-empty and
// unique, and every range is finite with min < max (and min > 0 when log-scaled).
void validate(std::span<const Parameter> parameters);

// The space the designs, the optimiser and the mid-range work in: a log-scaled parameter as
// [log10 min, log10 max], the others as they are (every parameter of the result is linear, so
// everything below applies to it unchanged). to_search / from_search map a value or a point
// between the two; from_search returns a log-scaled parameter's bounds exactly at the search
// space's bounds (the factorial's corners run at the bounds as given).
std::vector<Parameter> search_space(std::span<const Parameter> parameters);
double to_search(double natural, const Parameter& p);
double from_search(double search, const Parameter& p);
Point to_search(std::span<const double> natural, std::span<const Parameter> parameters);
Point from_search(std::span<const double> search, std::span<const Parameter> parameters);

double to_natural(double coded, const Parameter& p);
double to_coded(double natural, const Parameter& p);
Point to_natural(std::span<const double> coded, std::span<const Parameter> parameters);
Point to_coded(std::span<const double> natural, std::span<const Parameter> parameters);

struct FactorialDesign {
  std::vector<Parameter> parameters;
  std::vector<std::vector<double>> coded;  // run x factor, each -1 or +1
  std::vector<Point> natural;              // run x factor, each min or max

  std::size_t runs() const { return coded.size(); }
};

// The 2^k runs at the bounds in standard order; k <= 20 (a million runs is already absurd).
FactorialDesign full_factorial(std::span<const Parameter> parameters);

// The point with every parameter at mid-range (coded 0).
Point centre_point(std::span<const Parameter> parameters);

// The parameters still calibrated after screening, with the others fixed at mid-range (paper:
// s_eq,22 = s_eq,12 = 1.965). embed() maps a point of the active parameters to a full point in
// the original order; project() does the reverse.
struct Subspace {
  std::vector<Parameter> all;
  std::vector<std::size_t> active;  // indices into all, increasing
  Point full_values;                // length all.size(); fixed entries hold their mid-range

  std::vector<Parameter> active_parameters() const;
  Point embed(std::span<const double> active_point) const;
  Point project(std::span<const double> full_point) const;
};
// Throws std::invalid_argument if a name in `keep` is not a parameter.
Subspace fix_at_mid_range(std::span<const Parameter> all, std::span<const std::string> keep);

// A space-filling sample of n points: a seeded Latin hypercube with each point at the centre of
// its strata (deterministic for the seed; the start of a calibration with screening "none").
std::vector<Point> latin_hypercube(std::span<const Parameter> parameters, std::size_t n,
                                   std::uint64_t seed);

}  // namespace tetragel::calibrate
