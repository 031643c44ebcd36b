// The Darcy drag's time update (docs/mechanisms.md §2): implicit in each half kick.
//
// With drainage on, each half kick of the velocity Verlet step is
//   M v' = M v + h F - h G v',   h = dt / 2,
// the conservative forces F explicit, the drag implicit: G is the drag's damping matrix, the sum
// over the fluid-network pairs p of gamma_p J_p^T J_p, with J_p v = u_p = v_f - (V_b + omega_b x
// a_p) the pair's relative velocity (a_p the network sphere's arm from its body's centre; a free
// network sphere has no arm). So after the explicit kick (v* = v + h M^-1 F) the velocities solve
//   A v' = M v*,   A = M + h G.
// Why implicit in both halves: under a steady force the split update (kick, drift, kick, then
// the drag) drifts a body through its fluid at (x/2) coth(x/2) F / Gamma, x the step number
// dt Gamma / m, because the drift uses velocities that the drag has not seen; with both half
// kicks implicit the steady state is G v = F exactly, Darcy's flux, whatever x. A is symmetric
// positive definite, so the update dissipates (v'^T M v' <= v*^T M v*) and is stable for any
// drag; a uniform translation is in G's null space and every pair's impulse is equal and
// opposite, so the exact solution conserves momentum.
//
// Every pair joins a fluid sphere to a network node (a tetrapod or a free network sphere), never
// two fluid spheres, so A's fluid block is diagonal: d_f I, d_f = m_f + h sum_p gamma_p. The
// fluid is eliminated exactly and the conjugate gradients run on the network alone, the Schur
// complement
//   S = A_nn - A_nf D^-1 A_fn,   S v_n' = M_n v_n* - A_nf D^-1 M_f v_f*,
//   v_f' = D^-1 (M_f v_f* - A_fn v_n'),
// preconditioned by S's own 6 x 6 diagonal blocks (inverted through their Cholesky factors).
// The pairs of one fluid sphere with one node are summed into a link C = h sum_p gamma_p
// [I, -[a_p]x] (C x = g V + omega x c), so a link stands for all the pairs it sums. On the shared
// benchmark scene (tetragel-bench --case drainage) this takes 2.0 and 3.3 iterations per half kick
// at k = 1e-12 and 1e-13 m^2, against 5.4 and 9.6 of the full system's CG with a diagonal
// preconditioner (docs/mechanisms.md §2 has the throughputs).
//
// The CG starts from v_n* or warm from v_n* plus the previous solve's correction, whichever
// leaves the smaller residual, and stops at kDragSolveTolerance of the cold residual. The small
// momentum error of an inexact solve is removed by a uniform shift of the coupled velocities (in
// G's null space). The links and blocks are built once per force evaluation and serve the step's
// second half kick and the next step's first (the positions are the same).
#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "solver/engine/system.h"

namespace tetragel {
namespace {

using NodeVector = DragNodeVector;
using Block = std::array<double, 36>;  // a symmetric 6 x 6 block, row-major

// b(r0 + i, c0 + j) += s [v]x(i, j), [v]x the matrix of v x (.).
void add_skew(Block& b, int r0, int c0, const Vec3& v, double s) {
  auto at = [&](int i, int j) -> double& {
    return b[static_cast<std::size_t>((r0 + i) * 6 + c0 + j)];
  };
  at(0, 1) -= s * v.z;
  at(0, 2) += s * v.y;
  at(1, 0) += s * v.z;
  at(1, 2) -= s * v.x;
  at(2, 0) -= s * v.y;
  at(2, 1) += s * v.x;
}

// The lower-right 3 x 3 block += s (|v|^2 I - v v^T) (= s [v]x^T [v]x).
void add_gram(Block& b, const Vec3& v, double s) {
  const double c[3] = {v.x, v.y, v.z};
  const double v2 = norm2(v);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      b[static_cast<std::size_t>((3 + i) * 6 + 3 + j)] += s * ((i == j ? v2 : 0.0) - c[i] * c[j]);
}

// The Cholesky factor L (lower, L L^T = a) of a symmetric positive definite block; false if it
// is not one.
bool cholesky(const Block& a, Block& l) {
  l.fill(0.0);
  auto at = [&](int i, int j) -> double& { return l[static_cast<std::size_t>(i * 6 + j)]; };
  for (int j = 0; j < 6; ++j) {
    double d = a[static_cast<std::size_t>(j * 6 + j)];
    for (int k = 0; k < j; ++k) d -= at(j, k) * at(j, k);
    if (!(d > 0.0)) return false;
    at(j, j) = std::sqrt(d);
    for (int i = j + 1; i < 6; ++i) {
      double s = a[static_cast<std::size_t>(i * 6 + j)];
      for (int k = 0; k < j; ++k) s -= at(i, k) * at(j, k);
      at(i, j) = s / at(j, j);
    }
  }
  return true;
}

// x = (L L^T)^-1 r.
NodeVector cholesky_solve(const Block& l, const NodeVector& r) {
  auto at = [&](int i, int j) { return l[static_cast<std::size_t>(i * 6 + j)]; };
  const double b[6] = {r.lin.x, r.lin.y, r.lin.z, r.ang.x, r.ang.y, r.ang.z};
  double y[6], x[6];
  for (int i = 0; i < 6; ++i) {
    double s = b[i];
    for (int k = 0; k < i; ++k) s -= at(i, k) * y[k];
    y[i] = s / at(i, i);
  }
  for (int i = 5; i >= 0; --i) {
    double s = y[i];
    for (int k = i + 1; k < 6; ++k) s -= at(k, i) * x[k];
    x[i] = s / at(i, i);
  }
  return {{x[0], x[1], x[2]}, {x[3], x[4], x[5]}};
}

// y = B x.
NodeVector times(const Block& b, const NodeVector& x) {
  const double v[6] = {x.lin.x, x.lin.y, x.lin.z, x.ang.x, x.ang.y, x.ang.z};
  double y[6];
  for (int i = 0; i < 6; ++i) {
    double s = 0.0;
    for (int j = 0; j < 6; ++j) s += b[static_cast<std::size_t>(i * 6 + j)] * v[j];
    y[i] = s;
  }
  return {{y[0], y[1], y[2]}, {y[3], y[4], y[5]}};
}

double dot(const NodeVector& a, const NodeVector& b) {
  return tetragel::dot(a.lin, b.lin) + tetragel::dot(a.ang, b.ang);
}

// C x, the link's fluid-side velocity of the node's motion x.
Vec3 link_velocity(const DragLink& l, const NodeVector& x) {
  return x.lin * l.g + cross(x.ang, l.c);
}

// C^T s, the node's generalized impulse of a fluid-side s.
NodeVector link_impulse(const DragLink& l, const Vec3& s) { return {s * l.g, cross(l.c, s)}; }

}  // namespace

void System::build_drag_links(double h) {
  DragLinks& d = drag_;
  d.epoch = ~std::uint64_t{0};  // valid once complete (a throw below leaves it invalid)
  d.fluid_row.clear();
  d.link_offsets.assign(1, 0);
  d.fluid_mass.clear();
  d.fluid_inv_diag.clear();
  d.links.clear();
  d.node_row.clear();
  d.node_mass.clear();
  d.node_block.clear();
  d.node_precondition.clear();
  d.coupled_mass = 0.0;
  const SphereArrays& sp = spheres;
  const TetrapodArrays& t = tetrapods;
  const std::size_t nl = n_free + t.size();  // translational rows: free spheres, then bodies
  const std::vector<double>& coef = pair_scratch_.drainage_coefficient;
  if (coef.size() != sp.size()) {  // before the first force evaluation with drainage
    d.epoch = epoch_;
    d.h = h;
    return;
  }
  for (const PairLoopScratch::DrainagePair& q : pair_scratch_.drainage_pairs)
    if (coef[q.fluid] > 0.0 && q.fluid >= n_free)
      throw std::invalid_argument("drainage: the fluid spheres must be free spheres");
  // Row -> index maps, all -1 between builds (each build resets the rows it set).
  if (d.row_fluid.size() != nl) d.row_fluid.assign(nl, -1);
  if (d.row_node.size() != nl) d.row_node.assign(nl, -1);
  // The pairs by fluid sphere (a counting sort: the list's order within each fluid sphere).
  std::vector<std::uint32_t>& pair_fluid = d.pair_fluid;  // fluid index of each pair, or none
  std::vector<std::uint32_t>& start = d.fluid_start;      // then each fluid sphere's first arm
  pair_fluid.clear();
  start.assign(1, 0);
  constexpr std::uint32_t kNone = ~std::uint32_t{0};
  for (const PairLoopScratch::DrainagePair& q : pair_scratch_.drainage_pairs) {
    if (coef[q.fluid] <= 0.0) {
      pair_fluid.push_back(kNone);
      continue;
    }
    std::int32_t& k = d.row_fluid[q.fluid];
    if (k < 0) {
      k = static_cast<std::int32_t>(d.fluid_row.size());
      d.fluid_row.push_back(q.fluid);
      start.push_back(0);
    }
    ++start[static_cast<std::size_t>(k) + 1];
    pair_fluid.push_back(static_cast<std::uint32_t>(k));
  }
  const std::size_t nf = d.fluid_row.size();
  for (std::size_t k = 0; k < nf; ++k) start[k + 1] += start[k];
  // Each pair as an arm {node, h gamma, a}, and the nodes' blocks of A: [[(m + g) I, -[c]x],
  // [[c]x, I_b + Q]], g, c, Q the sums over the node's pairs of h gamma, h gamma a and
  // h gamma (|a|^2 I - a a^T); the masses are added below.
  std::vector<DragLink>& arms = d.arms;
  arms.resize(start[nf]);
  std::vector<std::uint32_t>& fill = d.fluid_fill;
  fill.assign(start.begin(), start.end() - 1);
  for (std::size_t i = 0; i < pair_fluid.size(); ++i) {
    const std::uint32_t k = pair_fluid[i];
    if (k == kNone) continue;
    const PairLoopScratch::DrainagePair& q = pair_scratch_.drainage_pairs[i];
    std::uint32_t row = q.other;
    Vec3 a{};
    if (q.other >= n_free) {
      const std::size_t body = (q.other - n_free) / 4;
      row = static_cast<std::uint32_t>(n_free + body);
      a = sp.position[q.other] - t.position[body];
    }
    std::int32_t& node = d.row_node[row];
    if (node < 0) {
      node = static_cast<std::int32_t>(d.node_row.size());
      d.node_row.push_back(row);
      d.node_block.emplace_back();
      d.node_block.back().fill(0.0);
    }
    const double g = h * coef[q.fluid] * q.weight;
    Block& b = d.node_block[static_cast<std::size_t>(node)];
    for (int j = 0; j < 3; ++j) b[static_cast<std::size_t>(j * 6 + j)] += g;
    add_skew(b, 0, 3, a, -g);
    add_skew(b, 3, 0, a, g);
    add_gram(b, a, g);
    arms[fill[k]++] = {static_cast<std::uint32_t>(node), g, a};
  }
  const std::size_t nn = d.node_row.size();
  // Links: one fluid sphere's pairs with one node summed (its few pairs sorted by node).
  d.fluid_mass.resize(nf);
  d.fluid_inv_diag.resize(nf);
  for (std::size_t k = 0; k < nf; ++k) {
    std::sort(arms.begin() + start[k], arms.begin() + start[k + 1],
              [](const DragLink& x, const DragLink& y) { return x.node < y.node; });
    double diag = sp.mass[d.fluid_row[k]];
    d.fluid_mass[k] = diag;
    for (std::uint32_t i = start[k]; i < start[k + 1]; ++i) {
      const DragLink& arm = arms[i];  // its c is the arm a
      if (d.links.size() == d.link_offsets.back() || d.links.back().node != arm.node)
        d.links.push_back({arm.node, 0.0, {}});
      d.links.back().g += arm.g;
      d.links.back().c += arm.c * arm.g;
      diag += arm.g;
    }
    d.fluid_inv_diag[k] = 1.0 / diag;
    d.link_offsets.push_back(static_cast<std::uint32_t>(d.links.size()));
    d.coupled_mass += d.fluid_mass[k];
  }
  // The maps are done with: reset before anything below can throw.
  for (std::size_t k = 0; k < nf; ++k) d.row_fluid[d.fluid_row[k]] = -1;
  for (std::size_t n = 0; n < nn; ++n) d.row_node[d.node_row[n]] = -1;
  d.node_mass.resize(nn);
  d.node_precondition.resize(nn);
  std::vector<Block>& schur = d.node_precondition;  // S's blocks, factorised in place below
  for (std::size_t n = 0; n < nn; ++n) {
    const bool body = d.node_row[n] >= n_free;
    const double m = body ? t.mass : sp.mass[d.node_row[n]];
    // A free network sphere has no rotation here: a unit block that its zero right side leaves 0.
    const double inertia = body ? t.inertia : 1.0;
    d.node_mass[n] = m;
    d.coupled_mass += m;
    Block& a = d.node_block[n];
    for (int i = 0; i < 3; ++i) {
      a[static_cast<std::size_t>(i * 6 + i)] += m;
      a[static_cast<std::size_t>((3 + i) * 6 + 3 + i)] += inertia;
    }
    schur[n] = a;
  }
  // S's diagonal blocks: A_nn - sum over the node's links of C^T C / d_f, with C^T C =
  // [[g^2 I, -g [c]x], [g [c]x, |c|^2 I - c c^T]].
  for (std::size_t k = 0; k < nf; ++k)
    for (std::uint32_t i = d.link_offsets[k]; i < d.link_offsets[k + 1]; ++i) {
      const DragLink& l = d.links[i];
      const double w = d.fluid_inv_diag[k];
      Block& b = schur[l.node];
      for (int j = 0; j < 3; ++j) b[static_cast<std::size_t>(j * 6 + j)] -= w * l.g * l.g;
      add_skew(b, 0, 3, l.c, w * l.g);
      add_skew(b, 3, 0, l.c, -w * l.g);
      add_gram(b, l.c, -w);
    }
  for (std::size_t n = 0; n < nn; ++n) {
    // The block is positive definite in exact arithmetic; should round-off spoil it (a fluid
    // sphere held by one node alone under a drag far beyond the masses), A's own block serves.
    const Block block = schur[n];
    if (!cholesky(block, schur[n]) && !cholesky(d.node_block[n], schur[n]))
      throw std::runtime_error("drainage: a network node's drag block is not positive definite");
  }
  d.epoch = epoch_;
  d.h = h;
}

void System::drainage_drag(double h) {
  if (drag_.epoch != epoch_ || drag_.h != h) build_drag_links(h);
  DragLinks& d = drag_;
  if (d.links.empty()) return;
  SphereArrays& sp = spheres;
  TetrapodArrays& t = tetrapods;
  const std::size_t nf = d.fluid_row.size();
  const std::size_t nn = d.node_row.size();
  const std::size_t nl = n_free + t.size();

  // The kicked velocities v*, and the momentum they carry.
  std::vector<NodeVector>& vs = d.v_star;
  vs.resize(nn);
  Vec3 p0{};
  for (std::size_t n = 0; n < nn; ++n) {
    const std::uint32_t row = d.node_row[n];
    if (row >= n_free) {
      const std::size_t b = row - n_free;
      vs[n] = {t.velocity[b], t.angular_momentum[b] * (1.0 / t.inertia)};
    } else {
      vs[n] = {sp.velocity[row], {}};
    }
    p0 += vs[n].lin * d.node_mass[n];
  }
  for (std::size_t k = 0; k < nf; ++k) p0 += sp.velocity[d.fluid_row[k]] * d.fluid_mass[k];

  // y = S x: A's diagonal blocks, less each fluid sphere's C^T (sum of C x) / d_f.
  std::vector<Vec3>& u = d.fluid_scratch;
  u.resize(nf);
  auto schur = [&](const std::vector<NodeVector>& x, std::vector<NodeVector>& y) {
    for (std::size_t n = 0; n < nn; ++n) y[n] = times(d.node_block[n], x[n]);
    for (std::size_t k = 0; k < nf; ++k) {
      Vec3 s{};
      for (std::uint32_t i = d.link_offsets[k]; i < d.link_offsets[k + 1]; ++i)
        s += link_velocity(d.links[i], x[d.links[i].node]);
      s *= d.fluid_inv_diag[k];
      for (std::uint32_t i = d.link_offsets[k]; i < d.link_offsets[k + 1]; ++i) {
        const NodeVector imp = link_impulse(d.links[i], s);
        NodeVector& yn = y[d.links[i].node];
        yn.lin -= imp.lin;
        yn.ang -= imp.ang;
      }
    }
  };
  // The right side M_n v_n* + sum C^T M_f v_f* / d_f.
  std::vector<NodeVector>& x = d.x;
  std::vector<NodeVector>& r = d.r;
  std::vector<NodeVector>& p = d.p;
  std::vector<NodeVector>& q = d.q;
  std::vector<NodeVector>& z = d.z;
  std::vector<NodeVector>& rhs = d.rhs;
  for (std::vector<NodeVector>* v : {&x, &r, &p, &q, &z, &rhs}) v->resize(nn);
  for (std::size_t n = 0; n < nn; ++n) {
    const bool body = d.node_row[n] >= n_free;
    rhs[n] = {vs[n].lin * d.node_mass[n], body ? vs[n].ang * t.inertia : Vec3{}};
  }
  for (std::size_t k = 0; k < nf; ++k) {
    const Vec3 s = sp.velocity[d.fluid_row[k]] * (d.fluid_mass[k] * d.fluid_inv_diag[k]);
    for (std::uint32_t i = d.link_offsets[k]; i < d.link_offsets[k + 1]; ++i) {
      const NodeVector imp = link_impulse(d.links[i], s);
      rhs[d.links[i].node].lin += imp.lin;
      rhs[d.links[i].node].ang += imp.ang;
    }
  }
  // r = rhs - S x and its preconditioned norm, for a start x.
  auto residual = [&](const std::vector<NodeVector>& start, std::vector<NodeVector>& res,
                      std::vector<NodeVector>& pre) {
    schur(start, res);
    double rz = 0.0;
    for (std::size_t n = 0; n < nn; ++n) {
      res[n] = {rhs[n].lin - res[n].lin, rhs[n].ang - res[n].ang};
      pre[n] = cholesky_solve(d.node_precondition[n], res[n]);
      rz += dot(res[n], pre[n]);
    }
    return rz;
  };
  x = vs;
  double rz = residual(x, r, z);
  const double stop = kDragSolveTolerance * kDragSolveTolerance * rz;
  // Warm start: the previous solve's correction (half a step ago, nearly the same S and v*),
  // kept when its residual is the smaller; the stop stays relative to the cold residual.
  if (rz > stop && d.delta_lin.size() == nl && d.delta_ang.size() == t.size()) {
    for (std::size_t n = 0; n < nn; ++n) {
      const std::uint32_t row = d.node_row[n];
      p[n] = {vs[n].lin + d.delta_lin[row],
              row >= n_free ? vs[n].ang + d.delta_ang[row - n_free] : Vec3{}};
    }
    const double rz_warm = residual(p, q, z);
    if (rz_warm < rz) {
      x.swap(p);
      r.swap(q);
      rz = rz_warm;
    } else {
      for (std::size_t n = 0; n < nn; ++n) z[n] = cholesky_solve(d.node_precondition[n], r[n]);
    }
  }
  p = z;
  int iterations = 0;
  while (rz > stop && rz > 0.0) {
    if (++iterations > kDragSolveMaxIterations)
      throw std::runtime_error(
          "the drainage drag's implicit solve did not converge in " +
          std::to_string(kDragSolveMaxIterations) + " iterations (drag step number " +
          std::to_string(drag_step_number()) + "): the drag is too strong for this time step");
    schur(p, q);
    double pq = 0.0;
    for (std::size_t n = 0; n < nn; ++n) pq += dot(p[n], q[n]);
    const double alpha = rz / pq;
    double rz_new = 0.0;
    for (std::size_t n = 0; n < nn; ++n) {
      x[n].lin += p[n].lin * alpha;
      x[n].ang += p[n].ang * alpha;
      r[n].lin -= q[n].lin * alpha;
      r[n].ang -= q[n].ang * alpha;
      z[n] = cholesky_solve(d.node_precondition[n], r[n]);
      rz_new += dot(r[n], z[n]);
    }
    const double beta = rz_new / rz;
    rz = rz_new;
    for (std::size_t n = 0; n < nn; ++n) {
      p[n].lin = z[n].lin + p[n].lin * beta;
      p[n].ang = z[n].ang + p[n].ang * beta;
    }
  }
  ++d.stats.solves;
  d.stats.iterations += static_cast<std::uint64_t>(iterations);
  d.stats.max_iterations = std::max(d.stats.max_iterations, iterations);
  d.delta_lin.resize(nl);
  d.delta_ang.resize(t.size());
  for (std::size_t n = 0; n < nn; ++n) {
    const std::uint32_t row = d.node_row[n];
    d.delta_lin[row] = x[n].lin - vs[n].lin;
    if (row >= n_free) d.delta_ang[row - n_free] = x[n].ang - vs[n].ang;
  }

  // The fluid from the network: v_f = (m_f v_f* + sum C v_n) / d_f.
  Vec3 p1{};
  for (std::size_t k = 0; k < nf; ++k) {
    Vec3 s = sp.velocity[d.fluid_row[k]] * d.fluid_mass[k];
    for (std::uint32_t i = d.link_offsets[k]; i < d.link_offsets[k + 1]; ++i)
      s += link_velocity(d.links[i], x[d.links[i].node]);
    u[k] = s * d.fluid_inv_diag[k];
    p1 += u[k] * d.fluid_mass[k];
  }
  for (std::size_t n = 0; n < nn; ++n) p1 += x[n].lin * d.node_mass[n];
  // The exact solution conserves momentum; remove an inexact solve's error by a uniform shift of
  // the coupled nodes (a rigid translation: no pair's relative velocity changes). Written back for
  // the coupled nodes only (the others' velocities are untouched, bit for bit).
  const Vec3 shift = (p1 - p0) * (1.0 / d.coupled_mass);
  for (std::size_t k = 0; k < nf; ++k) sp.velocity[d.fluid_row[k]] = u[k] - shift;
  for (std::size_t n = 0; n < nn; ++n) {
    const std::uint32_t row = d.node_row[n];
    if (row >= n_free) {
      t.velocity[row - n_free] = x[n].lin - shift;
      t.angular_momentum[row - n_free] = x[n].ang * t.inertia;
    } else {
      sp.velocity[row] = x[n].lin - shift;
    }
  }
}

}  // namespace tetragel
