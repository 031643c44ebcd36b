// The pair loop, written once and instantiated for the selected laws (no virtual call and no
// branch on the law kind per pair), and the particle-wall loop reusing the same laws.
//
// The pair loop runs in two passes: the first walks the whole neighbour list and keeps only the
// entries within interaction range (a compaction without unpredictable branches); the second
// evaluates the laws on those. In a dense bed only a third of the list entries interact, and
// the second pass then runs over a dense stream of real contacts.
#include <cmath>
#include <stdexcept>

#include "solver/engine/system.h"

namespace tetragel {
namespace {

using contact::CohesionKind;
using contact::RollingKind;
using contact::TangentialKind;

template <CohesionKind kCohesion>
std::size_t find_interacting(const System& s, std::vector<std::uint32_t>& out) {
  const SphereArrays& sp = s.spheres;
  const NeighborList& nl = s.neighbors;
  const Vec3* x = sp.position.data();
  const double* rad = sp.radius.data();
  const std::uint8_t* species = sp.species.data();
  const std::uint32_t* offsets = nl.offsets_.data();
  const std::uint32_t* nbr = nl.neighbors_.data();
  const std::size_t ns = s.n_species;
  out.resize(nl.entries());
  std::uint32_t* kept = out.data();
  std::size_t m = 0;
  for (std::size_t i = 0; i < sp.size(); ++i) {
    const Vec3 xi = x[i];
    const double ri = rad[i];
    const PairConstants* row = s.pair.data() + species[i] * ns;
    for (std::uint32_t k = offsets[i]; k < offsets[i + 1]; ++k) {
      const std::uint32_t j = nbr[k];
      const double rsum = ri + rad[j];
      double reach = rsum;
      if constexpr (kCohesion != CohesionKind::kNone) reach *= row[species[j]].reach_factor;
      kept[m] = k;
      m += norm2(xi - x[j]) < reach * reach;
    }
  }
  return m;
}

template <TangentialKind kTangential, RollingKind kRolling, CohesionKind kCohesion>
void pair_loop(System& s, std::vector<std::uint32_t>& interacting, std::uint64_t epoch) {
  const std::size_t m = find_interacting<kCohesion>(s, interacting);
  SphereArrays& sp = s.spheres;
  NeighborList& nl = s.neighbors;
  const Vec3* x = sp.position.data();
  const Vec3* v = sp.velocity.data();
  const Vec3* w = sp.angular_velocity.data();
  const double* rad = sp.radius.data();
  const std::uint8_t* species = sp.species.data();
  Vec3* force = sp.force.data();
  Vec3* torque = sp.torque.data();
  const std::uint32_t* owner = nl.owner_.data();
  const std::uint32_t* nbr = nl.neighbors_.data();
  ContactHistory* hist = nl.history_.data();
  const EntryConstants* entry = s.entry_constants.data();
  const PairConstants* table = s.pair.data();
  const std::size_t ns = s.n_species;
  const double dt = s.dt;

  for (std::size_t c = 0; c < m; ++c) {
    const std::uint32_t k = interacting[c];
    const std::uint32_t i = owner[k];
    const std::uint32_t j = nbr[k];
    const PairConstants& pc = table[species[i] * ns + species[j]];
    const Vec3 d = x[i] - x[j];
    const double r = std::sqrt(norm2(d));
    const double ri = rad[i];
    const double rj = rad[j];
    const double rsum = ri + rj;
    const Vec3 nrm = d * (1.0 / r);
    const double dn = rsum - r;
    double fn = 0.0;
    Vec3 f{};
    if (kCohesion == CohesionKind::kNone || dn > 0.0) {
      const EntryConstants& ec = entry[k];
      const Vec3 vrel = v[i] - v[j];
      const double vn = dot(vrel, nrm);
      const contact::HertzResult hz = contact::hertz(ec.hertz, dn, vn);
      fn = hz.force;
      ContactHistory& h = hist[k];
      h.touch(epoch);
      if constexpr (kTangential == TangentialKind::kHistory) {
        // Lever arms to the contact point, as LIGGGHTS: r - dn/2 on each side.
        const double cri = ri - 0.5 * dn;
        const double crj = rj - 0.5 * dn;
        const Vec3 vt = vrel - nrm * vn + cross(nrm, w[i] * cri + w[j] * crj);
        const Vec3 ft = contact::tangential_history(pc.tangential, nrm, vt, dt, hz.kt, hz.gamma_t,
                                                    hz.force, h.shear);
        f += ft;
        const Vec3 tor = cross(nrm, ft);
        torque[i] -= tor * cri;
        torque[j] -= tor * crj;
      }
      if constexpr (kRolling != RollingKind::kNone) {
        const contact::RollingInput in{nrm,   w[i] - w[j], dt,       ec.reff,
                                       hz.kn, hz.kt,       hz.force, ec.rolling_inertia};
        const Vec3 mr = contact::rolling_torque<kRolling>(pc.rolling, in, h.rolling);
        torque[i] += mr;
        torque[j] -= mr;
      }
    }
    if constexpr (kCohesion == CohesionKind::kTruncatedHarmonic) {
      if (pc.cohesive) fn += contact::cohesion_force(pc.cohesion, r, 0.5 * rsum);
    }
    f += nrm * fn;
    force[i] += f;
    force[j] -= f;
  }
}

template <TangentialKind kTangential, RollingKind kRolling>
void wall_loop(System& s, std::uint64_t epoch) {
  SphereArrays& sp = s.spheres;
  for (Wall& wall : s.walls) {
    wall.force = {};
    for (const std::uint32_t i : wall.candidates) {
      const double h = dot(sp.position[i] - wall.point, wall.normal);
      const double ri = sp.radius[i];
      const double dn = ri - h;
      if (dn <= 0.0) continue;
      const PairConstants& pc = s.wall_pair[sp.species[i]];
      const Vec3& nrm = wall.normal;
      const double mi = sp.contact_mass[i];
      const Vec3 vrel = sp.velocity[i] - wall.velocity;
      const double vn = dot(vrel, nrm);
      const contact::HertzResult hz = contact::hertz(pc.hertz, dn, vn, ri, mi);
      Vec3 f = nrm * hz.force;
      ContactHistory& hist = wall.history[i];
      hist.touch(epoch);
      if constexpr (kTangential == TangentialKind::kHistory) {
        const double cri = ri - dn;  // the contact point lies on the plane
        const Vec3 vt = vrel - nrm * vn + cross(nrm, sp.angular_velocity[i] * cri);
        const Vec3 ft = contact::tangential_history(pc.tangential, nrm, vt, s.dt, hz.kt,
                                                    hz.gamma_t, hz.force, hist.shear);
        f += ft;
        sp.torque[i] -= cross(nrm, ft) * cri;
      }
      if constexpr (kRolling != RollingKind::kNone) {
        const contact::RollingInput in{nrm,   sp.angular_velocity[i], s.dt,     ri,
                                       hz.kn, hz.kt,                  hz.force, 1.4 * mi * ri * ri};
        sp.torque[i] += contact::rolling_torque<kRolling>(pc.rolling, in, hist.rolling);
      }
      sp.force[i] += f;
      wall.force -= f;
    }
  }
}

template <TangentialKind kT, RollingKind kR>
void dispatch_cohesion(System& s, std::vector<std::uint32_t>& scratch, std::uint64_t epoch) {
  if (s.models.cohesion == CohesionKind::kTruncatedHarmonic)
    pair_loop<kT, kR, CohesionKind::kTruncatedHarmonic>(s, scratch, epoch);
  else
    pair_loop<kT, kR, CohesionKind::kNone>(s, scratch, epoch);
  wall_loop<kT, kR>(s, epoch);
}

template <TangentialKind kT>
void dispatch_rolling(System& s, std::vector<std::uint32_t>& scratch, std::uint64_t epoch) {
  switch (s.models.rolling) {
    case RollingKind::kNone: return dispatch_cohesion<kT, RollingKind::kNone>(s, scratch, epoch);
    case RollingKind::kEpsd: return dispatch_cohesion<kT, RollingKind::kEpsd>(s, scratch, epoch);
    case RollingKind::kEpsd2: return dispatch_cohesion<kT, RollingKind::kEpsd2>(s, scratch, epoch);
  }
}

}  // namespace

void System::compute_forces() {
  ++epoch_;
  SphereArrays& sp = spheres;
  const std::size_t n = sp.size();
  const Vec3 g = body_forces.gravity;
  for (std::size_t i = 0; i < n; ++i) {
    sp.force[i] = g * sp.mass[i];
    sp.torque[i] = {};
  }
  if (body_forces.central) {
    const Vec3 c = body_forces.central_centre;
    const double a = body_forces.central_acceleration;
    for (std::size_t i = 0; i < n; ++i) {
      const Vec3 d = sp.position[i] - c;
      const double r2 = norm2(d);
      if (r2 > 0.0) sp.force[i] -= d * (sp.mass[i] * a / std::sqrt(r2));
    }
  }
  if (models.tangential == TangentialKind::kHistory)
    dispatch_rolling<TangentialKind::kHistory>(*this, interacting_, epoch_);
  else
    dispatch_rolling<TangentialKind::kNone>(*this, interacting_, epoch_);
}

}  // namespace tetragel
