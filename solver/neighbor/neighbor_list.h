#pragma once
// Half Verlet list in CSR form, built from a cell grid, with the contact history of every pair
// stored beside its entry and carried across rebuilds by particle pair.
#include <cstdint>
#include <vector>

#include "solver/state/vec3.h"

namespace tetragel {

struct ContactHistory {
  Vec3 shear;         // tangential spring elongation [m]
  Vec3 rolling;       // rolling spring torque [N m]
  double bond = 0.0;  // slot for bond-level state of later laws (e.g. a Maxwell element) [N]
};

struct NeighborSettings {
  double skin = 0.0;  // [m]
};

class NeighborList {
 public:
  // reach_factor[si * n_species + sj] >= 1: a pair interacts up to reach_factor * (r_i + r_j).
  // Pairs with the same group never interact.
  void build(const std::vector<Vec3>& position, const std::vector<double>& radius,
             const std::vector<std::uint8_t>& species, const std::vector<std::int32_t>& group,
             const std::vector<double>& reach_factor, std::size_t n_species, double skin);

  // True when some sphere moved more than half the skin since the last build.
  bool needs_rebuild(const std::vector<Vec3>& position) const;

  std::size_t builds() const { return builds_; }
  std::size_t entries() const { return neighbors_.size(); }

  // CSR: the partners of i are neighbors[offsets[i] .. offsets[i+1]), all with j > i, sorted.
  std::vector<std::uint32_t> offsets_;
  std::vector<std::uint32_t> neighbors_;
  std::vector<ContactHistory> history_;
  std::vector<std::uint8_t> touching_;  // history_[k] holds state worth keeping

 private:
  std::vector<Vec3> built_at_;
  double skin_ = 0.0;
  std::size_t builds_ = 0;
};

}  // namespace tetragel
