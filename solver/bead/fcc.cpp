#include "solver/bead/fcc.h"

namespace tetragel::bead {

std::vector<Vec3> fcc_sites_in_ball(double spacing, double radius, const Vec3& shift) {
  std::vector<Vec3> sites;
  for_each_fcc_site(spacing, radius, shift, [&](const Vec3& p) { sites.push_back(p); });
  return sites;
}

}  // namespace tetragel::bead
