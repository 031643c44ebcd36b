// Time integration: velocity Verlet (kick-drift-kick) for translation; for the rigid tetrapods,
// whose inertia is isotropic, the angular momentum is kicked by the torque and the orientation
// advanced by the exact rotation exp(omega dt), so a free tetrapod conserves L and its energy.
#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "solver/engine/system.h"

namespace tetragel {

namespace {
std::vector<double> reach_factors(const System& s) {
  std::vector<double> f(s.pair.size());
  for (std::size_t k = 0; k < f.size(); ++k)
    f[k] = s.models.cohesion == contact::CohesionKind::kNone ? 1.0 : s.pair[k].reach_factor;
  return f;
}

bool finite(const Vec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }
}  // namespace

void System::initialise() {
  for (Wall& w : walls) {
    w.history.assign(spheres.size(), ContactHistory{});
    w.touching.assign(spheres.size(), 0);
  }
  update_members();
  neighbors.build(spheres.position, spheres.radius, spheres.species, spheres.group,
                  reach_factors(*this), n_species, skin);
  compute_forces();
  reduce_members();
}

void System::update_members() {
  TetrapodArrays& t = tetrapods;
  for (std::size_t b = 0; b < t.size(); ++b) {
    const Vec3 omega = t.angular_momentum[b] * (1.0 / t.inertia);
    for (std::size_t k = 0; k < 4; ++k) {
      const std::size_t m = n_free + 4 * b + k;
      const Vec3 arm = rotate(t.orientation[b], t.offsets[k]);
      spheres.position[m] = t.position[b] + arm;
      spheres.velocity[m] = t.velocity[b] + cross(omega, arm);
      spheres.angular_velocity[m] = omega;
    }
  }
}

void System::reduce_members() {
  TetrapodArrays& t = tetrapods;
  for (std::size_t b = 0; b < t.size(); ++b) {
    Vec3 f{};
    Vec3 tq{};
    for (std::size_t k = 0; k < 4; ++k) {
      const std::size_t m = n_free + 4 * b + k;
      f += spheres.force[m];
      tq += cross(spheres.position[m] - t.position[b], spheres.force[m]) + spheres.torque[m];
    }
    t.force[b] = f;
    t.torque[b] = tq;
  }
}

void System::half_kick() {
  const double h = 0.5 * dt;
  for (std::size_t i = 0; i < n_free; ++i) {
    const double m = spheres.mass[i];
    const double r = spheres.radius[i];
    spheres.velocity[i] += spheres.force[i] * (h / m);
    spheres.angular_velocity[i] += spheres.torque[i] * (h / (0.4 * m * r * r));
  }
  TetrapodArrays& t = tetrapods;
  for (std::size_t b = 0; b < t.size(); ++b) {
    t.velocity[b] += t.force[b] * (h / t.mass);
    t.angular_momentum[b] += t.torque[b] * h;
  }
}

void System::drift() {
  for (std::size_t i = 0; i < n_free; ++i) spheres.position[i] += spheres.velocity[i] * dt;
  TetrapodArrays& t = tetrapods;
  for (std::size_t b = 0; b < t.size(); ++b) {
    t.position[b] += t.velocity[b] * dt;
    const Vec3 omega = t.angular_momentum[b] * (1.0 / t.inertia);
    t.orientation[b] = normalized(from_rotation_vector(omega * dt) * t.orientation[b]);
  }
  for (Wall& w : walls) w.point += w.velocity * dt;
}

void System::step() {
  // Work of the walls on the particles, trapezoidal in time: half with the old forces...
  for (const Wall& w : walls) wall_work_ -= 0.5 * dt * dot(w.force, w.velocity);
  half_kick();
  drift();
  update_members();
  if (neighbors.needs_rebuild(spheres.position))
    neighbors.build(spheres.position, spheres.radius, spheres.species, spheres.group,
                    reach_factors(*this), n_species, skin);
  compute_forces();
  reduce_members();
  half_kick();
  // ... and half with the new ones.
  for (const Wall& w : walls) wall_work_ -= 0.5 * dt * dot(w.force, w.velocity);
  time += dt;
  ++step_count;
}

Energies System::energies() const {
  Energies e;
  const SphereArrays& sp = spheres;
  for (std::size_t i = 0; i < n_free; ++i) {
    const double m = sp.mass[i];
    const double r = sp.radius[i];
    e.kinetic_translational += 0.5 * m * norm2(sp.velocity[i]);
    e.kinetic_rotational += 0.5 * 0.4 * m * r * r * norm2(sp.angular_velocity[i]);
  }
  const TetrapodArrays& t = tetrapods;
  for (std::size_t b = 0; b < t.size(); ++b) {
    e.kinetic_translational += 0.5 * t.mass * norm2(t.velocity[b]);
    e.kinetic_rotational += 0.5 * norm2(t.angular_momentum[b]) / t.inertia;
  }
  const bool cohesion = models.cohesion != contact::CohesionKind::kNone;
  auto springs = [&](const ContactHistory& h, double kt, double reff) {
    double u = 0.0;
    if (models.tangential == contact::TangentialKind::kHistory) u += 0.5 * kt * norm2(h.shear);
    if (models.rolling == contact::RollingKind::kEpsd2 && kt > 0.0)
      u += 0.5 * norm2(h.rolling) / (kt * reff * reff);
    return u;
  };
  for (std::size_t i = 0; i < sp.size(); ++i) {
    for (std::uint32_t k = neighbors.offsets_[i]; k < neighbors.offsets_[i + 1]; ++k) {
      const std::uint32_t j = neighbors.neighbors_[k];
      const PairConstants& pc = pair[sp.species[i] * n_species + sp.species[j]];
      const double r = norm(sp.position[i] - sp.position[j]);
      const double rsum = sp.radius[i] + sp.radius[j];
      const double dn = rsum - r;
      if (dn > 0.0) {
        const double reff = sp.radius[i] * sp.radius[j] / rsum;
        e.elastic += contact::hertz_energy(pc.hertz, dn, reff);
        const double kt = 8.0 * pc.hertz.effective_shear * std::sqrt(reff * dn);
        e.spring += springs(neighbors.history_[k], kt, reff);
      }
      if (cohesion && pc.cohesive) e.cohesion += contact::cohesion_energy(pc.cohesion, r, 0.5 * rsum);
    }
  }
  for (const Wall& w : walls) {
    for (std::size_t i = 0; i < sp.size(); ++i) {
      const double dn = sp.radius[i] - dot(sp.position[i] - w.point, w.normal);
      if (dn <= 0.0) continue;
      const PairConstants& pc = wall_pair[sp.species[i]];
      e.elastic += contact::hertz_energy(pc.hertz, dn, sp.radius[i]);
      const double kt = 8.0 * pc.hertz.effective_shear * std::sqrt(sp.radius[i] * dn);
      e.spring += springs(w.history[i], kt, sp.radius[i]);
    }
  }
  for (std::size_t i = 0; i < sp.size(); ++i) {
    e.body_force -= sp.mass[i] * dot(body_forces.gravity, sp.position[i]);
    if (body_forces.central)
      e.body_force += sp.mass[i] * body_forces.central_acceleration *
                      norm(sp.position[i] - body_forces.central_centre);
  }
  e.wall_work = wall_work_;
  return e;
}

void System::check_health() const {
  const SphereArrays& sp = spheres;
  double r_min = 1e300;
  for (double r : sp.radius) r_min = std::min(r_min, r);
  auto fail = [&](const std::string& what) {
    std::ostringstream os;
    os << "simulation unstable at t = " << time << " s (step " << step_count << "): " << what;
    throw std::runtime_error(os.str());
  };
  for (std::size_t i = 0; i < sp.size(); ++i) {
    if (!finite(sp.position[i]) || !finite(sp.velocity[i]) || !finite(sp.angular_velocity[i]))
      fail("sphere " + std::to_string(i) + " has a non-finite position or velocity");
    const double travel = norm(sp.velocity[i]) * dt;
    if (travel > limits.max_step_fraction * r_min)
      fail("sphere " + std::to_string(i) + " moves " + std::to_string(travel / r_min) +
           " of the smallest radius per step (limit " + std::to_string(limits.max_step_fraction) +
           "): the time step is too large or the system exploded");
  }
  for (std::size_t i = 0; i < sp.size(); ++i) {
    for (std::uint32_t k = neighbors.offsets_[i]; k < neighbors.offsets_[i + 1]; ++k) {
      const std::uint32_t j = neighbors.neighbors_[k];
      const double dn = sp.radius[i] + sp.radius[j] - norm(sp.position[i] - sp.position[j]);
      if (dn > limits.max_overlap_fraction * std::min(sp.radius[i], sp.radius[j]))
        fail("spheres " + std::to_string(i) + " and " + std::to_string(j) + " overlap by " +
             std::to_string(dn / std::min(sp.radius[i], sp.radius[j])) +
             " of the smaller radius (limit " + std::to_string(limits.max_overlap_fraction) + ")");
    }
    for (const Wall& w : walls) {
      const double dn = sp.radius[i] - dot(sp.position[i] - w.point, w.normal);
      if (dn > limits.max_overlap_fraction * sp.radius[i])
        fail("sphere " + std::to_string(i) + " penetrates wall '" + w.name + "' by " +
             std::to_string(dn / sp.radius[i]) + " of its radius");
    }
  }
}

}  // namespace tetragel
