// The pair loop, written once and instantiated for the selected laws (no virtual call and no
// branch on the law kind per pair), and the particle-wall loop reusing the same laws.
//
// The spheres are split into one contiguous range per thread (balanced by list entries; with one
// thread the range is everything). Each range is evaluated in two passes: the first walks its
// neighbour-list entries and keeps only those within interaction range (a compaction without
// unpredictable branches; in a dense bed only a third of the entries interact); the second
// evaluates the laws on the kept contacts in blocks:
//   gather   the block's geometry, kinematics and history into structure-of-arrays scratch
//            (independent loads, so the memory system fetches many contacts at once),
//   compute  one vectorised loop calling the laws of solver/contact/laws.h, which are written
//            with selects rather than branches so that the loop vectorises,
//   scatter  forces, torques and history back, serially (two contacts of a block may share a
//            sphere).
// The per-contact constants (R*, m*, the Hertz coefficients, the rolling inertia) are computed
// in the compute loop from the two spheres: that is cheaper than streaming a stored table.
//
// Threads: a contact whose partner j lies beyond the thread's range (j > i always, half list)
// does not write sphere j; the update is queued and applied after a barrier by the thread owning
// j, in thread order. The result is therefore the same from run to run for a given number of
// threads (a different thread count changes only the order of summation, i.e. round-off).
//
// Mechanisms (docs/mechanisms.md): kMaxwell (a Maxwell element on bonded pairs; its state lives in
// ContactHistory::bond) is a template flag, so that with it off the loop is the same code as
// without it. Drainage is not in the pair loop at all: one walk of the list after it collects the
// drag's and the pore pressure's pairs (collect_drainage_pairs), whose passes give the drag
// coefficients and the pore-pressure forces (pore_pressure_forces); the drag is implicit in the
// half kicks (System::drainage_drag, solver/engine/drainage_drag.cpp). Both are serial and run only
// when drainage is on. Drainage widens the neighbour list for its pairs; the pair loop's first pass
// keeps only the pairs in contact (or cohesion) range, so it evaluates the same contacts as without
// drainage.
#include <algorithm>
#include <cmath>
#include <stdexcept>

#ifdef _OPENMP
#include <omp.h>
#endif

#include "solver/engine/system.h"

namespace tetragel {
namespace {

using contact::BondViscosityKind;
using contact::CohesionKind;
using contact::DrainageKind;
using contact::RollingKind;
using contact::TangentialKind;

// Contacts per block: the scratch (about 40 arrays) stays well inside a 48 KiB L1 cache.
constexpr std::size_t kBlock = 64;

struct alignas(64) ContactBlock {
  std::uint32_t i[kBlock], j[kBlock], entry[kBlock], pair[kBlock];
  double dx[kBlock], dy[kBlock], dz[kBlock];
  double ri[kBlock], rj[kBlock], mi[kBlock], mj[kBlock];
  double vx[kBlock], vy[kBlock], vz[kBlock];  // v_i - v_j
  double wix[kBlock], wiy[kBlock], wiz[kBlock];
  double wjx[kBlock], wjy[kBlock], wjz[kBlock];
  // History, already reset for contacts that re-form (ContactHistory::touch); updated in place.
  double sx[kBlock], sy[kBlock], sz[kBlock];
  double mx[kBlock], my[kBlock], mz[kBlock];
  double bond[kBlock];  // Maxwell spring elongation (kMaxwell)
  // Results: force on i (j gets the opposite), torques on i and on j.
  double fx[kBlock], fy[kBlock], fz[kBlock];
  double tix[kBlock], tiy[kBlock], tiz[kBlock];
  double tjx[kBlock], tjy[kBlock], tjz[kBlock];
  bool touching[kBlock];  // overlapping (with cohesion a kept pair may only attract)
};

// Component-wise select: a ternary on whole structs is a branch on two addresses and defeats
// the vectoriser.
inline Vec3 pick(bool c, const Vec3& a, const Vec3& b) {
  return {c ? a.x : b.x, c ? a.y : b.y, c ? a.z : b.z};
}

// Accessors of PairLoopScratch::PairFields for the laws' parameter structs.
contact::HertzParams hertz_of(const PairLoopScratch::PairFields& t, std::uint32_t p) {
  return {t.youngs[p], t.shear[p], t.damping[p]};
}

// Compacts the entries of spheres [i0, i1) within interaction range into `kept`.
template <CohesionKind kCohesion>
std::size_t find_interacting(const System& s, std::size_t i0, std::size_t i1, std::uint32_t* kept) {
  const SphereArrays& sp = s.spheres;
  const NeighborList& nl = s.neighbors;
  const Vec3* x = sp.position.data();
  const double* rad = sp.radius.data();
  const std::uint8_t* species = sp.species.data();
  const std::uint32_t* offsets = nl.offsets_.data();
  const std::uint32_t* nbr = nl.neighbors_.data();
  const std::size_t ns = s.n_species;
  // Partners a few spheres ahead are prefetched: for a few percent of the entries j is far from
  // i in memory (the space-filling order cannot keep every neighbour near), and those misses
  // otherwise dominate this pass.
  constexpr std::uint32_t kAhead = 32;
  const std::uint32_t k_end = offsets[i1];
  std::size_t m = 0;
  for (std::size_t i = i0; i < i1; ++i) {
    const Vec3 xi = x[i];
    const double ri = rad[i];
    const PairConstants* row = s.pair.data() + species[i] * ns;
    for (std::uint32_t k = offsets[i]; k < offsets[i + 1]; ++k) {
      if (k + kAhead < k_end) __builtin_prefetch(x + nbr[k + kAhead]);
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

// Gathers the block of kept entries kept[0, nb). The first `ahead` contacts of the next block
// (kept[nb, nb + ahead)) are prefetched meanwhile, one per gathered contact: their history lines
// (a sparse subset of a large table) and the data of partner j (which is far from i in memory for
// a few percent of the contacts) are what the pair loop otherwise waits for.
template <TangentialKind kTangential, RollingKind kRolling, bool kMaxwell>
void gather(const System& s, const std::uint32_t* kept, std::size_t nb, std::size_t ahead,
            std::uint64_t epoch, ContactBlock& b) {
  constexpr bool kSpin = kTangential != TangentialKind::kNone || kRolling != RollingKind::kNone;
  const SphereArrays& sp = s.spheres;
  const NeighborList& nl = s.neighbors;
  const Vec3* x = sp.position.data();
  const Vec3* v = sp.velocity.data();
  const Vec3* w = sp.angular_velocity.data();
  const double* rad = sp.radius.data();
  const double* mass = sp.contact_mass.data();
  const std::uint8_t* species = sp.species.data();
  const std::uint32_t* owner = nl.owner_.data();
  const std::uint32_t* nbr = nl.neighbors_.data();
  const ContactHistory* hist = nl.history_.data();
  const std::uint32_t ns = static_cast<std::uint32_t>(s.n_species);
  const Vec3* force = sp.force.data();
  const Vec3* torque = sp.torque.data();
  for (std::size_t c = 0; c < nb; ++c) {
    if (c < ahead) {
      const std::uint32_t k_next = kept[nb + c];
      const std::uint32_t j_next = nbr[k_next];
      __builtin_prefetch(hist + k_next, 1);
      __builtin_prefetch(x + j_next);
      __builtin_prefetch(v + j_next);
      __builtin_prefetch(w + j_next);
      __builtin_prefetch(force + j_next, 1);
      __builtin_prefetch(torque + j_next, 1);
    }
    const std::uint32_t k = kept[c];
    const std::uint32_t i = owner[k];
    const std::uint32_t j = nbr[k];
    b.i[c] = i;
    b.j[c] = j;
    b.entry[c] = k;
    b.pair[c] = species[i] * ns + species[j];
    const Vec3 d = x[i] - x[j];
    b.dx[c] = d.x;
    b.dy[c] = d.y;
    b.dz[c] = d.z;
    b.ri[c] = rad[i];
    b.rj[c] = rad[j];
    b.mi[c] = mass[i];
    b.mj[c] = mass[j];
    const Vec3 vrel = v[i] - v[j];
    b.vx[c] = vrel.x;
    b.vy[c] = vrel.y;
    b.vz[c] = vrel.z;
    if constexpr (kSpin) {
      b.wix[c] = w[i].x;
      b.wiy[c] = w[i].y;
      b.wiz[c] = w[i].z;
      b.wjx[c] = w[j].x;
      b.wjy[c] = w[j].y;
      b.wjz[c] = w[j].z;
    }
    ContactHistory h = hist[k];
    h.touch(epoch);
    b.sx[c] = h.shear.x;
    b.sy[c] = h.shear.y;
    b.sz[c] = h.shear.z;
    b.mx[c] = h.rolling.x;
    b.my[c] = h.rolling.y;
    b.mz[c] = h.rolling.z;
    if constexpr (kMaxwell) b.bond[c] = h.bond;
  }
}

template <TangentialKind kTangential, RollingKind kRolling, CohesionKind kCohesion, bool kMaxwell>
void compute(const PairLoopScratch::PairFields& t, double dt, std::size_t nb,
             ContactBlock& __restrict b) {
  // Vectorised by the compiler (no `omp simd`: GCC 12 then keeps the Vec3 temporaries of the laws
  // in memory). It needs sqrt without errno (-fno-math-errno, solver/CMakeLists.txt) and the
  // restrict above, which tells it the table gathers do not alias the block.
  for (std::size_t c = 0; c < nb; ++c) {
    const std::uint32_t p = b.pair[c];
    const Vec3 d{b.dx[c], b.dy[c], b.dz[c]};
    const double r = std::sqrt(norm2(d));
    const double ri = b.ri[c];
    const double rj = b.rj[c];
    const double rsum = ri + rj;
    const Vec3 nrm = d * (1.0 / r);
    const double dn = rsum - r;
    // Without cohesion every kept pair overlaps (up to round-off at touching, where the laws
    // give zero). With cohesion the laws are evaluated at zero overlap for the pairs that only
    // attract, and their contact results are discarded.
    const bool touching = kCohesion == CohesionKind::kNone || dn > 0.0;
    // Spring histories of a kept pair that does not touch: left as they were (and not written
    // back, see scatter), or, with a bond law, written back as zero (ContactHistory).
    constexpr bool kApart = kCohesion != CohesionKind::kNone;
    const double overlap = touching ? dn : 0.0;
    const double mi = b.mi[c];
    const double mj = b.mj[c];
    const double reff = ri * rj / rsum;
    const Vec3 vrel{b.vx[c], b.vy[c], b.vz[c]};
    const double vn = dot(vrel, nrm);
    const contact::HertzResult hz =
        contact::hertz(hertz_of(t, p), overlap, vn, reff, mi * mj / (mi + mj));
    double fn = touching ? hz.force : 0.0;
    Vec3 f{};
    Vec3 ti{};
    Vec3 tj{};
    if constexpr (kTangential == TangentialKind::kHistory) {
      const Vec3 wi{b.wix[c], b.wiy[c], b.wiz[c]};
      const Vec3 wj{b.wjx[c], b.wjy[c], b.wjz[c]};
      // Lever arms to the contact point, as LIGGGHTS: r - dn/2 on each side.
      const double cri = ri - 0.5 * overlap;
      const double crj = rj - 0.5 * overlap;
      const Vec3 vt = vrel - nrm * vn + cross(nrm, wi * cri + wj * crj);
      const Vec3 shear0{b.sx[c], b.sy[c], b.sz[c]};
      Vec3 shear = shear0;
      const Vec3 ft = contact::tangential_history({t.friction[p]}, nrm, vt, dt, hz.kt, hz.gamma_t,
                                                  hz.force, shear);
      const Vec3 tor = cross(nrm, ft);
      f = pick(touching, ft, Vec3{});
      ti = pick(touching, tor * (-cri), Vec3{});
      tj = pick(touching, tor * (-crj), Vec3{});
      if constexpr (kMaxwell)
        shear = pick(touching, shear, Vec3{});
      else if constexpr (kApart)
        shear = pick(touching, shear, shear0);
      b.sx[c] = shear.x;
      b.sy[c] = shear.y;
      b.sz[c] = shear.z;
    }
    if constexpr (kRolling != RollingKind::kNone) {
      // I_r of Ai et al. (2011): 1 / (1/(I_i + m_i r_i^2) + 1/(I_j + m_j r_j^2)), I = 2/5 m r^2.
      const double inertia = 1.4 / (1.0 / (mi * ri * ri) + 1.0 / (mj * rj * rj));
      const Vec3 spin{b.wix[c] - b.wjx[c], b.wiy[c] - b.wjy[c], b.wiz[c] - b.wjz[c]};
      const contact::RollingInput in{nrm, spin, dt, reff, hz.kn, hz.kt, hz.force, inertia};
      const Vec3 spring0{b.mx[c], b.my[c], b.mz[c]};
      Vec3 spring = spring0;
      const Vec3 mr = contact::rolling_torque<kRolling>(
          {t.rolling_friction[p], t.rolling_damping[p]}, in, spring);
      ti += pick(touching, mr, Vec3{});
      tj -= pick(touching, mr, Vec3{});
      if constexpr (kMaxwell)
        spring = pick(touching, spring, Vec3{});
      else if constexpr (kApart)
        spring = pick(touching, spring, spring0);
      b.mx[c] = spring.x;
      b.my[c] = spring.y;
      b.mz[c] = spring.z;
    }
    if constexpr (kCohesion == CohesionKind::kTruncatedHarmonic) {
      // A pair without cohesion has strength 0 in the table, for which the law gives 0.
      fn += contact::cohesion_force({t.strength[p], t.s_eq[p], t.s_max[p]}, r, 0.5 * rsum);
    }
    if constexpr (kMaxwell) {
      // On every bonded pair (within the cohesion cut-off, in tension or compression); a pair
      // beyond it has no bond and its element restarts unstressed when it bonds again. A pair
      // without a Maxwell element has stiffness 0 in the table.
      const bool bonded = r <= t.s_max[p] * 0.5 * rsum;
      const double e =
          contact::maxwell_elongation({t.maxwell_decay[p], t.maxwell_gain[p]}, b.bond[c], vn);
      const double kept_e = bonded ? e : 0.0;
      fn += contact::maxwell_force(t.maxwell_stiffness[p], kept_e);
      b.bond[c] = kept_e;
    }
    f += nrm * fn;
    b.fx[c] = f.x;
    b.fy[c] = f.y;
    b.fz[c] = f.z;
    b.tix[c] = ti.x;
    b.tiy[c] = ti.y;
    b.tiz[c] = ti.z;
    b.tjx[c] = tj.x;
    b.tjy[c] = tj.y;
    b.tjz[c] = tj.z;
    b.touching[c] = touching;
  }
}

// Writes the block's results. Sphere j beyond `i_end` belongs to another thread: queued.
template <bool kMaxwell>
void scatter(System& s, const ContactBlock& b, std::size_t nb, std::uint64_t epoch,
             std::uint32_t i_end, std::vector<PairLoopScratch::Deferred>& deferred) {
  Vec3* force = s.spheres.force.data();
  Vec3* torque = s.spheres.torque.data();
  ContactHistory* hist = s.neighbors.history_.data();
  for (std::size_t c = 0; c < nb; ++c) {
    const std::uint32_t i = b.i[c];
    const std::uint32_t j = b.j[c];
    const Vec3 f{b.fx[c], b.fy[c], b.fz[c]};
    const Vec3 tj{b.tjx[c], b.tjy[c], b.tjz[c]};
    force[i] += f;
    torque[i] += Vec3{b.tix[c], b.tiy[c], b.tiz[c]};
    if (j < i_end) {
      force[j] -= f;
      torque[j] += tj;
    } else {
      deferred.push_back({j, -f, tj});
    }
    if (kMaxwell || b.touching[c]) {
      ContactHistory& h = hist[b.entry[c]];
      h.shear = {b.sx[c], b.sy[c], b.sz[c]};
      h.rolling = {b.mx[c], b.my[c], b.mz[c]};
      if constexpr (kMaxwell) h.bond = b.bond[c];
      h.epoch = epoch;
    }
  }
}

template <TangentialKind kT, RollingKind kR, CohesionKind kC, bool kM>
void pair_range(System& s, const PairLoopScratch& scratch, std::size_t i0, std::size_t i1,
                std::uint32_t* kept, std::uint64_t epoch,
                std::vector<PairLoopScratch::Deferred>& deferred) {
  const PairLoopScratch::PairFields& fields = scratch.fields;
  const std::size_t m = find_interacting<kC>(s, i0, i1, kept);
  ContactBlock block;
  for (std::size_t c0 = 0; c0 < m; c0 += kBlock) {
    const std::size_t nb = std::min(kBlock, m - c0);
    const std::size_t ahead = std::min(kBlock, m - c0 - nb);
    gather<kT, kR, kM>(s, kept + c0, nb, ahead, epoch, block);
    compute<kT, kR, kC, kM>(fields, s.dt, nb, block);
    scatter<kM>(s, block, nb, epoch, static_cast<std::uint32_t>(i1), deferred);
  }
}

template <bool kMaxwell>
void fill_fields(const System& s, PairLoopScratch::PairFields& t) {
  const std::vector<PairConstants>& pairs = s.pair;
  for (auto* v : {&t.youngs, &t.shear, &t.damping, &t.friction, &t.rolling_friction,
                  &t.rolling_damping, &t.strength, &t.s_eq, &t.s_max})
    v->resize(pairs.size());
  for (std::size_t p = 0; p < pairs.size(); ++p) {
    const PairConstants& pc = pairs[p];
    t.youngs[p] = pc.hertz.effective_youngs;
    t.shear[p] = pc.hertz.effective_shear;
    t.damping[p] = pc.hertz.damping_factor;
    t.friction[p] = pc.tangential.friction;
    t.rolling_friction[p] = pc.rolling.rolling_friction;
    t.rolling_damping[p] = pc.rolling.rolling_damping;
    t.strength[p] = pc.cohesive ? pc.cohesion.strength : 0.0;
    t.s_eq[p] = pc.cohesion.s_eq;
    t.s_max[p] = pc.cohesion.s_max;
  }
  if constexpr (kMaxwell) {
    for (auto* v : {&t.maxwell_stiffness, &t.maxwell_decay, &t.maxwell_gain})
      v->resize(pairs.size());
    for (std::size_t p = 0; p < pairs.size(); ++p) {
      const contact::MaxwellStep step = contact::maxwell_step(pairs[p].maxwell, s.dt);
      t.maxwell_stiffness[p] = pairs[p].maxwell.stiffness;
      t.maxwell_decay[p] = step.decay;
      t.maxwell_gain[p] = step.gain;
    }
  }
}

// One walk of the neighbour list for both drainage passes: the fluid-network pairs within the
// drag range with their weights (if drag), and the pairs within the pore kernel's support (if
// pore), each in list order.
void collect_drainage_pairs(const System& s, bool drag, bool pore, PairLoopScratch& scratch) {
  const SphereArrays& sp = s.spheres;
  const NeighborList& nl = s.neighbors;
  const std::size_t n = sp.size();
  const std::size_t ns = s.n_species;
  std::vector<PairLoopScratch::DrainagePair>& pairs = scratch.drainage_pairs;
  std::vector<PairLoopScratch::PorePair>& pore_pairs = scratch.pore_pairs;
  pairs.clear();
  pore_pairs.clear();
  const SpeciesIndex fluid = s.drainage.fluid;
  const double f = s.drainage.params.range_factor;
  const double inv_f2 = 1.0 / (f * f);
  const double fp = pore ? s.drainage.pore_pressure->range_factor : 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const PairConstants* row = s.pair.data() + sp.species[i] * ns;
    const bool i_fluid = sp.species[i] == fluid;
    for (std::uint32_t k = nl.offsets_[i]; k < nl.offsets_[i + 1]; ++k) {
      const std::uint32_t j = nl.neighbors_[k];
      const PairConstants& pc = row[sp.species[j]];
      const bool with_drag = drag && pc.drainage;
      const bool with_pore = pore && pc.pore;
      if (!with_drag && !with_pore) continue;
      const Vec3 d = sp.position[i] - sp.position[j];
      const double r2 = norm2(d);
      const double rsum = sp.radius[i] + sp.radius[j];
      if (with_drag) {
        const double w = contact::drainage_weight(r2, inv_f2 / (rsum * rsum));
        if (w > 0.0)
          pairs.push_back({static_cast<std::uint32_t>(i_fluid ? i : j),
                           static_cast<std::uint32_t>(i_fluid ? j : i), w});
      }
      if (with_pore) {
        const double support = fp * rsum;
        if (r2 < support * support)
          pore_pairs.push_back({static_cast<std::uint32_t>(i), j, std::sqrt(r2), d});
      }
    }
  }
}

// The coefficient c_f = (mu / k) V_f / W_f of every fluid sphere (laws.h), from the weight sum
// W_f over its network partners within the drag range (the collected pairs); 0 for all other
// spheres.
void drainage_coefficients(const System& s, PairLoopScratch& scratch) {
  const SphereArrays& sp = s.spheres;
  const std::size_t n = sp.size();
  std::vector<double>& wsum = scratch.drainage_weight_sum;
  std::vector<double>& coef = scratch.drainage_coefficient;
  wsum.assign(n, 0.0);
  coef.assign(n, 0.0);
  for (const PairLoopScratch::DrainagePair& q : scratch.drainage_pairs) wsum[q.fluid] += q.weight;
  const SpeciesIndex fluid = s.drainage.fluid;
  for (std::size_t i = 0; i < n; ++i) {
    if (sp.species[i] != fluid) continue;
    const double r = sp.radius[i];
    coef[i] = contact::drainage_coefficient(s.drainage.params, sphere_volume(r), wsum[i]);
  }
}

// The volume fraction phi_i = sum_j V_j W(r_ij, f_p (r_i + r_j)) of every fluid sphere (laws.h),
// itself included, from the collected pore pairs; 0 for the other rows.
void pore_volume_fractions_of(const System& s, const std::vector<PairLoopScratch::PorePair>& pairs,
                              std::vector<double>& phi) {
  const SphereArrays& sp = s.spheres;
  const std::size_t n = sp.size();
  const SpeciesIndex fluid = s.drainage.fluid;
  const double fp = s.drainage.pore_pressure->range_factor;
  phi.assign(n, 0.0);
  for (std::size_t i = 0; i < n; ++i)
    if (sp.species[i] == fluid)
      phi[i] = sphere_volume(sp.radius[i]) * contact::pore_kernel(0.0, 2.0 * fp * sp.radius[i]);
  for (const PairLoopScratch::PorePair& q : pairs) {
    const double w = contact::pore_kernel(q.r, fp * (sp.radius[q.i] + sp.radius[q.j]));
    if (sp.species[q.i] == fluid) phi[q.i] += sphere_volume(sp.radius[q.j]) * w;
    if (sp.species[q.j] == fluid) phi[q.j] += sphere_volume(sp.radius[q.i]) * w;
  }
}

// The pore-pressure pair forces F_ij = -V_i V_j (P_i + P_j) W'(r) / r (x_i - x_j), P = p / phi^2
// (laws.h), added to the force arrays. The reference phi0 is recorded at the first call after the
// mechanism switched on (System::pore_reference empty), so the prepared state is unstressed.
void pore_pressure_forces(System& s, PairLoopScratch& scratch) {
  SphereArrays& sp = s.spheres;
  const std::size_t n = sp.size();
  const contact::PorePressureParams& pp = *s.drainage.pore_pressure;
  std::vector<double>& phi = scratch.pore_phi;
  std::vector<double>& big_p = scratch.pore_p_over_phi2;
  pore_volume_fractions_of(s, scratch.pore_pairs, phi);
  if (s.pore_reference.size() != n) s.pore_reference = phi;
  big_p.assign(n, 0.0);
  for (std::size_t i = 0; i < n; ++i)
    if (phi[i] > 0.0)
      big_p[i] =
          contact::pore_pressure(pp.bulk_modulus, phi[i], s.pore_reference[i]) / (phi[i] * phi[i]);
  for (const PairLoopScratch::PorePair& q : scratch.pore_pairs) {
    if (big_p[q.i] + big_p[q.j] == 0.0) continue;
    const Vec3 f = contact::pore_pressure_force(
        sphere_volume(sp.radius[q.i]), sphere_volume(sp.radius[q.j]), big_p[q.i], big_p[q.j], q.r,
        pp.range_factor * (sp.radius[q.i] + sp.radius[q.j]), q.d);
    sp.force[q.i] += f;
    sp.force[q.j] -= f;
  }
}

// Thread t evaluates spheres [bounds[t], bounds[t+1]): contiguous ranges with about equal numbers
// of list entries. They change only with the list, so they are made once per build.
void partition(const System& s, int threads, PairLoopScratch& scratch) {
  const std::size_t n = s.spheres.size();
  const auto& offsets = s.neighbors.offsets_;
  const auto t_count = static_cast<std::size_t>(threads);
  scratch.bounds.assign(t_count + 1, 0);
  scratch.bounds[t_count] = static_cast<std::uint32_t>(n);
  for (std::size_t t = 1; t < t_count; ++t) {
    const std::size_t target = s.neighbors.entries() * t / t_count;
    const auto it =
        std::lower_bound(offsets.begin(), offsets.begin() + static_cast<std::ptrdiff_t>(n), target);
    scratch.bounds[t] =
        std::max(scratch.bounds[t - 1], static_cast<std::uint32_t>(it - offsets.begin()));
  }
  scratch.bounds_build = s.neighbors.builds();
  scratch.bounds_threads = threads;
  scratch.deferred.resize(t_count);
}

template <TangentialKind kT, RollingKind kR, CohesionKind kC, bool kM>
void pair_loop(System& s, PairLoopScratch& scratch, std::uint64_t epoch) {
  const int threads = std::max(1, s.threads);
  if (scratch.bounds_threads != threads || scratch.bounds_build != s.neighbors.builds())
    partition(s, threads, scratch);
  scratch.interacting.resize(s.neighbors.entries());
  fill_fields<kM>(s, scratch.fields);
  const std::uint32_t* offsets = s.neighbors.offsets_.data();
  auto run = [&](std::size_t t) {
    const std::size_t i0 = scratch.bounds[t];
    const std::size_t i1 = scratch.bounds[t + 1];
    scratch.deferred[t].clear();
    // Each range compacts into its own slice of the scratch, starting at its first entry.
    pair_range<kT, kR, kC, kM>(s, scratch, i0, i1, scratch.interacting.data() + offsets[i0], epoch,
                               scratch.deferred[t]);
  };
  if (threads == 1) {
    run(0);
    return;
  }
#pragma omp parallel num_threads(threads)
  {
#ifdef _OPENMP
    const auto t = static_cast<std::size_t>(omp_get_thread_num());
#else
    const std::size_t t = 0;
#endif
    run(t);
#pragma omp barrier
    // Updates of this thread's spheres queued by the threads before it, in thread order.
    const std::uint32_t lo = scratch.bounds[t];
    const std::uint32_t hi = scratch.bounds[t + 1];
    Vec3* force = s.spheres.force.data();
    Vec3* torque = s.spheres.torque.data();
    for (std::size_t u = 0; u < t; ++u) {
      for (const PairLoopScratch::Deferred& d : scratch.deferred[u]) {
        if (d.sphere < lo || d.sphere >= hi) continue;
        force[d.sphere] += d.force;
        torque[d.sphere] += d.torque;
      }
    }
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
        const Vec3 ft = contact::tangential_history(pc.tangential, nrm, vt, s.dt, hz.kt, hz.gamma_t,
                                                    hz.force, hist.shear);
        f += ft;
        sp.torque[i] -= cross(nrm, ft) * cri;
      }
      if constexpr (kRolling != RollingKind::kNone) {
        const contact::RollingInput in{nrm,      sp.angular_velocity[i], s.dt, ri, hz.kn, hz.kt,
                                       hz.force, 1.4 * mi * ri * ri};
        sp.torque[i] += contact::rolling_torque<kRolling>(pc.rolling, in, hist.rolling);
      }
      sp.force[i] += f;
      wall.force -= f;
    }
  }
}

template <TangentialKind kT, RollingKind kR>
void dispatch_cohesion(System& s, PairLoopScratch& scratch, std::uint64_t epoch) {
  constexpr CohesionKind kTH = CohesionKind::kTruncatedHarmonic;
  // A Maxwell element lives on cohesive bonds only (System::enable_maxwell enforces it).
  if (s.models.cohesion == kTH && s.models.bond_viscosity == BondViscosityKind::kMaxwell)
    pair_loop<kT, kR, kTH, true>(s, scratch, epoch);
  else if (s.models.cohesion == kTH)
    pair_loop<kT, kR, kTH, false>(s, scratch, epoch);
  else
    pair_loop<kT, kR, CohesionKind::kNone, false>(s, scratch, epoch);
  wall_loop<kT, kR>(s, epoch);
}

template <TangentialKind kT>
void dispatch_rolling(System& s, PairLoopScratch& scratch, std::uint64_t epoch) {
  switch (s.models.rolling) {
    case RollingKind::kNone:
      return dispatch_cohesion<kT, RollingKind::kNone>(s, scratch, epoch);
    case RollingKind::kEpsd:
      return dispatch_cohesion<kT, RollingKind::kEpsd>(s, scratch, epoch);
    case RollingKind::kEpsd2:
      return dispatch_cohesion<kT, RollingKind::kEpsd2>(s, scratch, epoch);
  }
}

}  // namespace

std::vector<double> System::pore_volume_fractions() const {
  std::vector<double> phi;
  if (models.drainage == DrainageKind::kDarcy && drainage.pore_pressure) {
    PairLoopScratch scratch;  // a diagnostic: its own walk, the force evaluation's untouched
    collect_drainage_pairs(*this, false, true, scratch);
    pore_volume_fractions_of(*this, scratch.pore_pairs, phi);
  }
  return phi;
}

double System::pore_energy() const {
  if (pore_fluid) {  // the Biot pore fluid's, at the fluid content of the last evaluation
    const std::vector<double>& phi = pore_fluid_.phi;
    if (pore_fluid_reference.size() != phi.size()) return 0.0;
    double u = 0.0;
    for (std::size_t i = 0; i < phi.size(); ++i)
      u += sphere_volume(spheres.radius[i]) *
           contact::biot_energy_density(pore_fluid->params, phi[i], pore_fluid_reference[i],
                                        pore_fluid_content[i]);
    return u;
  }
  if (models.drainage != DrainageKind::kDarcy || !drainage.pore_pressure) return 0.0;
  const std::vector<double> phi = pore_volume_fractions();
  if (pore_reference.size() != phi.size()) return 0.0;  // not recorded yet: the reference state
  double u = 0.0;
  for (std::size_t i = 0; i < phi.size(); ++i)
    if (phi[i] > 0.0)
      u += sphere_volume(spheres.radius[i]) *
           contact::pore_energy_density(drainage.pore_pressure->bulk_modulus, phi[i],
                                        pore_reference[i]);
  return u;
}

void System::compute_forces() {
  ++epoch_;
  SphereArrays& sp = spheres;
  const std::size_t n = sp.size();
  const Vec3 g = body_forces.gravity;
  const bool central = body_forces.central;
  const Vec3 c = body_forces.central_centre;
  const double a = body_forces.central_acceleration;
  const int nt = std::max(1, threads);
#pragma omp parallel for num_threads(nt) if (nt > 1) schedule(static)
  for (std::size_t i = 0; i < n; ++i) {
    const double m = sp.mass[i];
    Vec3 f = g * m;
    if (central) {
      const Vec3 d = sp.position[i] - c;
      const double r2 = norm2(d);
      if (r2 > 0.0) f -= d * (m * a / std::sqrt(r2));
    }
    sp.force[i] = f;
    sp.torque[i] = {};
  }
  if (models.tangential == TangentialKind::kHistory)
    dispatch_rolling<TangentialKind::kHistory>(*this, pair_scratch_, epoch_);
  else
    dispatch_rolling<TangentialKind::kNone>(*this, pair_scratch_, epoch_);
  if (models.drainage == DrainageKind::kDarcy) {
    collect_drainage_pairs(*this, true, drainage.pore_pressure.has_value(), pair_scratch_);
    drainage_coefficients(*this, pair_scratch_);
    if (drainage.pore_pressure) pore_pressure_forces(*this, pair_scratch_);
  }
  if (pore_fluid) pore_fluid_forces();
}

}  // namespace tetragel
