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

// [[(m + g) I, -[c]x], [[c]x, inertia I + Q]] of the moments (row-major).
Block block_of(const DragMoments& mo, double m, double inertia) {
  Block b{};
  auto at = [&](int i, int j) -> double& { return b[static_cast<std::size_t>(i * 6 + j)]; };
  const Vec3& c = mo.c;
  for (int i = 0; i < 3; ++i) at(i, i) = m + mo.g;
  // -[c]x in the upper right, [c]x in the lower left ([c]x = [[0, -cz, cy], [cz, 0, -cx],
  // [-cy, cx, 0]]).
  at(0, 4) = c.z;
  at(0, 5) = -c.y;
  at(1, 3) = -c.z;
  at(1, 5) = c.x;
  at(2, 3) = c.y;
  at(2, 4) = -c.x;
  at(3, 1) = -c.z;
  at(3, 2) = c.y;
  at(4, 0) = c.z;
  at(4, 2) = -c.x;
  at(5, 0) = -c.y;
  at(5, 1) = c.x;
  at(3, 3) = inertia + mo.q[0];
  at(4, 4) = inertia + mo.q[1];
  at(5, 5) = inertia + mo.q[2];
  at(3, 4) = at(4, 3) = mo.q[3];
  at(3, 5) = at(5, 3) = mo.q[4];
  at(4, 5) = at(5, 4) = mo.q[5];
  return b;
}

// The Cholesky factor L (lower, L L^T = a) of a symmetric positive definite block, its diagonal
// stored as 1 / L_ii; false if the block is not positive definite.
bool cholesky(const Block& a, Block& l) {
  l.fill(0.0);
  auto at = [&](int i, int j) -> double& { return l[static_cast<std::size_t>(i * 6 + j)]; };
  for (int j = 0; j < 6; ++j) {
    double d = a[static_cast<std::size_t>(j * 6 + j)];
    for (int k = 0; k < j; ++k) d -= at(j, k) * at(j, k);
    if (!(d > 0.0)) return false;
    at(j, j) = 1.0 / std::sqrt(d);
    for (int i = j + 1; i < 6; ++i) {
      double s = a[static_cast<std::size_t>(i * 6 + j)];
      for (int k = 0; k < j; ++k) s -= at(i, k) * at(j, k);
      at(i, j) = s * at(j, j);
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
    y[i] = s * at(i, i);
  }
  for (int i = 5; i >= 0; --i) {
    double s = y[i];
    for (int k = i + 1; k < 6; ++k) s -= at(k, i) * x[k];
    x[i] = s * at(i, i);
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
  // Each pair as an arm {node, h gamma, a}, and the moments of each node's pairs (DragMoments).
  std::vector<DragLink>& arms = d.arms;
  arms.resize(start[nf]);
  std::vector<std::uint32_t>& fill = d.fluid_fill;
  fill.assign(start.begin(), start.end() - 1);
  std::vector<DragMoments>& moments = d.node_moments;
  moments.clear();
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
      moments.emplace_back();
    }
    const double g = h * coef[q.fluid] * q.weight;
    moments[static_cast<std::size_t>(node)].add(g, a);
    arms[fill[k]++] = {static_cast<std::uint32_t>(node), g, a};
  }
  const std::size_t nn = d.node_row.size();
  // Links: one fluid sphere's pairs with one node summed (a fluid sphere has a few nodes).
  d.fluid_mass.resize(nf);
  d.fluid_inv_diag.resize(nf);
  for (std::size_t k = 0; k < nf; ++k) {
    double diag = sp.mass[d.fluid_row[k]];
    d.fluid_mass[k] = diag;
    const std::size_t first = d.links.size();
    for (std::uint32_t i = start[k]; i < start[k + 1]; ++i) {
      const DragLink& arm = arms[i];  // its c is the arm a
      std::size_t l = first;
      while (l < d.links.size() && d.links[l].node != arm.node) ++l;
      if (l == d.links.size()) d.links.push_back({arm.node, 0.0, {}});
      d.links[l].g += arm.g;
      d.links[l].c += arm.c * arm.g;
      diag += arm.g;
    }
    d.fluid_inv_diag[k] = 1.0 / diag;
    d.link_offsets.push_back(static_cast<std::uint32_t>(d.links.size()));
    d.coupled_mass += d.fluid_mass[k];
  }
  // The maps are done with: reset before anything below can throw.
  for (std::size_t k = 0; k < nf; ++k) d.row_fluid[d.fluid_row[k]] = -1;
  for (std::size_t n = 0; n < nn; ++n) d.row_node[d.node_row[n]] = -1;
  // A's diagonal blocks, and S's: A_nn less the node's links' C^T C / d_f, C^T C = [[g^2 I,
  // -g [c]x], [g [c]x, |c|^2 I - c c^T]], which are the moments of weight g^2 / d_f at the arm
  // c / g. S's moments are built in d.node_moments from A's.
  d.node_mass.resize(nn);
  d.node_block.resize(nn);
  d.node_precondition.resize(nn);
  // A free network sphere has no rotation here: a unit block that its zero right side leaves 0.
  auto inertia = [&](std::size_t n) { return d.node_row[n] >= n_free ? t.inertia : 1.0; };
  for (std::size_t n = 0; n < nn; ++n) {
    d.node_mass[n] = d.node_row[n] >= n_free ? t.mass : sp.mass[d.node_row[n]];
    d.coupled_mass += d.node_mass[n];
    d.node_block[n] = block_of(moments[n], d.node_mass[n], inertia(n));
  }
  for (std::size_t k = 0; k < nf; ++k)
    for (std::uint32_t i = d.link_offsets[k]; i < d.link_offsets[k + 1]; ++i) {
      const DragLink& l = d.links[i];
      const double w = d.fluid_inv_diag[k];
      DragMoments& mo = moments[l.node];
      mo.g -= w * l.g * l.g;
      mo.c -= l.c * (w * l.g);
      mo.add_gram(-w, l.c);
    }
  std::vector<Block>& schur = d.node_precondition;  // S's blocks, factorised in place below
  for (std::size_t n = 0; n < nn; ++n) schur[n] = block_of(moments[n], d.node_mass[n], inertia(n));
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
  std::vector<NodeVector>& x = d.x;
  std::vector<NodeVector>& r = d.r;
  std::vector<NodeVector>& p = d.p;
  std::vector<NodeVector>& q = d.q;
  std::vector<NodeVector>& z = d.z;
  for (std::vector<NodeVector>* v : {&x, &r, &p, &q, &z}) v->resize(nn);
  // The residuals of the cold start v_n* and of the warm one v_n* + delta (the previous solve's
  // correction, half a step ago: nearly the same S and v*), in one pass. With the right side
  // M_n v_n* + sum C^T M_f v_f* / d_f,
  //   r_cold = (M_n - A_nn) v_n* + sum_f C^T (m_f v_f* + C v_n*) / d_f,
  //   r_warm = r_cold - S delta = r_cold - A_nn delta + sum_f C^T (C delta) / d_f,
  // into r and q (the warm start itself into p, its delta into z).
  const bool warm = d.delta_lin.size() == nl && d.delta_ang.size() == t.size();
  for (std::size_t n = 0; n < nn; ++n) {
    const std::uint32_t row = d.node_row[n];
    const NodeVector a = times(d.node_block[n], vs[n]);
    const bool body = row >= n_free;
    r[n] = {vs[n].lin * d.node_mass[n] - a.lin, body ? vs[n].ang * t.inertia - a.ang : -a.ang};
    if (warm) {
      const NodeVector delta{d.delta_lin[row], body ? d.delta_ang[row - n_free] : Vec3{}};
      p[n] = {vs[n].lin + delta.lin, vs[n].ang + delta.ang};
      z[n] = delta;
      const NodeVector ad = times(d.node_block[n], delta);
      q[n] = {r[n].lin - ad.lin, r[n].ang - ad.ang};
    }
  }
  for (std::size_t k = 0; k < nf; ++k) {
    Vec3 cold = sp.velocity[d.fluid_row[k]] * d.fluid_mass[k];
    Vec3 shift{};
    for (std::uint32_t i = d.link_offsets[k]; i < d.link_offsets[k + 1]; ++i) {
      const DragLink& l = d.links[i];
      cold += link_velocity(l, vs[l.node]);
      if (warm) shift += link_velocity(l, z[l.node]);
    }
    cold *= d.fluid_inv_diag[k];
    shift *= d.fluid_inv_diag[k];
    for (std::uint32_t i = d.link_offsets[k]; i < d.link_offsets[k + 1]; ++i) {
      const DragLink& l = d.links[i];
      const NodeVector imp = link_impulse(l, cold);
      r[l.node].lin += imp.lin;
      r[l.node].ang += imp.ang;
      if (warm) {
        const NodeVector imp_warm = link_impulse(l, cold + shift);
        q[l.node].lin += imp_warm.lin;
        q[l.node].ang += imp_warm.ang;
      }
    }
  }
  auto precondition = [&](const std::vector<NodeVector>& res, std::vector<NodeVector>& pre) {
    double rz = 0.0;
    for (std::size_t n = 0; n < nn; ++n) {
      pre[n] = cholesky_solve(d.node_precondition[n], res[n]);
      rz += dot(res[n], pre[n]);
    }
    return rz;
  };
  x = vs;
  double rz = precondition(r, z);
  const double stop = kDragSolveTolerance * kDragSolveTolerance * rz;
  // The warm start is kept when its residual is the smaller; the stop stays relative to the cold
  // residual.
  if (warm && rz > stop) {
    std::vector<NodeVector>& zw = d.z_warm;
    zw.resize(nn);
    const double rz_warm = precondition(q, zw);
    if (rz_warm < rz) {
      x.swap(p);
      r.swap(q);
      z.swap(zw);
      rz = rz_warm;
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
  std::vector<Vec3>& u = d.fluid_scratch;
  u.resize(nf);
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
