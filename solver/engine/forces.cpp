// The pair loop, written once and instantiated for the selected laws (no virtual call and no
// branch on the law kind per pair), and the particle-wall loop reusing the same laws.
#include <cmath>
#include <stdexcept>

#include "solver/engine/system.h"

namespace tetragel {
namespace {

using contact::CohesionKind;
using contact::RollingKind;
using contact::TangentialKind;

// I_r of Ai et al. (2011) for epsd damping: 1 / (1/(I_i + m_i r_i^2) + 1/(I_j + m_j r_j^2)) with
// solid-sphere I = 2/5 m r^2.
inline double rolling_inertia(double mi, double ri, double mj, double rj) {
  return 1.4 / (1.0 / (mi * ri * ri) + 1.0 / (mj * rj * rj));
}

template <TangentialKind kTangential, RollingKind kRolling, CohesionKind kCohesion>
void pair_loop(System& s) {
  SphereArrays& sp = s.spheres;
  NeighborList& nl = s.neighbors;
  const std::size_t n = sp.size();
  const Vec3* x = sp.position.data();
  const Vec3* v = sp.velocity.data();
  const Vec3* w = sp.angular_velocity.data();
  const double* rad = sp.radius.data();
  const double* mass = sp.contact_mass.data();
  const std::uint8_t* species = sp.species.data();
  Vec3* force = sp.force.data();
  Vec3* torque = sp.torque.data();
  const std::uint32_t* offsets = nl.offsets_.data();
  const std::uint32_t* nbr = nl.neighbors_.data();
  ContactHistory* hist = nl.history_.data();
  std::uint8_t* touching = nl.touching_.data();
  const PairConstants* table = s.pair.data();
  const std::size_t ns = s.n_species;
  const double dt = s.dt;
  constexpr bool kHistory = kTangential == TangentialKind::kHistory || kRolling != RollingKind::kNone;

  for (std::size_t i = 0; i < n; ++i) {
    const Vec3 xi = x[i];
    const double ri = rad[i];
    const PairConstants* row = table + species[i] * ns;
    Vec3 fi{};
    Vec3 ti{};
    for (std::uint32_t k = offsets[i]; k < offsets[i + 1]; ++k) {
      const std::uint32_t j = nbr[k];
      const PairConstants& pc = row[species[j]];
      const Vec3 d = xi - x[j];
      const double r2 = norm2(d);
      const double rsum = ri + rad[j];
      const double reach = kCohesion == CohesionKind::kNone ? rsum : rsum * pc.reach_factor;
      if (r2 >= reach * reach) {
        if constexpr (kHistory) {
          if (touching[k]) {
            hist[k] = {};
            touching[k] = 0;
          }
        }
        continue;
      }
      const double r = std::sqrt(r2);
      const Vec3 nrm = d * (1.0 / r);
      const double dn = rsum - r;
      double fn = 0.0;
      Vec3 f{};
      if (dn > 0.0) {
        const double rj = rad[j];
        const double reff = ri * rj / rsum;
        const double mi = mass[i];
        const double mj = mass[j];
        const double meff = mi * mj / (mi + mj);
        const Vec3 vrel = v[i] - v[j];
        const double vn = dot(vrel, nrm);
        const contact::HertzResult hz = contact::hertz(pc.hertz, dn, vn, reff, meff);
        fn = hz.force;
        if constexpr (kHistory) touching[k] = 1;
        if constexpr (kTangential == TangentialKind::kHistory) {
          // Lever arms to the contact point, as LIGGGHTS: r - dn/2 on each side.
          const double cri = ri - 0.5 * dn;
          const double crj = rj - 0.5 * dn;
          const Vec3 vt = vrel - nrm * vn + cross(nrm, w[i] * cri + w[j] * crj);
          const Vec3 ft = contact::tangential_history(pc.tangential, nrm, vt, dt, hz.kt,
                                                      hz.gamma_t, hz.force, hist[k].shear);
          f += ft;
          const Vec3 tor = cross(nrm, ft);
          ti -= tor * cri;
          torque[j] -= tor * crj;
        }
        if constexpr (kRolling != RollingKind::kNone) {
          const contact::RollingInput in{nrm,    w[i] - w[j], dt, reff, hz.kn, hz.kt, hz.force,
                                         kRolling == RollingKind::kEpsd
                                             ? rolling_inertia(mi, ri, mj, rj)
                                             : 0.0};
          const Vec3 m = contact::rolling_torque<kRolling>(pc.rolling, in, hist[k].rolling);
          ti += m;
          torque[j] -= m;
        }
      } else if constexpr (kHistory) {
        if (touching[k]) {
          hist[k] = {};
          touching[k] = 0;
        }
      }
      if constexpr (kCohesion == CohesionKind::kTruncatedHarmonic) {
        if (pc.cohesive) fn += contact::cohesion_force(pc.cohesion, r, 0.5 * rsum);
      }
      f += nrm * fn;
      fi += f;
      force[j] -= f;
    }
    force[i] += fi;
    torque[i] += ti;
  }
}

template <TangentialKind kTangential, RollingKind kRolling>
void wall_loop(System& s) {
  SphereArrays& sp = s.spheres;
  const std::size_t n = sp.size();
  for (Wall& wall : s.walls) {
    wall.force = {};
    for (std::size_t i = 0; i < n; ++i) {
      const double h = dot(sp.position[i] - wall.point, wall.normal);
      const double ri = sp.radius[i];
      const double dn = ri - h;
      if (dn <= 0.0) {
        if (wall.touching[i]) {
          wall.history[i] = {};
          wall.touching[i] = 0;
        }
        continue;
      }
      const PairConstants& pc = s.wall_pair[sp.species[i]];
      const Vec3& nrm = wall.normal;
      const double mi = sp.contact_mass[i];
      const Vec3 vrel = sp.velocity[i] - wall.velocity;
      const double vn = dot(vrel, nrm);
      const contact::HertzResult hz = contact::hertz(pc.hertz, dn, vn, ri, mi);
      Vec3 f = nrm * hz.force;
      wall.touching[i] = 1;
      if constexpr (kTangential == TangentialKind::kHistory) {
        const double cri = ri - dn;  // the contact point lies on the plane
        const Vec3 vt = vrel - nrm * vn + cross(nrm, sp.angular_velocity[i] * cri);
        const Vec3 ft = contact::tangential_history(pc.tangential, nrm, vt, s.dt, hz.kt,
                                                    hz.gamma_t, hz.force, wall.history[i].shear);
        f += ft;
        sp.torque[i] -= cross(nrm, ft) * cri;
      }
      if constexpr (kRolling != RollingKind::kNone) {
        const contact::RollingInput in{nrm, sp.angular_velocity[i], s.dt, ri, hz.kn, hz.kt,
                                       hz.force, 1.4 * mi * ri * ri};
        sp.torque[i] += contact::rolling_torque<kRolling>(pc.rolling, in, wall.history[i].rolling);
      }
      sp.force[i] += f;
      wall.force -= f;
    }
  }
}

template <TangentialKind kT, RollingKind kR>
void dispatch_cohesion(System& s) {
  if (s.models.cohesion == CohesionKind::kTruncatedHarmonic)
    pair_loop<kT, kR, CohesionKind::kTruncatedHarmonic>(s);
  else
    pair_loop<kT, kR, CohesionKind::kNone>(s);
  wall_loop<kT, kR>(s);
}

template <TangentialKind kT>
void dispatch_rolling(System& s) {
  switch (s.models.rolling) {
    case RollingKind::kNone: return dispatch_cohesion<kT, RollingKind::kNone>(s);
    case RollingKind::kEpsd: return dispatch_cohesion<kT, RollingKind::kEpsd>(s);
    case RollingKind::kEpsd2: return dispatch_cohesion<kT, RollingKind::kEpsd2>(s);
  }
}

}  // namespace

void System::compute_forces() {
  SphereArrays& sp = spheres;
  const std::size_t n = sp.size();
  for (std::size_t i = 0; i < n; ++i) {
    sp.force[i] = body_forces.gravity * sp.mass[i];
    sp.torque[i] = {};
  }
  if (body_forces.central) {
    for (std::size_t i = 0; i < n; ++i) {
      const Vec3 d = sp.position[i] - body_forces.central_centre;
      const double r = norm(d);
      if (r > 0.0) sp.force[i] -= d * (sp.mass[i] * body_forces.central_acceleration / r);
    }
  }
  if (models.tangential == TangentialKind::kHistory)
    dispatch_rolling<TangentialKind::kHistory>(*this);
  else
    dispatch_rolling<TangentialKind::kNone>(*this);
}

}  // namespace tetragel
