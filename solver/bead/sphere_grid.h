#pragma once
// A linked-cell grid of sphere centres over a cube, for the packing generator's overlap tests.
// Spheres can be added one at a time (random sequential insertion needs that); a query visits the
// cells that meet the bounding box of its contact range.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "solver/state/vec3.h"

namespace tetragel::bead {

class SphereGrid {
 public:
  // Covers the cube [-half_width, half_width]^3; cells are at least `min_cell_size` wide.
  // Points outside the cube are clamped into the border cells, which stays correct (only slower).
  SphereGrid(double half_width, double min_cell_size);

  void insert(const Vec3& centre, double radius);
  std::size_t size() const { return centre_.size(); }

  // True if a sphere (centre, radius) overlaps a stored sphere: centre distance strictly below
  // the sum of radii (touching is not overlapping).
  bool overlaps(const Vec3& centre, double radius) const;

 private:
  std::size_t cell_of(const Vec3& p) const;
  int axis_index(double coordinate) const;

  double half_width_;
  double cell_size_;
  int n_per_axis_;
  double max_radius_ = 0.0;
  std::vector<std::int32_t> head_;  // first sphere in each cell, or kEmpty
  std::vector<std::int32_t> next_;  // next sphere in the same cell, or kEmpty
  std::vector<Vec3> centre_;
  std::vector<double> radius_;
  static constexpr std::int32_t kEmpty = -1;
};

}  // namespace tetragel::bead
