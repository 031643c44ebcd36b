#pragma once
// Particle state as structure-of-arrays. Every sphere that takes part in contacts is a row of
// SphereArrays: first the free spheres (water meso-particles, or any single sphere of a scene),
// then the four member spheres of each tetrapod, body b owning rows first_member + 4b ... + 3.
// Only free spheres and tetrapod bodies are integrated; member rows are derived from their body.
#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include "solver/state/quat.h"
#include "solver/state/vec3.h"

namespace tetragel {

using SpeciesIndex = std::uint8_t;

inline double sphere_volume(double r) { return 4.0 / 3.0 * M_PI * r * r * r; }

struct SphereArrays {
  std::vector<Vec3> position;
  std::vector<Vec3> velocity;
  std::vector<Vec3> angular_velocity;
  std::vector<Vec3> force;
  std::vector<Vec3> torque;
  std::vector<double> radius;
  std::vector<double> mass;          // the sphere's own mass (body forces)
  std::vector<double> contact_mass;  // mass seen by a contact: own mass, or the whole tetrapod's
  std::vector<SpeciesIndex> species;
  // Spheres of the same rigid object never interact; free sphere i has group i, members of
  // tetrapod b share group first_member + b.
  std::vector<std::int32_t> group;

  std::size_t size() const { return position.size(); }
  void resize(std::size_t n);
};

// Rigid tetrapods: four equal spheres on a regular tetrahedron. Equal spheres on a regular
// tetrahedron have an isotropic inertia tensor, so one scalar moment of inertia describes all.
struct TetrapodArrays {
  std::vector<Vec3> position;  // centre of mass
  std::vector<Vec3> velocity;
  std::vector<Quat> orientation;       // body -> space
  std::vector<Vec3> angular_momentum;  // space frame
  std::vector<Vec3> force;
  std::vector<Vec3> torque;

  SpeciesIndex species = 0;
  double sphere_radius = 0.0;
  double circumradius = 0.0;
  double mass = 0.0;              // whole tetrapod
  double inertia = 0.0;           // isotropic moment of inertia about the centre of mass
  std::array<Vec3, 4> offsets{};  // body-frame sphere centres

  std::size_t size() const { return position.size(); }
  void resize(std::size_t n);
};

// Body-frame centres of four spheres on a regular tetrahedron of circumradius xi, centroid at the
// origin, first vertex on +z.
std::array<Vec3, 4> regular_tetrahedron(double circumradius);

// Moment of inertia of four spheres (mass m_sphere, radius r) on a regular tetrahedron of
// circumradius xi about any axis through the centroid: 4 (2/5 m r^2) + 8/3 m xi^2.
double tetrapod_inertia(double sphere_mass, double sphere_radius, double circumradius);

}  // namespace tetragel
