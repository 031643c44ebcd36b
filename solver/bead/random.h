#pragma once
// The one random stream of a packing realisation. std::mt19937_64 is specified bit for bit by the
// C++ standard, but the <random> distributions are not (libstdc++ and libc++ turn the same engine
// output into different doubles), so every distribution used by the bead generator is written
// out here. Same seed, same build -> the same realisation, bit for bit.
#include <cstdint>
#include <random>

#include "solver/state/quat.h"
#include "solver/state/vec3.h"

namespace tetragel::bead {

class PackingRng {
 public:
  explicit PackingRng(std::uint64_t seed) : engine_(seed) {}

  // Uniform on [0, 1) with 53 random bits: the top 53 bits of one engine word times 2^-53.
  double uniform01();
  // Uniform on [lo, hi).
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform01(); }
  // Uniform on the unit sphere (Archimedes: z uniform on [-1, 1], azimuth uniform).
  Vec3 unit_vector();
  // Uniform in the spherical shell r_inner <= |x| < r_outer (r^3 uniform between the bounds).
  Vec3 point_in_shell(double r_inner, double r_outer);
  // Uniform on SO(3) (Haar measure), Shoemake's subgroup algorithm from three uniforms.
  Quat rotation();

 private:
  std::mt19937_64 engine_;
};

}  // namespace tetragel::bead
