#pragma once
// Half Verlet list in CSR form, built from a cell grid, with the contact history of every pair
// stored beside its entry and carried across rebuilds by particle pair.
#include <cstdint>
#include <vector>

#include "solver/state/vec3.h"

namespace tetragel {

// State a contact carries from step to step. It is valid only while the contact persists:
// `epoch` is the force evaluation that last saw the pair in contact, so a contact that
// re-forms starts from zero without any pass resetting the entries of pairs that are apart.
// 64 bytes, aligned: one cache line, so a contact's history costs one line transfer.
// With a bond law (Maxwell) the pair loop writes the history of every bonded pair, touching or
// not, with the shear and rolling springs zeroed while apart, so `epoch` then means "bonded at the
// last evaluation" and the springs still restart from zero when a contact re-forms.
struct alignas(64) ContactHistory {
  Vec3 shear;               // tangential spring elongation [m]
  Vec3 rolling;             // rolling spring torque [N m]
  double bond = 0.0;        // bond-level state: the Maxwell element's spring elongation [m]
  std::uint64_t epoch = 0;  // last force evaluation in contact (0: never)

  // Called by a contact at evaluation `now`: forgets state from an earlier, broken contact.
  void touch(std::uint64_t now) {
    if (epoch + 1 != now) {
      shear = {};
      rolling = {};
      bond = 0.0;
    }
    epoch = now;
  }
  bool current(std::uint64_t now) const { return epoch == now; }
};
static_assert(sizeof(ContactHistory) == 64, "one cache line per contact");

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
  std::vector<std::uint32_t> owner_;  // i of entry k
  std::vector<ContactHistory> history_;

 private:
  // Work arrays of build(), kept so that rebuilding does not allocate. offsets, neighbors and
  // history hold the previous list's storage between builds (swapped in and out).
  struct BuildWork {
    std::vector<std::uint32_t> cell_start, cell_of, sorted, fill, partners;
    std::vector<std::uint32_t> offsets, neighbors;
    std::vector<ContactHistory> history;
  };
  BuildWork work_;
  std::vector<Vec3> built_at_;
  double skin_ = 0.0;
  std::size_t builds_ = 0;
};

}  // namespace tetragel
