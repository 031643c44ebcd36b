#pragma once
// Reading a solver result file (docs/results.md) with the HDF5 C API: the root attributes and,
// for a bead run, the loading curve; separately (it is large), a bead run's time series. The
// orchestrator reads results only through this file; it does not link the solver's own HDF5 layer,
// so that the two stay independent readers of one documented format.
#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace tetragel::stats {

// A file that is not a complete result: missing, not HDF5, or lacking what its kind must hold.
class ResultFileError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct ResultFile {
  std::string kind;  // "bead" or "scene"
  std::string solver_version;
  nlohmann::json config;              // the resolved RUN.json or scene
  std::optional<std::uint64_t> seed;  // bead runs
  // Bead runs only (null for scenes).
  nlohmann::json derived, packing_stats, preparation;
  std::vector<double> curve_strain, curve_force;  // /curve/strain, /curve/force
};

// Throws ResultFileError naming the file and what is wrong.
ResultFile read_result_file(const std::filesystem::path& path);

// A bead run's /series (docs/results.md), every sample. Times are the simulated times: with
// rate-time similarity (derived.time_scale alpha) real time = alpha x time.
struct BeadSeries {
  std::vector<double> time_s, top_wall_z_m, bottom_wall_z_m, force_n, strain;
  std::vector<int> phase;  // 0 approach, 1 loading, 2 unloading, 3 hold
};
// Throws ResultFileError when the file is not a bead result or a series is missing or the series
// differ in length.
BeadSeries read_bead_series(const std::filesystem::path& path);

}  // namespace tetragel::stats
