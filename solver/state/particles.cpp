#include "solver/state/particles.h"

#include <cmath>

namespace tetragel {

void SphereArrays::resize(std::size_t n) {
  position.resize(n);
  velocity.resize(n);
  angular_velocity.resize(n);
  force.resize(n);
  torque.resize(n);
  radius.resize(n);
  mass.resize(n);
  contact_mass.resize(n);
  species.resize(n);
  group.resize(n);
}

void TetrapodArrays::resize(std::size_t n) {
  position.resize(n);
  velocity.resize(n);
  orientation.resize(n);
  angular_momentum.resize(n);
  force.resize(n);
  torque.resize(n);
}

std::array<Vec3, 4> regular_tetrahedron(double xi) {
  // Vertices of a regular tetrahedron inscribed in a sphere of radius xi: one at the pole, three
  // at polar angle acos(-1/3), 120 degrees apart.
  const double z_low = -xi / 3.0;
  const double rho = xi * std::sqrt(8.0) / 3.0;
  std::array<Vec3, 4> v{};
  v[0] = {0.0, 0.0, xi};
  for (int k = 0; k < 3; ++k) {
    const double phi = 2.0 * M_PI * k / 3.0;
    v[k + 1] = {rho * std::cos(phi), rho * std::sin(phi), z_low};
  }
  return v;
}

double tetrapod_inertia(double m, double r, double xi) {
  // For the four vertices, sum_k a_k a_k^T = (4/3) xi^2 I, so the point-mass part about any axis
  // is m (4 xi^2 - 4/3 xi^2) = 8/3 m xi^2.
  return 4.0 * (0.4 * m * r * r) + (8.0 / 3.0) * m * xi * xi;
}

}  // namespace tetragel
