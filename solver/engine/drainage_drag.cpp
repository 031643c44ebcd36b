// The Darcy drag's time update (docs/mechanisms.md §2): implicit in each half kick.
//
// With drainage on, each half kick of the velocity Verlet step is
//   M v' = M v + h F - h G v',   h = dt / 2,
// the conservative forces F explicit, the drag implicit: G is the drag's damping matrix, the sum
// over the fluid-network pairs p of gamma_p J_p^T J_p, with J_p v = u_p = v_f - (V_b + omega_b x
// a_p) the pair's relative velocity (a_p the network sphere's arm from its body's centre; a free
// network sphere has no arm). So after the explicit kick (v* = v + h M^-1 F) the velocities solve
//   (M + h G) v' = M v*.
// Why implicit in both halves: under a steady force the split update (kick, drift, kick, then
// the drag) drifts a body through its fluid at (x/2) coth(x/2) F / Gamma, x the step number
// dt Gamma / m, because the drift uses velocities that the drag has not seen; with both half
// kicks implicit the steady state is G v = F exactly, Darcy's flux, whatever x. The matrix is
// symmetric positive definite, so the update dissipates (v'^T M v' <= v*^T M v*) and is stable
// for any drag; a uniform translation is in G's null space and every pair's impulse is equal
// and opposite, so the exact solution conserves momentum.
//
// The system is solved by conjugate gradients with a diagonal preconditioner, from v* (for a weak
// drag the first iterate is the explicit drag) or warm from v* plus the previous solve's
// correction, whichever leaves the smaller residual; it stops at kDragSolveTolerance of the cold
// residual. The small momentum error of an inexact solve is removed by a uniform shift of the
// coupled velocities (in G's null space). The pair list (gamma_p = c_f w from the coefficient
// pass's pairs, arms, preconditioner) is built once per force evaluation and serves the step's
// second half kick and the next step's first (the positions are the same).
#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "solver/engine/system.h"

namespace tetragel {

void System::build_drag_links(double h) {
  DragLinks& d = drag_;
  d.epoch = ~std::uint64_t{0};  // valid once complete (a throw below leaves it invalid)
  d.pairs.clear();
  SphereArrays& sp = spheres;
  const TetrapodArrays& t = tetrapods;
  const std::size_t nb = t.size();
  const std::size_t nl = n_free + nb;  // translational nodes: free spheres, then bodies
  const std::vector<double>& c = pair_scratch_.drainage_coefficient;
  if (c.size() != sp.size()) {  // before the first force evaluation with drainage
    d.epoch = epoch_;
    d.h = h;
    return;
  }
  for (const PairLoopScratch::DrainagePair& q : pair_scratch_.drainage_pairs) {
    const std::size_t f = q.fluid, m = q.other;
    if (c[f] <= 0.0) continue;
    if (f >= n_free)
      throw std::invalid_argument("drainage: the fluid spheres must be free spheres");
    DragLinks::Pair p{q.fluid, q.other, c[f] * q.weight, {}};
    if (m >= n_free) {
      const std::size_t body = (m - n_free) / 4;
      p.partner = static_cast<std::uint32_t>(n_free + body);
      p.arm = sp.position[m] - t.position[body];
    }
    d.pairs.push_back(p);
  }
  // Masses, and the preconditioner: the inverse diagonal of M + h G (per component for the
  // rotations). Coupled nodes (those with a pair) carry the momentum correction.
  d.mass.assign(nl, 0.0);
  d.diag_lin.assign(nl, 0.0);
  d.diag_ang.assign(nb, {});
  for (std::size_t i = 0; i < n_free; ++i) d.mass[i] = sp.mass[i];
  for (std::size_t b = 0; b < nb; ++b) d.mass[n_free + b] = t.mass;
  for (const DragLinks::Pair& p : d.pairs) {
    const double g = h * p.gamma;
    d.diag_lin[p.fluid] += g;
    d.diag_lin[p.partner] += g;
    if (p.partner >= n_free) {
      const Vec3& a = p.arm;
      const double a2 = norm2(a);
      d.diag_ang[p.partner - n_free] += Vec3{a2 - a.x * a.x, a2 - a.y * a.y, a2 - a.z * a.z} * g;
    }
  }
  d.coupled.assign(nl, 0);
  d.coupled_mass = 0.0;
  for (std::size_t i = 0; i < nl; ++i) {
    d.coupled[i] = d.diag_lin[i] > 0.0;
    if (d.coupled[i]) d.coupled_mass += d.mass[i];
    d.diag_lin[i] = 1.0 / (d.diag_lin[i] + d.mass[i]);
  }
  for (Vec3& a : d.diag_ang)
    a = {1.0 / (a.x + t.inertia), 1.0 / (a.y + t.inertia), 1.0 / (a.z + t.inertia)};
  d.epoch = epoch_;
  d.h = h;
}

void System::drainage_drag(double h) {
  if (drag_.epoch != epoch_ || drag_.h != h) build_drag_links(h);
  DragLinks& d = drag_;
  if (d.pairs.empty()) return;
  SphereArrays& sp = spheres;
  TetrapodArrays& t = tetrapods;
  const std::size_t nb = t.size();
  const std::size_t nl = n_free + nb;
  const double inv_inertia = nb > 0 ? 1.0 / t.inertia : 0.0;
  const std::vector<double>& mass = d.mass;
  const std::vector<double>& dl = d.diag_lin;
  const std::vector<Vec3>& da = d.diag_ang;

  // y = G x (h G without the factor h), for generalized velocities (linear x_l, angular x_a).
  auto damping = [&](const std::vector<Vec3>& xl, const std::vector<Vec3>& xa,
                     std::vector<Vec3>& yl, std::vector<Vec3>& ya) {
    std::fill(yl.begin(), yl.end(), Vec3{});
    std::fill(ya.begin(), ya.end(), Vec3{});
    for (const DragLinks::Pair& p : d.pairs) {
      Vec3 u = xl[p.fluid] - xl[p.partner];
      const bool body = p.partner >= n_free;
      if (body) u -= cross(xa[p.partner - n_free], p.arm);
      const Vec3 force = u * p.gamma;  // the drag on the partner
      yl[p.fluid] += force;
      yl[p.partner] -= force;
      if (body) ya[p.partner - n_free] -= cross(p.arm, force);
    }
  };

  std::vector<Vec3>& xl = d.x_lin;
  std::vector<Vec3>& xa = d.x_ang;
  std::vector<Vec3>& rl = d.r_lin;
  std::vector<Vec3>& ra = d.r_ang;
  std::vector<Vec3>& pl = d.p_lin;
  std::vector<Vec3>& pa = d.p_ang;
  std::vector<Vec3>& ql = d.q_lin;
  std::vector<Vec3>& qa = d.q_ang;
  for (std::vector<Vec3>* v : {&xl, &rl, &pl, &ql}) v->assign(nl, {});
  for (std::vector<Vec3>* v : {&xa, &ra, &pa, &qa}) v->assign(nb, {});
  for (std::size_t i = 0; i < n_free; ++i) xl[i] = sp.velocity[i];
  for (std::size_t b = 0; b < nb; ++b) {
    xl[n_free + b] = t.velocity[b];
    xa[b] = t.angular_momentum[b] * inv_inertia;
  }
  Vec3 p0{};
  for (std::size_t i = 0; i < nl; ++i) p0 += xl[i] * mass[i];

  // r = M v* - (M + h G) v* = -h G v*.
  damping(xl, xa, rl, ra);
  for (Vec3& r : rl) r *= -h;
  for (Vec3& r : ra) r *= -h;
  // z = P^-1 r, P the diagonal of M + h G.
  auto precondition = [&](const std::vector<Vec3>& r_l, const std::vector<Vec3>& r_a,
                          std::vector<Vec3>& z_l, std::vector<Vec3>& z_a) {
    for (std::size_t i = 0; i < nl; ++i) z_l[i] = r_l[i] * dl[i];
    for (std::size_t b = 0; b < nb; ++b)
      z_a[b] = {r_a[b].x * da[b].x, r_a[b].y * da[b].y, r_a[b].z * da[b].z};
  };
  // y = (M + h G) x.
  auto apply = [&](const std::vector<Vec3>& x_l, const std::vector<Vec3>& x_a,
                   std::vector<Vec3>& y_l, std::vector<Vec3>& y_a) {
    damping(x_l, x_a, y_l, y_a);
    for (std::size_t i = 0; i < nl; ++i) y_l[i] = y_l[i] * h + x_l[i] * mass[i];
    for (std::size_t b = 0; b < nb; ++b) y_a[b] = y_a[b] * h + x_a[b] * t.inertia;
  };
  auto dot_all = [&](const std::vector<Vec3>& al, const std::vector<Vec3>& aa,
                     const std::vector<Vec3>& bl, const std::vector<Vec3>& ba) {
    double s = 0.0;
    for (std::size_t i = 0; i < nl; ++i) s += dot(al[i], bl[i]);
    for (std::size_t b = 0; b < nb; ++b) s += dot(aa[b], ba[b]);
    return s;
  };
  std::vector<Vec3>& zl = d.z_lin;
  std::vector<Vec3>& za = d.z_ang;
  zl.resize(nl);
  za.resize(nb);
  precondition(rl, ra, zl, za);
  double rz = dot_all(rl, ra, zl, za);
  const double stop = kDragSolveTolerance * kDragSolveTolerance * rz;
  // Warm start: the previous solve's correction (half a step ago, nearly the same G and v*), kept
  // when its residual is the smaller; the stop stays relative to the cold residual.
  std::vector<Vec3>& vsl = d.v_star_lin;
  std::vector<Vec3>& vsa = d.v_star_ang;
  vsl = xl;
  vsa = xa;
  if (rz > stop && d.delta_lin.size() == nl && d.delta_ang.size() == nb) {
    apply(d.delta_lin, d.delta_ang, ql, qa);  // the warm residual r - A delta, into q
    for (std::size_t i = 0; i < nl; ++i) ql[i] = rl[i] - ql[i];
    for (std::size_t b = 0; b < nb; ++b) qa[b] = ra[b] - qa[b];
    precondition(ql, qa, pl, pa);
    const double rz_warm = dot_all(ql, qa, pl, pa);
    if (rz_warm < rz) {
      for (std::size_t i = 0; i < nl; ++i) xl[i] += d.delta_lin[i];
      for (std::size_t b = 0; b < nb; ++b) xa[b] += d.delta_ang[b];
      rl.swap(ql);
      ra.swap(qa);
      zl.swap(pl);
      za.swap(pa);
      rz = rz_warm;
    }
  }
  pl = zl;  // p = z
  pa = za;
  int iterations = 0;
  while (rz > stop && rz > 0.0) {
    if (++iterations > kDragSolveMaxIterations)
      throw std::runtime_error(
          "the drainage drag's implicit solve did not converge in " +
          std::to_string(kDragSolveMaxIterations) + " iterations (drag step number " +
          std::to_string(drag_step_number()) + "): the drag is too strong for this time step");
    apply(pl, pa, ql, qa);
    const double alpha = rz / dot_all(pl, pa, ql, qa);
    for (std::size_t i = 0; i < nl; ++i) {
      xl[i] += pl[i] * alpha;
      rl[i] -= ql[i] * alpha;
    }
    for (std::size_t b = 0; b < nb; ++b) {
      xa[b] += pa[b] * alpha;
      ra[b] -= qa[b] * alpha;
    }
    precondition(rl, ra, zl, za);
    const double rz_new = dot_all(rl, ra, zl, za);
    const double beta = rz_new / rz;
    rz = rz_new;
    for (std::size_t i = 0; i < nl; ++i) pl[i] = zl[i] + pl[i] * beta;
    for (std::size_t b = 0; b < nb; ++b) pa[b] = za[b] + pa[b] * beta;
  }
  ++d.stats.solves;
  d.stats.iterations += static_cast<std::uint64_t>(iterations);
  d.stats.max_iterations = std::max(d.stats.max_iterations, iterations);
  d.delta_lin.resize(nl);
  d.delta_ang.resize(nb);
  for (std::size_t i = 0; i < nl; ++i) d.delta_lin[i] = xl[i] - vsl[i];
  for (std::size_t b = 0; b < nb; ++b) d.delta_ang[b] = xa[b] - vsa[b];

  // The exact solution conserves momentum; remove an inexact solve's error by a uniform shift of
  // the coupled nodes (a rigid translation: no pair's relative velocity changes).
  Vec3 p1{};
  for (std::size_t i = 0; i < nl; ++i) p1 += xl[i] * mass[i];
  const Vec3 shift = (p1 - p0) * (1.0 / d.coupled_mass);
  for (std::size_t i = 0; i < nl; ++i)
    if (d.coupled[i]) xl[i] -= shift;
  // Written back for the coupled nodes only (the others' velocities are untouched, bit for bit).
  for (std::size_t i = 0; i < n_free; ++i)
    if (d.coupled[i]) sp.velocity[i] = xl[i];
  for (std::size_t b = 0; b < nb; ++b)
    if (d.coupled[n_free + b]) {
      t.velocity[b] = xl[n_free + b];
      t.angular_momentum[b] = xa[b] * t.inertia;
    }
}

}  // namespace tetragel
