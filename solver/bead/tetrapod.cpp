#include "solver/bead/tetrapod.h"

#include <cmath>

#include "solver/state/particles.h"

namespace tetragel::bead {

std::array<Vec3, 4> tetrapod_offsets(double circumradius) {
  return regular_tetrahedron(circumradius);
}

double tetrapod_solid_volume(const TetrapodGeometry& g) {
  const double r = g.sphere_radius;
  return 4.0 * (4.0 / 3.0) * M_PI * r * r * r;
}

std::array<Vec3, 4> tetrapod_sphere_centres(const TetrapodGeometry& g, const Vec3& centre,
                                            const Quat& q) {
  const std::array<Vec3, 4> body = tetrapod_offsets(g.circumradius);
  std::array<Vec3, 4> out{};
  for (int k = 0; k < 4; ++k) out[k] = centre + rotate(q, body[k]);
  return out;
}

Quat quat_from_axes(const Vec3& ex, const Vec3& ey, const Vec3& ez) {
  // Shepperd's method: pick the largest of the four squared components to divide by, so the
  // result is accurate for every rotation angle.
  const double m00 = ex.x, m01 = ey.x, m02 = ez.x;
  const double m10 = ex.y, m11 = ey.y, m12 = ez.y;
  const double m20 = ex.z, m21 = ey.z, m22 = ez.z;
  const double trace = m00 + m11 + m22;
  Quat q;
  if (trace >= m00 && trace >= m11 && trace >= m22) {
    const double s = 2.0 * std::sqrt(1.0 + trace);
    q = {0.25 * s, (m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s};
  } else if (m00 >= m11 && m00 >= m22) {
    const double s = 2.0 * std::sqrt(1.0 + m00 - m11 - m22);
    q = {(m21 - m12) / s, 0.25 * s, (m01 + m10) / s, (m02 + m20) / s};
  } else if (m11 >= m22) {
    const double s = 2.0 * std::sqrt(1.0 - m00 + m11 - m22);
    q = {(m02 - m20) / s, (m01 + m10) / s, 0.25 * s, (m12 + m21) / s};
  } else {
    const double s = 2.0 * std::sqrt(1.0 - m00 - m11 + m22);
    q = {(m10 - m01) / s, (m02 + m20) / s, (m12 + m21) / s, 0.25 * s};
  }
  if (q.w < 0.0) q = {-q.w, -q.x, -q.y, -q.z};
  return normalized(q);
}

}  // namespace tetragel::bead
