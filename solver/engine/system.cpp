// Time integration: velocity Verlet (kick-drift-kick) for translation; for the rigid tetrapods,
// whose inertia is isotropic, the angular momentum is kicked by the torque and the orientation
// advanced by the exact rotation exp(omega dt), so a free tetrapod conserves L and its energy.
#include "solver/engine/system.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace tetragel {

namespace {
std::vector<double> reach_factors(const System& s) {
  std::vector<double> f(s.pair.size());
  const bool drainage = s.models.drainage == contact::DrainageKind::kDarcy;
  for (std::size_t k = 0; k < f.size(); ++k) {
    f[k] = s.models.cohesion == contact::CohesionKind::kNone ? 1.0 : s.pair[k].reach_factor;
    if (drainage && s.pair[k].drainage) f[k] = std::max(f[k], s.drainage.params.range_factor);
    if (drainage && s.pair[k].pore && s.drainage.pore_pressure)
      f[k] = std::max(f[k], s.drainage.pore_pressure->range_factor);
    if (s.pore_fluid) f[k] = std::max(f[k], s.pore_fluid->params.range_factor);
  }
  return f;
}

bool finite(const Vec3& v) {
  return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}
}  // namespace

namespace {
// Interleaves the bits of three 21-bit cell coordinates (Morton / Z order).
std::uint64_t morton(std::uint64_t x, std::uint64_t y, std::uint64_t z) {
  auto spread = [](std::uint64_t v) {
    v &= 0x1fffff;
    v = (v | v << 32) & 0x1f00000000ffffULL;
    v = (v | v << 16) & 0x1f0000ff0000ffULL;
    v = (v | v << 8) & 0x100f00f00f00f00fULL;
    v = (v | v << 4) & 0x10c30c30c30c30c3ULL;
    v = (v | v << 2) & 0x1249249249249249ULL;
    return v;
  };
  return spread(x) | spread(y) << 1 | spread(z) << 2;
}

template <typename T>
void permute(std::vector<T>& v, const std::vector<std::uint32_t>& order, std::size_t offset) {
  std::vector<T> copy(v.begin() + static_cast<std::ptrdiff_t>(offset),
                      v.begin() + static_cast<std::ptrdiff_t>(offset + order.size()));
  for (std::size_t k = 0; k < order.size(); ++k) v[offset + k] = copy[order[k]];
}
}  // namespace

void System::sort_spatially() {
  double r_max = 0.0;
  for (double r : spheres.radius) r_max = std::max(r_max, r);
  const double cell = std::max(2.0 * r_max, 1e-300);
  Vec3 lo{1e300, 1e300, 1e300};
  for (const Vec3& p : spheres.position)
    lo = {std::min(lo.x, p.x), std::min(lo.y, p.y), std::min(lo.z, p.z)};
  for (const Vec3& p : tetrapods.position)
    lo = {std::min(lo.x, p.x), std::min(lo.y, p.y), std::min(lo.z, p.z)};
  auto key = [&](const Vec3& p) {
    return morton(static_cast<std::uint64_t>((p.x - lo.x) / cell),
                  static_cast<std::uint64_t>((p.y - lo.y) / cell),
                  static_cast<std::uint64_t>((p.z - lo.z) / cell));
  };
  auto order_by = [&](std::size_t count, auto position_of) {
    std::vector<std::uint32_t> order(count);
    std::vector<std::uint64_t> keys(count);
    for (std::size_t k = 0; k < count; ++k) {
      order[k] = static_cast<std::uint32_t>(k);
      keys[k] = key(position_of(k));
    }
    std::stable_sort(order.begin(), order.end(),
                     [&](std::uint32_t a, std::uint32_t b) { return keys[a] < keys[b]; });
    return order;
  };
  // Free spheres among themselves; tetrapods (with their member rows) among themselves.
  const auto free_order = order_by(n_free, [&](std::size_t k) { return spheres.position[k]; });
  for (auto* v : {&spheres.position, &spheres.velocity, &spheres.angular_velocity})
    permute(*v, free_order, 0);
  for (auto* v : {&spheres.radius, &spheres.mass, &spheres.contact_mass})
    permute(*v, free_order, 0);
  permute(spheres.species, free_order, 0);
  const auto body_order =
      order_by(tetrapods.size(), [&](std::size_t b) { return tetrapods.position[b]; });
  for (auto* v : {&tetrapods.position, &tetrapods.velocity, &tetrapods.angular_momentum})
    permute(*v, body_order, 0);
  permute(tetrapods.orientation, body_order, 0);
  free_row_of_input.assign(n_free, 0);
  for (std::size_t k = 0; k < n_free; ++k)
    free_row_of_input[free_order[k]] = static_cast<std::uint32_t>(k);
  tetrapod_row_of_input.assign(tetrapods.size(), 0);
  for (std::size_t b = 0; b < tetrapods.size(); ++b)
    tetrapod_row_of_input[body_order[b]] = static_cast<std::uint32_t>(b);
  // Member rows keep their per-sphere constants (all members are alike); groups stay row-based.
}

void System::initialise() {
  sort_spatially();
  for (Wall& w : walls) w.history.assign(spheres.size(), ContactHistory{});
  inv_mass_.resize(n_free);
  inv_inertia_.resize(n_free);
  for (std::size_t i = 0; i < n_free; ++i) {
    const double m = spheres.mass[i];
    const double r = spheres.radius[i];
    inv_mass_[i] = 1.0 / m;
    inv_inertia_[i] = 1.0 / (0.4 * m * r * r);
  }
  update_members();
  rebuild_neighbors();
  compute_forces();
  if (external_forces) external_forces(*this);
  reduce_members();
}

void System::rebuild_neighbors() {
  neighbors.build(spheres.position, spheres.radius, spheres.species, spheres.group,
                  reach_factors(*this), n_species, skin);
  const SphereArrays& sp = spheres;
  entry_constants.resize(neighbors.entries());
  for (std::size_t i = 0; i < sp.size(); ++i) {
    for (std::uint32_t k = neighbors.offsets_[i]; k < neighbors.offsets_[i + 1]; ++k) {
      const std::uint32_t j = neighbors.neighbors_[k];
      const PairConstants& pc = pair[sp.species[i] * n_species + sp.species[j]];
      const double ri = sp.radius[i], rj = sp.radius[j];
      const double mi = sp.contact_mass[i], mj = sp.contact_mass[j];
      const double reff = ri * rj / (ri + rj);
      // I_r of Ai et al. (2011): 1 / (1/(I_i + m_i r_i^2) + 1/(I_j + m_j r_j^2)), I = 2/5 m r^2.
      entry_constants[k] = {contact::hertz_pair(pc.hertz, reff, mi * mj / (mi + mj)), reff,
                            1.4 / (1.0 / (mi * ri * ri) + 1.0 / (mj * rj * rj))};
    }
  }
  // Spheres within a skin of each wall; valid until the wall or a sphere moves half a skin.
  for (Wall& w : walls) {
    w.candidates.clear();
    w.point_at_build = w.point;
    for (std::size_t i = 0; i < sp.size(); ++i)
      if (dot(sp.position[i] - w.point, w.normal) < sp.radius[i] + skin)
        w.candidates.push_back(static_cast<std::uint32_t>(i));
  }
}

void System::scale_stiffness(double factor) {
  if (!(factor > 0.0) || !std::isfinite(factor))
    throw std::invalid_argument("stiffness factor must be positive and finite");
  const auto scale = [factor](PairConstants& c) {
    c.hertz.effective_youngs *= factor;
    c.hertz.effective_shear *= factor;
    c.cohesion.strength *= factor;
    c.maxwell.stiffness *= factor;
  };
  for (PairConstants& c : pair) scale(c);
  for (PairConstants& c : wall_pair) scale(c);
  // The neighbour list caches each entry's Hertz constants: rebuilt with the new ones (histories
  // carried). Before initialise() there is no list yet.
  if (!neighbors.offsets_.empty()) rebuild_neighbors();
}

void System::enable_maxwell(SpeciesIndex a, SpeciesIndex b, const contact::MaxwellParams& p) {
  if (models.cohesion == contact::CohesionKind::kNone)
    throw std::invalid_argument(
        "a Maxwell bond element needs a cohesion law (it lives on bonded pairs)");
  if (a >= n_species || b >= n_species)
    throw std::invalid_argument("Maxwell element: unknown species");
  PairConstants& ab = pair[a * n_species + b];
  if (!ab.cohesive)
    throw std::invalid_argument("a Maxwell bond element needs a cohesive pair (h > 0): " +
                                species_names[a] + "-" + species_names[b]);
  if (!(p.stiffness >= 0.0) || !(p.relaxation_time > 0.0))
    throw std::invalid_argument("Maxwell element: stiffness >= 0 and relaxation time > 0 required");
  ab.maxwell = p;
  pair[b * n_species + a].maxwell = p;
  models.bond_viscosity = contact::BondViscosityKind::kMaxwell;
}

void System::enable_drainage(const DrainageSettings& d) {
  if (d.fluid >= n_species || d.network >= n_species || d.fluid == d.network)
    throw std::invalid_argument(
        "drainage: the fluid and network species must be two different species");
  if (!(d.params.permeability > 0.0) || !(d.params.viscosity > 0.0) ||
      !(d.params.range_factor >= 1.0))
    throw std::invalid_argument(
        "drainage: permeability > 0, viscosity > 0 and range factor >= 1 required");
  if (d.pore_pressure &&
      (!(d.pore_pressure->bulk_modulus > 0.0) || !std::isfinite(d.pore_pressure->bulk_modulus) ||
       !(d.pore_pressure->range_factor >= 1.0) || !(d.pore_pressure->range_factor <= 4.0)))
    throw std::invalid_argument(
        "drainage pore pressure: bulk modulus > 0 (finite) and 1 <= range factor <= 4 required");
  if (tetrapods.size() > 0 && tetrapods.species == d.fluid)
    throw std::invalid_argument("drainage: the fluid spheres must be free spheres, not tetrapods");
  for (PairConstants& pc : pair) pc.drainage = pc.pore = false;
  pair[d.fluid * n_species + d.network].drainage = true;
  pair[d.network * n_species + d.fluid].drainage = true;
  if (d.pore_pressure) {
    pair[d.fluid * n_species + d.network].pore = true;
    pair[d.network * n_species + d.fluid].pore = true;
    pair[d.fluid * n_species + d.fluid].pore = true;
  }
  pore_reference.clear();           // recorded at the next force evaluation
  drag_.epoch = ~std::uint64_t{0};  // the drag's pairs are rebuilt at the next solve
  drag_.delta_lin.clear();          // no warm start from another setting
  drag_.delta_ang.clear();
  drag_.stats = {};  // counted from here (a bead run: over its protocol)
  drainage = d;
  models.drainage = contact::DrainageKind::kDarcy;
}

double System::drag_step_number() const {
  if (models.drainage != contact::DrainageKind::kDarcy) return 0.0;
  const SphereArrays& sp = spheres;
  const std::vector<double>& c = pair_scratch_.drainage_coefficient;
  if (c.size() != sp.size()) return 0.0;  // before the first force evaluation
  std::vector<double> total(sp.size(), 0.0);
  for (const PairLoopScratch::DrainagePair& q : pair_scratch_.drainage_pairs) {
    const double g = c[q.fluid] * q.weight;
    total[q.fluid] += g;
    total[q.other] += g;
  }
  double worst = 0.0;
  for (std::size_t i = 0; i < n_free; ++i) worst = std::max(worst, dt * total[i] / sp.mass[i]);
  for (std::size_t b = 0; b < tetrapods.size(); ++b) {
    double g = 0.0;
    for (std::size_t k = 0; k < 4; ++k) g += total[n_free + 4 * b + k];
    worst = std::max(worst, dt * g / tetrapods.mass);
  }
  return worst;
}

std::size_t System::contact_count() const {
  std::size_t n = 0;
  if (models.bond_viscosity == contact::BondViscosityKind::kNone) {
    for (const ContactHistory& h : neighbors.history_) n += h.current(epoch_);
    return n;
  }
  // With a bond law the histories of bonded pairs apart are current too: count the overlaps.
  for (std::size_t i = 0; i < spheres.size(); ++i)
    for (std::uint32_t k = neighbors.offsets_[i]; k < neighbors.offsets_[i + 1]; ++k) {
      const std::uint32_t j = neighbors.neighbors_[k];
      n += neighbors.history_[k].current(epoch_) &&
           norm(spheres.position[i] - spheres.position[j]) < spheres.radius[i] + spheres.radius[j];
    }
  return n;
}

void System::update_members() {
  TetrapodArrays& t = tetrapods;
  const int nt = std::max(1, threads);
#pragma omp parallel for num_threads(nt) if (nt > 1) schedule(static)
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
  const int nt = std::max(1, threads);
#pragma omp parallel for num_threads(nt) if (nt > 1) schedule(static)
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

// The per-particle loops are shared among the threads (each element is independent, so the
// result does not depend on the thread count).
void System::half_kick() {
  const double h = 0.5 * dt;
  TetrapodArrays& t = tetrapods;
  const int nt = std::max(1, threads);
#pragma omp parallel num_threads(nt) if (nt > 1)
  {
#pragma omp for schedule(static) nowait
    for (std::size_t i = 0; i < n_free; ++i) {
      spheres.velocity[i] += spheres.force[i] * (h * inv_mass_[i]);
      spheres.angular_velocity[i] += spheres.torque[i] * (h * inv_inertia_[i]);
    }
#pragma omp for schedule(static)
    for (std::size_t b = 0; b < t.size(); ++b) {
      t.velocity[b] += t.force[b] * (h / t.mass);
      t.angular_momentum[b] += t.torque[b] * h;
    }
  }
}

// The first half kick and the drift in one pass over the arrays (the step is memory-bound).
void System::kick_drift() {
  const double h = 0.5 * dt;
  TetrapodArrays& t = tetrapods;
  const int nt = std::max(1, threads);
#pragma omp parallel num_threads(nt) if (nt > 1)
  {
#pragma omp for schedule(static) nowait
    for (std::size_t i = 0; i < n_free; ++i) {
      spheres.velocity[i] += spheres.force[i] * (h * inv_mass_[i]);
      spheres.angular_velocity[i] += spheres.torque[i] * (h * inv_inertia_[i]);
      spheres.position[i] += spheres.velocity[i] * dt;
    }
#pragma omp for schedule(static)
    for (std::size_t b = 0; b < t.size(); ++b) {
      t.velocity[b] += t.force[b] * (h / t.mass);
      t.angular_momentum[b] += t.torque[b] * h;
      t.position[b] += t.velocity[b] * dt;
      const Vec3 omega = t.angular_momentum[b] * (1.0 / t.inertia);
      t.orientation[b] = normalized(from_rotation_vector(omega * dt) * t.orientation[b]);
    }
  }
  for (Wall& w : walls) w.point += w.velocity * dt;
}

void System::drift() {
  TetrapodArrays& t = tetrapods;
  const int nt = std::max(1, threads);
#pragma omp parallel num_threads(nt) if (nt > 1)
  {
#pragma omp for schedule(static) nowait
    for (std::size_t i = 0; i < n_free; ++i) spheres.position[i] += spheres.velocity[i] * dt;
#pragma omp for schedule(static)
    for (std::size_t b = 0; b < t.size(); ++b) {
      t.position[b] += t.velocity[b] * dt;
      const Vec3 omega = t.angular_momentum[b] * (1.0 / t.inertia);
      t.orientation[b] = normalized(from_rotation_vector(omega * dt) * t.orientation[b]);
    }
  }
  for (Wall& w : walls) w.point += w.velocity * dt;
}

void System::step() {
  // Work of the walls on the particles, trapezoidal in time: half with the old forces...
  for (const Wall& w : walls) wall_work_ -= 0.5 * dt * dot(w.force, w.velocity);
  const bool drag = models.drainage == contact::DrainageKind::kDarcy;
  if (drag) {  // the drag implicit in the half kick, before the drift uses the velocities
    half_kick();
    drainage_drag(0.5 * dt);
    drift();
  } else {
    kick_drift();
  }
  update_members();
  bool rebuild = neighbors.needs_rebuild(spheres.position);
  for (const Wall& w : walls)
    rebuild = rebuild || norm2(w.point - w.point_at_build) > 0.25 * skin * skin;
  if (rebuild) rebuild_neighbors();
  advance_pore_fluid();  // the fluid content over the step, at the rate of its start
  compute_forces();
  if (external_forces) external_forces(*this);
  reduce_members();
  half_kick();
  if (drag) {
    drainage_drag(0.5 * dt);
    update_members();  // the member velocities of the bodies the drag changed
  }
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
  const bool maxwell = models.bond_viscosity == contact::BondViscosityKind::kMaxwell;
  // The rolling spring stores its torque M: U = |M|^2 / (2 kr), kr as in contact::rolling_torque.
  auto springs = [&](const ContactHistory& h, double kn, double kt, double reff, double mu_r) {
    double u = 0.0;
    if (models.tangential == contact::TangentialKind::kHistory) u += 0.5 * kt * norm2(h.shear);
    double kr = 0.0;
    if (models.rolling == contact::RollingKind::kEpsd2) kr = kt * reff * reff;
    if (models.rolling == contact::RollingKind::kEpsd) kr = 2.25 * kn * mu_r * mu_r * reff * reff;
    if (kr > 0.0) u += 0.5 * norm2(h.rolling) / kr;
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
        const double kn = 4.0 / 3.0 * pc.hertz.effective_youngs * std::sqrt(reff * dn);
        const double kt = 8.0 * pc.hertz.effective_shear * std::sqrt(reff * dn);
        if (neighbors.history_[k].current(epoch_)) {
          e.spring += springs(neighbors.history_[k], kn, kt, reff, pc.rolling.rolling_friction);
        }
      }
      if (cohesion && pc.cohesive)
        e.cohesion += contact::cohesion_energy(pc.cohesion, r, 0.5 * rsum);
      if (maxwell && neighbors.history_[k].current(epoch_))
        e.spring += contact::maxwell_energy(pc.maxwell.stiffness, neighbors.history_[k].bond);
    }
  }
  for (const Wall& w : walls) {
    for (std::size_t i = 0; i < sp.size(); ++i) {
      const double dn = sp.radius[i] - dot(sp.position[i] - w.point, w.normal);
      if (dn <= 0.0) continue;
      const PairConstants& pc = wall_pair[sp.species[i]];
      e.elastic += contact::hertz_energy(pc.hertz, dn, sp.radius[i]);
      const double kn = 4.0 / 3.0 * pc.hertz.effective_youngs * std::sqrt(sp.radius[i] * dn);
      const double kt = 8.0 * pc.hertz.effective_shear * std::sqrt(sp.radius[i] * dn);
      if (w.history[i].current(epoch_)) {
        e.spring += springs(w.history[i], kn, kt, sp.radius[i], pc.rolling.rolling_friction);
      }
    }
  }
  for (std::size_t i = 0; i < sp.size(); ++i) {
    e.body_force -= sp.mass[i] * dot(body_forces.gravity, sp.position[i]);
    if (body_forces.central)
      e.body_force += sp.mass[i] * body_forces.central_acceleration *
                      norm(sp.position[i] - body_forces.central_centre);
  }
  e.pore = pore_energy();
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
  if (pore_fluid && pore_fluid_.stats.diffusion_number > kPoreFluidMaxDiffusionNumber)
    fail("the Biot pore fluid's diffusion number dt (k/mu) M sum Omega |L| = " +
         std::to_string(pore_fluid_.stats.diffusion_number) + " exceeds " +
         std::to_string(kPoreFluidMaxDiffusionNumber) +
         " (its explicit update would oscillate): lower the permeability (x time_scale) or the "
         "Biot modulus (docs/mechanisms.md §2)");
  const double drag = drag_step_number();
  if (drag > limits.max_drag_step)
    fail("the drainage drag's step number dt x drag coefficient / mass = " + std::to_string(drag) +
         " exceeds limits.max_drag_step = " + std::to_string(limits.max_drag_step) +
         " (the drag is implicit and stable at any number; the limit is the scene's own): raise "
         "the limit or the permeability, or lower the time step (docs/mechanisms.md)");
}

}  // namespace tetragel
