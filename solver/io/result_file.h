#pragma once
// The HDF5 result of a scene run (layout in docs/results.md). Written under a temporary name
// and renamed into place last, so a file under the final name is always complete.
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "solver/engine/system.h"

namespace tetragel {

struct TimeSeries {
  std::size_t n_walls = 0;
  std::vector<double> time;
  std::vector<double> kinetic_energy;
  std::vector<double> potential_energy;
  std::vector<double> wall_work;
  std::vector<double> wall_force;     // T x W x 3, force on each wall
  std::vector<double> wall_position;  // T x W x 3, the wall's reference point
  void sample(const System& system);
  std::size_t size() const { return time.size(); }
};

// Writes `path` atomically: `path`.tmp.<pid>, then rename. Removes the temporary on failure.
void write_scene_result(const std::string& path, const System& system, const TimeSeries& series,
                        const nlohmann::json& config);

// Runs `write` on a temporary file next to `path` and renames it into place on success.
void write_atomically(const std::string& path, const std::function<void(const std::string&)>& write);

}  // namespace tetragel
