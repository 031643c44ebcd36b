#include "solver/bead/random.h"

#include <algorithm>
#include <cmath>

namespace tetragel::bead {

double PackingRng::uniform01() {
  constexpr double kTwoToMinus53 = 1.0 / 9007199254740992.0;
  return static_cast<double>(engine_() >> 11) * kTwoToMinus53;
}

Vec3 PackingRng::unit_vector() {
  const double z = 2.0 * uniform01() - 1.0;
  const double phi = 2.0 * M_PI * uniform01();
  const double rho = std::sqrt(std::max(0.0, 1.0 - z * z));
  return {rho * std::cos(phi), rho * std::sin(phi), z};
}

Vec3 PackingRng::point_in_shell(double r_inner, double r_outer) {
  const double lo3 = r_inner * r_inner * r_inner;
  const double hi3 = r_outer * r_outer * r_outer;
  const double r = std::cbrt(lo3 + (hi3 - lo3) * uniform01());
  return r * unit_vector();
}

Quat PackingRng::rotation() {
  // Shoemake (Graphics Gems III, 1992): q = (sqrt(1-u1) sin 2pi u2, sqrt(1-u1) cos 2pi u2,
  // sqrt(u1) sin 2pi u3, sqrt(u1) cos 2pi u3) is uniform on the unit 3-sphere, hence Haar on SO(3).
  const double u1 = uniform01();
  const double u2 = uniform01();
  const double u3 = uniform01();
  const double a = std::sqrt(1.0 - u1);
  const double b = std::sqrt(u1);
  const double t2 = 2.0 * M_PI * u2;
  const double t3 = 2.0 * M_PI * u3;
  return {b * std::cos(t3), a * std::sin(t2), a * std::cos(t2), b * std::sin(t3)};
}

}  // namespace tetragel::bead
