#pragma once
// Unit quaternion (w, x, y, z) for rigid-body orientation: body frame -> space frame.
#include <cmath>

#include "solver/state/vec3.h"

namespace tetragel {

struct Quat {
  double w = 1.0;
  double x = 0.0;
  double y = 0.0;
  double z = 0.0;
};

constexpr Quat operator*(const Quat& a, const Quat& b) {
  return {a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z,
          a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
          a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x,
          a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w};
}

inline Quat normalized(const Quat& q) {
  const double n = std::sqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z);
  return {q.w / n, q.x / n, q.y / n, q.z / n};
}

// Rotates v from the body frame into the space frame.
constexpr Vec3 rotate(const Quat& q, const Vec3& v) {
  const Vec3 u{q.x, q.y, q.z};
  const Vec3 t = 2.0 * cross(u, v);
  return v + q.w * t + cross(u, t);
}

// The rotation by angle |phi| about phi/|phi| (exact exponential map).
inline Quat from_rotation_vector(const Vec3& phi) {
  const double angle = norm(phi);
  if (angle < 1e-300) return {};
  const double s = std::sin(0.5 * angle) / angle;
  return {std::cos(0.5 * angle), phi.x * s, phi.y * s, phi.z * s};
}

}  // namespace tetragel
