#include "solver/neighbor/neighbor_list.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace tetragel {

void NeighborList::build(const std::vector<Vec3>& pos, const std::vector<double>& radius,
                         const std::vector<std::uint8_t>& species,
                         const std::vector<std::int32_t>& group,
                         const std::vector<double>& reach_factor, std::size_t n_species,
                         double skin) {
  const std::size_t n = pos.size();
  skin_ = skin;
  ++builds_;
  double max_radius = 0.0;
  for (double r : radius) max_radius = std::max(max_radius, r);
  double max_factor = 1.0;
  for (double f : reach_factor) max_factor = std::max(max_factor, f);
  const double cell = 2.0 * max_radius * max_factor + skin;

  Vec3 lo{1e300, 1e300, 1e300};
  Vec3 hi{-1e300, -1e300, -1e300};
  for (const Vec3& p : pos) {
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
      throw std::runtime_error("neighbour build: a particle position is not finite");
    lo = {std::min(lo.x, p.x), std::min(lo.y, p.y), std::min(lo.z, p.z)};
    hi = {std::max(hi.x, p.x), std::max(hi.y, p.y), std::max(hi.z, p.z)};
  }
  auto cells_along = [&](double extent) {
    return static_cast<long>(std::min(std::floor(extent / cell) + 1.0, 1024.0));
  };
  const long nx = n ? cells_along(hi.x - lo.x) : 1;
  const long ny = n ? cells_along(hi.y - lo.y) : 1;
  const long nz = n ? cells_along(hi.z - lo.z) : 1;
  // Cells may be larger than `cell` when the extent is capped; they are never smaller.
  const double cx = std::max(cell, (hi.x - lo.x) / static_cast<double>(nx));
  const double cy = std::max(cell, (hi.y - lo.y) / static_cast<double>(ny));
  const double cz = std::max(cell, (hi.z - lo.z) / static_cast<double>(nz));
  auto index_of = [&](const Vec3& p, long& ix, long& iy, long& iz) {
    ix = std::min(static_cast<long>((p.x - lo.x) / cx), nx - 1);
    iy = std::min(static_cast<long>((p.y - lo.y) / cy), ny - 1);
    iz = std::min(static_cast<long>((p.z - lo.z) / cz), nz - 1);
  };

  // Counting sort of spheres by cell. The work arrays are members, reused from build to build:
  // a rebuild allocates (and page-faults) nothing once the sizes have settled.
  const std::size_t ncells = static_cast<std::size_t>(nx * ny * nz);
  std::vector<std::uint32_t>& cell_start = work_.cell_start;
  std::vector<std::uint32_t>& cell_of = work_.cell_of;
  std::vector<std::uint32_t>& sorted = work_.sorted;
  cell_start.assign(ncells + 1, 0);
  cell_of.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    long ix, iy, iz;
    index_of(pos[i], ix, iy, iz);
    cell_of[i] = static_cast<std::uint32_t>((iz * ny + iy) * nx + ix);
    ++cell_start[cell_of[i] + 1];
  }
  for (std::size_t c = 0; c < ncells; ++c) cell_start[c + 1] += cell_start[c];
  sorted.resize(n);
  {
    std::vector<std::uint32_t>& fill = work_.fill;
    fill.assign(cell_start.begin(), cell_start.end() - 1);
    for (std::size_t i = 0; i < n; ++i) sorted[fill[cell_of[i]]++] = static_cast<std::uint32_t>(i);
  }

  std::vector<std::uint32_t>& new_offsets = work_.offsets;
  std::vector<std::uint32_t>& new_neighbors = work_.neighbors;
  new_offsets.assign(n + 1, 0);
  new_neighbors.clear();
  new_neighbors.reserve(neighbors_.size() + neighbors_.size() / 8 + n);
  std::vector<std::uint32_t>& partners = work_.partners;
  for (std::size_t i = 0; i < n; ++i) {
    long ix, iy, iz;
    index_of(pos[i], ix, iy, iz);
    partners.clear();
    for (long dz = -1; dz <= 1; ++dz) {
      const long jz = iz + dz;
      if (jz < 0 || jz >= nz) continue;
      for (long dy = -1; dy <= 1; ++dy) {
        const long jy = iy + dy;
        if (jy < 0 || jy >= ny) continue;
        for (long dx = -1; dx <= 1; ++dx) {
          const long jx = ix + dx;
          if (jx < 0 || jx >= nx) continue;
          const std::size_t c = static_cast<std::size_t>((jz * ny + jy) * nx + jx);
          for (std::uint32_t s = cell_start[c]; s < cell_start[c + 1]; ++s) {
            const std::uint32_t j = sorted[s];
            if (j <= i || group[j] == group[i]) continue;
            const double reach =
                reach_factor[species[i] * n_species + species[j]] * (radius[i] + radius[j]) + skin;
            if (norm2(pos[i] - pos[j]) < reach * reach) partners.push_back(j);
          }
        }
      }
    }
    std::sort(partners.begin(), partners.end());
    new_neighbors.insert(new_neighbors.end(), partners.begin(), partners.end());
    new_offsets[i + 1] = static_cast<std::uint32_t>(new_neighbors.size());
  }

  // Carry history across: both old and new partner lists of i are sorted, so merge them. Every
  // new entry is written (carried or fresh), so the reused buffer needs no clearing.
  std::vector<ContactHistory>& new_history = work_.history;
  new_history.reserve(new_neighbors.size() + new_neighbors.size() / 8);
  new_history.resize(new_neighbors.size());
  const bool carry = offsets_.size() == n + 1;
  for (std::size_t i = 0; i < n; ++i) {
    std::uint32_t a = carry ? offsets_[i] : 0;
    const std::uint32_t a_end = carry ? offsets_[i + 1] : 0;
    for (std::uint32_t b = new_offsets[i]; b < new_offsets[i + 1]; ++b) {
      while (a < a_end && neighbors_[a] < new_neighbors[b]) ++a;
      new_history[b] =
          a < a_end && neighbors_[a] == new_neighbors[b] ? history_[a] : ContactHistory{};
    }
  }
  offsets_.swap(new_offsets);
  neighbors_.swap(new_neighbors);
  history_.swap(new_history);
  owner_.resize(neighbors_.size());
  for (std::size_t i = 0; i < n; ++i)
    for (std::uint32_t k = offsets_[i]; k < offsets_[i + 1]; ++k)
      owner_[k] = static_cast<std::uint32_t>(i);
  built_at_ = pos;
}

bool NeighborList::needs_rebuild(const std::vector<Vec3>& pos) const {
  if (built_at_.size() != pos.size()) return true;
  const double limit2 = 0.25 * skin_ * skin_;
  for (std::size_t i = 0; i < pos.size(); ++i)
    if (norm2(pos[i] - built_at_[i]) > limit2) return true;
  return false;
}

}  // namespace tetragel
