#pragma once
// Face-centred cubic lattice points inside a ball (step 1 of the packing, SPEC 2.3).
#include <cmath>
#include <stdexcept>
#include <vector>

#include "solver/state/vec3.h"

namespace tetragel::bead {

// Calls visit(site) for every site that fcc_sites_in_ball() returns, in the same order, without
// storing them (the lattice-spacing calibration counts sites many times).
template <typename Visit>
void for_each_fcc_site(double spacing, double radius, const Vec3& shift, Visit&& visit) {
  if (!(spacing > 0.0) || !(radius >= 0.0)) {
    throw std::invalid_argument("fcc lattice: spacing must be positive and radius >= 0");
  }
  // In units of half the cubic cell edge, fcc sites are the integer points (i, j, k) with i+j+k
  // even; their nearest neighbours (e.g. (1, 1, 0)) are sqrt(2) units away.
  const double unit = spacing / std::sqrt(2.0);
  const Vec3 origin = (2.0 * unit) * shift;
  const auto first = [&](double o) { return static_cast<int>(std::floor((-radius - o) / unit)); };
  const auto last = [&](double o) { return static_cast<int>(std::ceil((radius - o) / unit)); };
  const double r2 = radius * radius;
  for (int k = first(origin.z); k <= last(origin.z); ++k) {
    for (int j = first(origin.y); j <= last(origin.y); ++j) {
      for (int i = first(origin.x); i <= last(origin.x); ++i) {
        if (((i + j + k) & 1) != 0) continue;
        const Vec3 p = origin + Vec3{i * unit, j * unit, k * unit};
        if (norm2(p) <= r2) visit(p);
      }
    }
  }
}

// All sites of the fcc lattice with nearest-neighbour distance `spacing` (cubic cell edge
// a = spacing * sqrt(2), cube axes along x, y, z) whose distance from the origin is at most
// `radius`. One site sits at shift * a (shift in units of the cubic cell edge; zero puts a site
// at the centre of the ball). Ordered by z, then y, then x (a fixed order, so the output is
// reproducible); about 4 (4/3) pi radius^3 / a^3 sites.
std::vector<Vec3> fcc_sites_in_ball(double spacing, double radius, const Vec3& shift = {});

}  // namespace tetragel::bead
