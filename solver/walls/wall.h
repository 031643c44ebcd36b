#pragma once
// A rigid plane. Particles live on the side the normal points to. Its motion is prescribed
// (a protocol may change the velocity between steps); particle-wall contacts use the particle
// laws with the wall as a partner of infinite radius and mass.
#include <string>
#include <vector>

#include "solver/neighbor/neighbor_list.h"
#include "solver/state/vec3.h"

namespace tetragel {

struct Wall {
  std::string name;
  Vec3 point;     // a point on the plane [m]
  Vec3 normal;    // unit normal into the particle domain
  Vec3 velocity;  // [m/s]
  Vec3 force;     // force ON the wall by the particles, from the last force evaluation [N]
  // Contact history per sphere (walls are few, spheres many: a dense table is simplest).
  std::vector<ContactHistory> history;
  // Spheres that may touch the wall before the next neighbour rebuild, and where the wall was
  // when that list was made.
  std::vector<std::uint32_t> candidates;
  Vec3 point_at_build;
};

}  // namespace tetragel
