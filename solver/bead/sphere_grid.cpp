#include "solver/bead/sphere_grid.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace tetragel::bead {

SphereGrid::SphereGrid(double half_width, double min_cell_size) : half_width_(half_width) {
  if (!(half_width > 0.0) || !(min_cell_size > 0.0)) {
    throw std::invalid_argument("SphereGrid: half_width and min_cell_size must be positive");
  }
  n_per_axis_ = std::max(1, static_cast<int>(std::floor(2.0 * half_width / min_cell_size)));
  cell_size_ = 2.0 * half_width / n_per_axis_;
  const auto n = static_cast<std::size_t>(n_per_axis_);
  head_.assign(n * n * n, kEmpty);
}

int SphereGrid::axis_index(double coordinate) const {
  const int i = static_cast<int>(std::floor((coordinate + half_width_) / cell_size_));
  return std::clamp(i, 0, n_per_axis_ - 1);
}

std::size_t SphereGrid::cell_of(const Vec3& p) const {
  const auto n = static_cast<std::size_t>(n_per_axis_);
  return (static_cast<std::size_t>(axis_index(p.z)) * n +
          static_cast<std::size_t>(axis_index(p.y))) *
             n +
         static_cast<std::size_t>(axis_index(p.x));
}

void SphereGrid::insert(const Vec3& centre, double radius) {
  const std::size_t cell = cell_of(centre);
  const auto id = static_cast<std::int32_t>(centre_.size());
  centre_.push_back(centre);
  radius_.push_back(radius);
  next_.push_back(head_[cell]);
  head_[cell] = id;
  max_radius_ = std::max(max_radius_, radius);
}

bool SphereGrid::overlaps(const Vec3& centre, double radius) const {
  // Visit exactly the cells that meet the bounding box of the contact range, so any cell size
  // is correct; the size only trades cells visited against spheres tested per cell.
  const double reach_max = radius + max_radius_;
  const int x0 = axis_index(centre.x - reach_max), x1 = axis_index(centre.x + reach_max);
  const int y0 = axis_index(centre.y - reach_max), y1 = axis_index(centre.y + reach_max);
  const int z0 = axis_index(centre.z - reach_max), z1 = axis_index(centre.z + reach_max);
  const auto n = static_cast<std::size_t>(n_per_axis_);
  for (int z = z0; z <= z1; ++z) {
    for (int y = y0; y <= y1; ++y) {
      const std::size_t row = (static_cast<std::size_t>(z) * n + static_cast<std::size_t>(y)) * n;
      for (int x = x0; x <= x1; ++x) {
        for (std::int32_t s = head_[row + static_cast<std::size_t>(x)]; s != kEmpty; s = next_[s]) {
          const double reach = radius + radius_[s];
          if (norm2(centre_[s] - centre) < reach * reach) return true;
        }
      }
    }
  }
  return false;
}

}  // namespace tetragel::bead
