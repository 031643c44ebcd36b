// Drainage (solver/contact/laws.h, solver/engine/drainage_drag.cpp, docs/mechanisms.md §2).
// The drag: the weight and the coefficient against their closed forms; through a System (spheres
// apart, so drainage is the only force): one step against a dense solve of the implicit system
// (M + h G) v' = M v (a tetrapod's rotation included), one iteration when one tetrapod is the
// whole network (the Schur complement's preconditioner is then exact), a fluid sphere in a
// uniformly moving heavy network and in a ring against the closed form of the implicit update and
// against Darcy's exponential, a steady force driving a fluid sphere through a free or a tetrapod
// network at Darcy's flux at any step number (where the split update of earlier versions drifted
// (x/2) coth(x/2) too fast), a random cloud conserving momentum and losing kinetic energy at any
// step number and matching the explicit drag for small steps, the step number and its limit.
// The pore pressure: the kernel (normalised, compact, its gradient), the equation of state and its
// energy, and through a System: the reference recorded at switch-on, zero total force and torque
// (central pairs), the force equal to minus the derivative of the pore energy, repulsion on
// compaction; the schemas' refusals.
// Eigen (the dense reference solve) first: orchestrator/calibrate/eigen.h silences GCC 12's
// false positive in its AVX-512 kernels.
#include "orchestrator/calibrate/eigen.h"
// (Eigen first)
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "solver/contact/laws.h"
#include "tests/support/compare.h"
#include "tests/support/scene.h"

namespace tetragel {
namespace {

using test::Json;
using test::RelativelyNear;

constexpr double kK = 1e-12, kMu = 1e-3, kFactor = 2.0;
constexpr double kRf = 1e-4, kRn = 5e-5;  // fluid and network radii [m]
constexpr double kRho = 1000.0;

TEST(MechanismDrainage, WeightIsSmoothAndCompact) {
  const double rc = 3.0, inv = 1.0 / (rc * rc);
  EXPECT_EQ(contact::drainage_weight(0.0, inv), 1.0);
  EXPECT_EQ(contact::drainage_weight(rc * rc, inv), 0.0);
  EXPECT_EQ(contact::drainage_weight(1.1 * rc * rc, inv), 0.0);
  EXPECT_TRUE(RelativelyNear(contact::drainage_weight(2.25, inv), std::pow(1.0 - 0.25, 2), 1e-15));
  // Zero slope at the range: w(rc - h) = O(h^2).
  const double h = 1e-4 * rc;
  EXPECT_LT(contact::drainage_weight((rc - h) * (rc - h), inv), 1e-7);
  double previous = 1.0;
  for (double r = 0.1; r < rc; r += 0.1) {
    const double w = contact::drainage_weight(r * r, inv);
    EXPECT_LT(w, previous);
    previous = w;
  }
}

TEST(MechanismDrainage, CoefficientIsDarcyPerUnitWeight) {
  const contact::DrainageParams p{kK, kMu, kFactor};
  const double v = 4.0 / 3.0 * std::numbers::pi * kRf * kRf * kRf;
  EXPECT_TRUE(RelativelyNear(contact::drainage_coefficient(p, v, 2.5), kMu / kK * v / 2.5, 1e-15));
  EXPECT_EQ(contact::drainage_coefficient(p, v, 0.0), 0.0);  // no network in range: no drag
  const Vec3 dv{1e-3, -2e-3, 0.5e-3};
  const Vec3 f = contact::drainage_force(3.0, 0.5, dv);
  EXPECT_TRUE(RelativelyNear(f.x, -1.5e-3, 1e-15));
  EXPECT_LT(dot(f, dv), 0.0);  // opposes the relative velocity
}

// Fluid spheres and network spheres (free spheres of species "net"), no contact between any two,
// no cohesion: only the drag acts.
Json drag_scene(const std::vector<Vec3>& fluid, const std::vector<Vec3>& fluid_v,
                const std::vector<Vec3>& net, const std::vector<Vec3>& net_v, double dt = 1e-8) {
  using namespace test;
  Json s = scene(Json::array({species("fluid", 1e8, 0.3, kRho), species("net", 1e8, 0.3, kRho)}),
                 {{"tangential", "history"}, {"rolling", "none"}, {"drainage", "darcy"}}, dt, 0);
  const ContactSpec c{.restitution = 0.5, .friction = 0.5};
  s["pairs"] =
      Json::array({pair("fluid", "fluid", c), pair("fluid", "net", c), pair("net", "net", c)});
  s["drainage"] = {{"fluid_species", "fluid"},
                   {"network_species", "net"},
                   {"permeability", kK},
                   {"viscosity", kMu},
                   {"range_factor", kFactor}};
  for (std::size_t k = 0; k < fluid.size(); ++k)
    s["spheres"].push_back(sphere("fluid", kRf, fluid[k], fluid_v[k]));
  for (std::size_t k = 0; k < net.size(); ++k)
    s["spheres"].push_back(sphere("net", kRn, net[k], net_v[k]));
  return s;
}

double fluid_volume() { return 4.0 / 3.0 * std::numbers::pi * kRf * kRf * kRf; }
double network_volume() { return 4.0 / 3.0 * std::numbers::pi * kRn * kRn * kRn; }

Vec3 momentum(const System& sys) {
  Vec3 p{};
  for (std::size_t i = 0; i < sys.n_free; ++i) p += sys.spheres.velocity[i] * sys.spheres.mass[i];
  for (std::size_t b = 0; b < sys.tetrapods.size(); ++b)
    p += sys.tetrapods.velocity[b] * sys.tetrapods.mass;
  return p;
}

// The implicit half kick's two-body closed form: u' = u / (1 + h gamma (1/m_f + 1/m_n)), and a
// step (no other force) is two of them.
double implicit_step_factor(double gamma, double mf, double mn, double dt) {
  const double x_half = 0.5 * dt * gamma * (1.0 / mf + 1.0 / mn);
  return 1.0 / ((1.0 + x_half) * (1.0 + x_half));
}

TEST(MechanismDrainage, OneStepSolvesTheImplicitSystem) {
  // Fluid spheres around one tetrapod and two free network spheres, at a large step number
  // (> 10), with velocities so small that nothing moves within the step (G is the same
  // for both half kicks to 1e-12): one step is v' = (A^-1 M)^2 v, A = M + (dt/2) G, assembled here
  // densely from the pairs' definition (gamma = c_f w, u = v_f - V - omega x a) and solved by
  // Eigen's LU, against the solver's conjugate gradients.
  using namespace test;
  const double circum = 1.0e-4, dt = 4e-6, speed = 1e-12;
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const std::vector<Vec3> fluid = {{3.2e-4, 0, 0},     {0, 3.3e-4, 0.5e-4}, {0, -0.4e-4, 3.4e-4},
                                   {-3.1e-4, 1e-4, 0}, {1e-4, -3.2e-4, 0},  {0.5e-4, 0, -3.3e-4}};
  const std::vector<Vec3> net = {{5.4e-4, 0.8e-4, 0}, {-1.0e-4, 5.6e-4, 0}};
  std::vector<Vec3> fv, nv;
  for (std::size_t k = 0; k < fluid.size(); ++k) fv.push_back(Vec3{u(rng), u(rng), u(rng)} * speed);
  for (std::size_t k = 0; k < net.size(); ++k) nv.push_back(Vec3{u(rng), u(rng), u(rng)} * speed);
  Json s = drag_scene(fluid, fv, net, nv, dt);
  s["tetrapod"] = {{"species", "net"}, {"sphere_radius", kRn}, {"circumradius", circum}};
  const Vec3 vb{0.3 * speed, -0.2 * speed, 0.1 * speed};
  const Vec3 wb{2.0 * speed / circum, 1.0 * speed / circum, -3.0 * speed / circum};
  s["tetrapods"] = Json::array(
      {{{"position", vec({0, 0, 0})}, {"velocity", vec(vb)}, {"angular_velocity", vec(wb)}}});
  System sys = test::build_system(s);
  ASSERT_EQ(sys.tetrapods.size(), 1u);
  const std::size_t nf = sys.n_free;  // fluid and free network spheres
  const int n = static_cast<int>(3 * nf + 6);
  // Generalized velocities: free spheres (3 each, by row), then the body's V and omega.
  Eigen::VectorXd v(n);
  Eigen::VectorXd mass(n);
  for (std::size_t i = 0; i < nf; ++i)
    for (int c = 0; c < 3; ++c) {
      v(3 * i + c) = (&sys.spheres.velocity[i].x)[c];
      mass(3 * i + c) = sys.spheres.mass[i];
    }
  const double inertia = sys.tetrapods.inertia;
  const Vec3 omega = sys.tetrapods.angular_momentum[0] * (1.0 / inertia);
  for (int c = 0; c < 3; ++c) {
    v(3 * nf + c) = (&sys.tetrapods.velocity[0].x)[c];
    v(3 * nf + 3 + c) = (&omega.x)[c];
    mass(3 * nf + c) = sys.tetrapods.mass;
    mass(3 * nf + 3 + c) = inertia;
  }
  // G = sum_p gamma_p J_p^T J_p, J_p the 3 x n map to the pair's relative velocity.
  const double rc = kFactor * (kRf + kRn);
  Eigen::MatrixXd g = Eigen::MatrixXd::Zero(n, n);
  std::vector<std::pair<std::size_t, std::size_t>> pairs;  // (fluid row, network row)
  for (std::size_t i = 0; i < sys.spheres.size(); ++i)
    for (std::size_t j = 0; j < sys.spheres.size(); ++j)
      if (sys.spheres.species[i] == 0 && sys.spheres.species[j] == 1) pairs.emplace_back(i, j);
  std::vector<double> wsum(sys.spheres.size(), 0.0);
  auto weight = [&](std::size_t i, std::size_t j) {
    return contact::drainage_weight(norm2(sys.spheres.position[i] - sys.spheres.position[j]),
                                    1.0 / (rc * rc));
  };
  for (const auto& [i, j] : pairs) wsum[i] += weight(i, j);
  int coupled = 0;
  for (const auto& [i, j] : pairs) {
    const double w = weight(i, j);
    if (w <= 0.0) continue;
    ++coupled;
    const double gamma = kMu / kK * fluid_volume() / wsum[i] * w;
    Eigen::MatrixXd jac = Eigen::MatrixXd::Zero(3, n);
    jac.block<3, 3>(0, static_cast<int>(3 * i)) = Eigen::Matrix3d::Identity();
    if (j < nf) {
      jac.block<3, 3>(0, static_cast<int>(3 * j)) = -Eigen::Matrix3d::Identity();
    } else {
      const Vec3 a = sys.spheres.position[j] - sys.tetrapods.position[0];
      Eigen::Matrix3d ax;  // a x omega = [a]x omega; u = ... - omega x a = ... + [a]x omega
      ax << 0, -a.z, a.y, a.z, 0, -a.x, -a.y, a.x, 0;
      jac.block<3, 3>(0, static_cast<int>(3 * nf)) = -Eigen::Matrix3d::Identity();
      jac.block<3, 3>(0, static_cast<int>(3 * nf + 3)) = ax;
    }
    g += gamma * jac.transpose() * jac;
  }
  ASSERT_GE(coupled, 6);
  const Eigen::MatrixXd a = Eigen::MatrixXd(mass.asDiagonal()) + 0.5 * dt * g;
  const Eigen::PartialPivLU<Eigen::MatrixXd> lu(a);
  const Eigen::VectorXd expected = lu.solve(mass.cwiseProduct(lu.solve(mass.cwiseProduct(v))));
  EXPECT_GT(sys.drag_step_number(), 10.0);
  sys.step();
  double err = 0.0, scale = 0.0;
  for (std::size_t i = 0; i < nf; ++i)
    for (int c = 0; c < 3; ++c) {
      err = std::max(err, std::fabs((&sys.spheres.velocity[i].x)[c] - expected(3 * i + c)));
      scale = std::max(scale, std::fabs(v(3 * i + c) - expected(3 * i + c)));
    }
  const Vec3 omega1 = sys.tetrapods.angular_momentum[0] * (1.0 / inertia);
  for (int c = 0; c < 3; ++c) {
    err = std::max(err, std::fabs((&sys.tetrapods.velocity[0].x)[c] - expected(3 * nf + c)));
    err = std::max(err, std::fabs((&omega1.x)[c] - expected(3 * nf + 3 + c)) * circum);
  }
  ASSERT_GT(scale, 0.1 * speed);  // the drag changed the velocities by a lot
  EXPECT_LT(err, 1e-5 * scale) << "max error " << err << " of a change " << scale;
}

TEST(MechanismDrainage, FluidSphereInAHeavyUniformNetworkDecaysAsTheImplicitUpdate) {
  // Network spheres at unequal distances (unequal weights), all moving at v_s and 1e6 times
  // denser than the fluid: per step the fluid's relative velocity is multiplied by
  // (1 + x/2)^-2, x = (mu / k) V dt / m_f = mu dt / (rho k) whatever the weights, at a small step
  // number (0.01: Darcy's exp(-x) to second order; the implicit update is first-order accurate in
  // this transient, exact in the steady state below) and at a large one (50, where an explicit
  // drag would multiply it by -49 per step).
  const std::vector<Vec3> net = {
      {1.6e-4, 0, 0}, {0, -2.1e-4, 0}, {0, 0, 2.6e-4}, {-1.9e-4, 1.0e-4, 0}};
  const Vec3 vs{0.01, -0.02, 0.005}, vf{-0.03, 0.01, 0.02};
  for (const double dt : {1e-8, 5e-5}) {
    Json s = drag_scene({{0, 0, 0}}, {vf}, net, std::vector<Vec3>(net.size(), vs), dt);
    s["species"][1]["density"] = 1e9;
    System sys = test::build_system(s);
    sys.step();
    const std::size_t f = test::free_row(sys, 0);
    const Vec3 rel = sys.spheres.velocity[f] - sys.spheres.velocity[test::free_row(sys, 1)];
    const double x = kMu * dt / (kRho * kK);
    const Vec3 expected = (vf - vs) * (1.0 / ((1.0 + 0.5 * x) * (1.0 + 0.5 * x)));
    // The network moves by m_f / M ~ 1e-6 of the exchange.
    EXPECT_LT(norm(rel - expected), 1e-5 * norm(vf - vs)) << dt;
    if (x < 0.1) {  // Darcy's exp(-x) to second order: (1 + x/2)^-2 - e^-x = x^2 / 4 + O(x^3)
      EXPECT_NEAR(norm(rel - (vf - vs) * std::exp(-x)) / norm(vf - vs), 0.25 * x * x,
                  0.05 * x * x + 2e-6);
    }
  }
}

// Two free spheres apart (no contact), a fluid and a network one, pushed apart by +F and -F: the
// relative velocity settles at u = F / gamma, gamma = (mu / k) V_f (one partner: W_f = w, so
// gamma does not depend on the distance). The drift speed from the positions over the last steps
// (what the split update got wrong), and the relative velocity at the end.
struct Drift {
  double from_positions = 0, velocity = 0;
};
// A fluid sphere at -half_gap and a network sphere at +half_gap on x, at rest, pushed apart by
// -F and +F at every force evaluation. Rows: the fluid test::free_row(sys, 0), the other 1.
System pushed_apart(double half_gap, double dt, double force) {
  System sys = test::build_system(
      drag_scene({{-half_gap, 0, 0}}, {{0, 0, 0}}, {{half_gap, 0, 0}}, {{0, 0, 0}}, dt));
  const std::size_t f = test::free_row(sys, 0), n = test::free_row(sys, 1);
  sys.external_forces = [f, n, force](System& s) {
    s.spheres.force[f].x -= force;
    s.spheres.force[n].x += force;
  };
  return sys;
}
Drift steady_drift(double dt, double force, int steps) {
  System sys = pushed_apart(1.0e-4, dt, force);
  const std::size_t f = test::free_row(sys, 0), n = test::free_row(sys, 1);
  for (int k = 0; k < steps; ++k) sys.step();
  const double x0 = sys.spheres.position[n].x - sys.spheres.position[f].x;
  const int tail = 2000;
  for (int k = 0; k < tail; ++k) sys.step();
  const double x1 = sys.spheres.position[n].x - sys.spheres.position[f].x;
  return {(x1 - x0) / (tail * dt), sys.spheres.velocity[n].x - sys.spheres.velocity[f].x};
}

TEST(MechanismDrainage, SteadyForceDriftsAtDarcysFluxAtAnyStepNumber) {
  // Darcy: u = F / gamma. The step numbers x = dt gamma / m_n of the lighter network sphere run
  // from 0.008 to 80; the earlier split update (the drag after the second half kick) drifted at
  // (x/2) coth(x/2) u: +0.0005 % at 0.008, +0.3 % at 0.2, +31 % at 2, 40 x at 80. The drift from
  // the positions is good to their round-off: at the smallest dt a step moves a sphere by 2e-16 m,
  // and rounding that near-constant increment to the 1.4e-20 m spacing of positions at 1e-4 m
  // biases it by up to ~3e-5 per sphere (1e-4 is the tolerance); the velocity is good to the
  // solve's tolerance.
  const double gamma = kMu / kK * fluid_volume();
  const double mn = kRho * network_volume();
  const double force = 1e-9;
  for (const double dt : {1e-9, 2.5e-8, 1e-6, 1e-5}) {
    const double x = dt * gamma / mn;
    // Transients decay as (1 + x/2)^-2 per step: 30 / x steps below x = 1, 30 above.
    const int settle = static_cast<int>(30.0 / std::min(x, 1.0));
    const Drift d = steady_drift(dt, force, settle);
    EXPECT_TRUE(RelativelyNear(d.from_positions, force / gamma, 1e-4))
        << "x = " << x << ": " << d.from_positions << " vs Darcy " << force / gamma;
    EXPECT_TRUE(RelativelyNear(d.velocity, force / gamma, 1e-5)) << "x = " << x;
  }
}

TEST(MechanismDrainage, TheDragFollowsThePositions) {
  // The pair list is rebuilt at every force evaluation: a fluid sphere leaving a network sphere's
  // drag range (3e-4 m here) feels no drag once out of it, and its speed stays constant; inside
  // the range it is slowed. Pushed apart by +F/-F at the edge of the range, their separation
  // speed falls (drag) and then, past 3e-4 m, grows as F (1/m_f + 1/m_n) t (no drag).
  const double dt = 1e-7, force = 1e-5;  // Darcy's speed 2.4e-3 m/s: out in ~4e4 steps
  System sys = pushed_apart(1.45e-4, dt, force);
  const std::size_t f = test::free_row(sys, 0), n = test::free_row(sys, 1);
  const double rc = kFactor * (kRf + kRn);
  const double inv_mass_sum = 1.0 / (kRho * fluid_volume()) + 1.0 / (kRho * network_volume());
  int outside = 0;
  double u_exit = 0.0;
  for (int k = 0; k < 100000 && outside < 100; ++k) {
    const double gap = sys.spheres.position[n].x - sys.spheres.position[f].x;
    const double u = sys.spheres.velocity[n].x - sys.spheres.velocity[f].x;
    if (gap > rc * (1.0 + 1e-9)) {
      if (outside == 0) u_exit = u;
      ++outside;
    }
    sys.step();
  }
  ASSERT_EQ(outside, 100) << "the spheres never left the drag range";
  // 100 steps out of range: the speed grew by exactly F (1/m_f + 1/m_n) per unit time.
  const double u = sys.spheres.velocity[n].x - sys.spheres.velocity[f].x;
  EXPECT_TRUE(RelativelyNear(u - u_exit, force * inv_mass_sum * 100 * dt, 1e-6))
      << u - u_exit << " vs " << force * inv_mass_sum * 100 * dt;
  // Inside the range the drag held them to about Darcy's speed F / gamma at the exit.
  EXPECT_LT(u_exit, 2.0 * force / (kMu / kK * fluid_volume()));
}

TEST(MechanismDrainage, SteadyForceOnATetrapodDriftsAtDarcysFlux) {
  // A fluid sphere at the centre of a tetrapod (its four members around it at equal weights),
  // +F on the fluid and -F/4 on each member: u = F / gamma with gamma = (mu / k) V_f for the
  // fluid's four pairs together, no rotation, at step numbers of the body 0.2 and 200 (where the
  // split update drifted 100 x too fast).
  using namespace test;
  const double circum = 2.5e-4, force = 1e-9;
  const double gamma = kMu / kK * fluid_volume();
  for (const double dt : {1e-7, 1e-4}) {
    Json s = drag_scene({{0, 0, 0}}, {{0, 0, 0}}, {}, {}, dt);
    s["tetrapod"] = {{"species", "net"}, {"sphere_radius", kRn}, {"circumradius", circum}};
    s["tetrapods"] = Json::array({{{"position", vec({0, 0, 0})}, {"velocity", vec({0, 0, 0})}}});
    System sys = test::build_system(s);
    const std::size_t f = test::free_row(sys, 0);
    sys.external_forces = [&](System& st) {
      st.spheres.force[f].y += force;
      for (std::size_t k = 0; k < 4; ++k) st.spheres.force[st.n_free + k].y -= 0.25 * force;
    };
    const double x = sys.drag_step_number();
    const int settle = static_cast<int>(30.0 / std::min(x, 1.0));
    for (int k = 0; k < settle; ++k) sys.step();
    const double y0 = sys.spheres.position[f].y - sys.tetrapods.position[0].y;
    for (int k = 0; k < 2000; ++k) sys.step();
    const double y1 = sys.spheres.position[f].y - sys.tetrapods.position[0].y;
    const double u = (y1 - y0) / (2000 * dt);
    EXPECT_TRUE(RelativelyNear(u, force / gamma, 1e-5)) << "x = " << x << ": " << u;
    EXPECT_LT(norm(sys.tetrapods.angular_momentum[0]) / sys.tetrapods.inertia * circum,
              1e-6 * force / gamma);
  }
}

TEST(MechanismDrainage, OneTetrapodNetworkIsSolvedInOneIteration) {
  // The solve eliminates the fluid exactly and preconditions the network's Schur complement S by
  // its own 6 x 6 diagonal blocks. With one tetrapod as the whole network S is one block, so the
  // preconditioner is S^-1 and each solve ends after one iteration, at any step number; a wrong
  // block (a sign in the C^T C / d_f correction, a missing arm term) would take more.
  using namespace test;
  const double circum = 1.0e-4, speed = 1e-3;
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const std::vector<Vec3> fluid = {{3.2e-4, 0, 0},     {0, 3.3e-4, 0.5e-4}, {0, -0.4e-4, 3.4e-4},
                                   {-3.1e-4, 1e-4, 0}, {1e-4, -3.2e-4, 0},  {0.5e-4, 0, -3.3e-4}};
  std::vector<Vec3> fv;
  for (std::size_t k = 0; k < fluid.size(); ++k) fv.push_back(Vec3{u(rng), u(rng), u(rng)} * speed);
  for (const double dt : {1e-8, 4e-6}) {  // step numbers ~0.01 and > 10
    Json s = drag_scene(fluid, fv, {}, {}, dt);
    s["tetrapod"] = {{"species", "net"}, {"sphere_radius", kRn}, {"circumradius", circum}};
    s["tetrapods"] = Json::array({{{"position", vec({0, 0, 0})},
                                   {"velocity", vec({0.3 * speed, -0.2 * speed, 0.1 * speed})},
                                   {"angular_velocity", vec({2.0 * speed / circum, 0, 0})}}});
    System sys = test::build_system(s);
    for (int n = 0; n < 3; ++n) sys.step();
    const DragSolveStats stats = sys.drag_solve_stats();
    ASSERT_EQ(stats.solves, 6u) << dt;
    EXPECT_LE(stats.max_iterations, 1) << dt;
  }
}

TEST(MechanismDrainage, RandomCloudConservesMomentumAndDissipatesAtAnyStep) {
  // A random cloud. At a small step number the exchanges sum to the explicit drag
  // F_f = sum_j -c_f w_fj (v_f - v_j) (laws.h) to first order; at step numbers up to ~1e3 the
  // momentum is conserved to round-off and the kinetic energy falls at every step.
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<Vec3> fluid, fv, net, nv;
  // Fluid on a coarse lattice (no two touch), network spheres between them.
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b)
      for (int c = 0; c < 2; ++c) {
        fluid.push_back(Vec3{a * 3.0e-4, b * 3.0e-4, c * 3.0e-4});
        fv.push_back(Vec3{u(rng), u(rng), u(rng)} * 0.01);
        net.push_back(
            Vec3{a * 3.0e-4 + 1.5e-4, b * 3.0e-4 + 1.5e-4 + 0.2e-4 * u(rng), c * 3.0e-4 + 1.5e-4});
        nv.push_back(Vec3{u(rng), u(rng), u(rng)} * 0.01);
      }
  // The explicit force, from an independent pairwise sum.
  const double rc2 = std::pow(kFactor * (kRf + kRn), 2);
  auto w = [&](const Vec3& a, const Vec3& b) {
    return contact::drainage_weight(norm2(a - b), 1.0 / rc2);
  };
  std::vector<double> wsum(fluid.size(), 0.0);
  for (std::size_t a = 0; a < fluid.size(); ++a)
    for (std::size_t b = 0; b < net.size(); ++b) wsum[a] += w(fluid[a], net[b]);
  {
    const double dt = 1e-11;  // step number ~1e-4
    System sys = test::build_system(drag_scene(fluid, fv, net, nv, dt));
    sys.step();
    double err = 0.0, scale = 0.0;
    for (std::size_t a = 0; a < fluid.size(); ++a) {
      Vec3 force{};
      for (std::size_t b = 0; b < net.size(); ++b)
        if (wsum[a] > 0.0)
          force += contact::drainage_force(kMu / kK * fluid_volume() / wsum[a], w(fluid[a], net[b]),
                                           fv[a] - nv[b]);
      const std::size_t row = test::free_row(sys, a);
      const Vec3 dp = (sys.spheres.velocity[row] - fv[a]) * sys.spheres.mass[row];
      err += norm(dp * (1.0 / dt) - force);
      scale += norm(force);
    }
    ASSERT_GT(scale, 0.0);
    EXPECT_LT(err, 1e-3 * scale);
  }
  for (const double dt : {1e-8, 1e-6, 1e-4}) {  // fluid step numbers 0.01, 1, 100
    System sys = test::build_system(drag_scene(fluid, fv, net, nv, dt));
    const Vec3 p0 = momentum(sys);
    double e = sys.energies().kinetic();
    for (int n = 0; n < 20; ++n) {
      sys.step();
      const double e1 = sys.energies().kinetic();
      EXPECT_LE(e1, e * (1.0 + 1e-14)) << dt << " step " << n;
      e = e1;
    }
    EXPECT_LT(norm(momentum(sys) - p0), 1e-13 * (norm(p0) + 1e-9)) << dt;
    EXPECT_NO_THROW(sys.check_health());
  }
}

TEST(MechanismDrainage, TetrapodMembersAreTheNetwork) {
  // One tetrapod (the network) translating at v_s, one fluid sphere at its centre moving at v_f:
  // after a small step the fluid and the body have exchanged Darcy's impulse
  // -(mu / k) V (v_f - v_s) dt (first order), momentum is conserved, and the body turns only at
  // second order (the four members sit symmetrically).
  using namespace test;
  const double circum = 2.5e-4, dt = 1e-10;
  Json s = drag_scene({{0, 0, 0}}, {{0.02, 0, 0}}, {}, {}, dt);
  s["tetrapod"] = {{"species", "net"}, {"sphere_radius", kRn}, {"circumradius", circum}};
  s["tetrapods"] = Json::array({{{"position", vec({0, 0, 0})}, {"velocity", vec({-0.01, 0, 0})}}});
  System sys = test::build_system(s);
  const Vec3 p0 = momentum(sys);
  sys.step();
  const Vec3 expected = Vec3{0.03, 0, 0} * (-kMu / kK * fluid_volume() * dt);
  const std::size_t f = test::free_row(sys, 0);
  const Vec3 dp = (sys.spheres.velocity[f] - Vec3{0.02, 0, 0}) * sys.spheres.mass[f];
  EXPECT_TRUE(RelativelyNear(dp.x, expected.x, 1e-3));
  EXPECT_TRUE(
      RelativelyNear((sys.tetrapods.velocity[0].x + 0.01) * sys.tetrapods.mass, -expected.x, 1e-3));
  EXPECT_LT(norm(momentum(sys) - p0), 1e-13 * norm(p0));
  EXPECT_LT(norm(sys.tetrapods.angular_momentum[0]), 1e-2 * norm(expected) * circum);
}

TEST(MechanismDrainage, RelativeVelocityDecaysAtTheDarcyRate) {
  // A fluid sphere at the centre of a ring of six network spheres at rest (equal weights): a
  // two-body problem, d(v_f - v_s)/dt = -(mu / (rho k)) (1 + m_f / M) (v_f - v_s) with M the
  // ring's mass. The implicit update multiplies it by (1 + rate dt / 2)^-2 per step (to the
  // solve's tolerance), Darcy's exp(-rate t) to second order in rate dt = 0.023 (0.8 % after 60).
  std::vector<Vec3> net, nv;
  for (int k = 0; k < 6; ++k) {
    const double a = k * std::numbers::pi / 3.0;
    net.push_back(Vec3{2.2e-4 * std::cos(a), 2.2e-4 * std::sin(a), 0});
    nv.push_back({});
  }
  const double dt = 1e-8;
  System sys = test::build_system(drag_scene({{0, 0, 0}}, {{0.01, 0, 0}}, net, nv, dt));
  const double m_f = kRho * fluid_volume();
  const double m_n = 6.0 * kRho * network_volume();
  const double rate = kMu / (kRho * kK) * (1.0 + m_f / m_n);
  const int steps = 60;
  for (int n = 0; n < steps; ++n) sys.step();
  const std::size_t f = test::free_row(sys, 0);
  Vec3 vnet{};
  double mnet = 0.0;
  for (std::size_t k = 1; k < 7; ++k) {
    const std::size_t row = test::free_row(sys, k);
    vnet += sys.spheres.velocity[row] * sys.spheres.mass[row];
    mnet += sys.spheres.mass[row];
  }
  const double rel = sys.spheres.velocity[f].x - vnet.x / mnet;
  const double implicit = 0.01 * std::pow(implicit_step_factor(1.0, 1.0, 1e300, rate * dt), steps);
  EXPECT_LT(rel, 0.01 * 0.5);  // it decayed (t = 1.4 drag times: e^-1.4 ~ 0.25)
  EXPECT_TRUE(RelativelyNear(rel, implicit, 1e-6)) << rel << " vs " << implicit;
  EXPECT_TRUE(RelativelyNear(rel, 0.01 * std::exp(-rate * steps * dt), 0.01));
  // Momentum of the whole system is unchanged.
  EXPECT_TRUE(RelativelyNear(momentum(sys).x, m_f * 0.01, 1e-12));
}

TEST(MechanismDrainage, TheStepNumberIsReportedAndLimitsOnlyWhenAsked) {
  // drag step number of the fluid sphere = dt (mu / k) V / m = dt mu / (rho k); with dt = 1e-8 and
  // k = 1e-12: 1e-8 * 1e-3 / (1e3 * 1e-12) = 0.01. The network sphere (8x lighter) carries the same
  // drag: its number is 8x larger. At dt = 5e-7 it is 4: the implicit update runs (no limit by
  // default) and the two-body relative velocity falls by (1 + 4.5/2)^-2 per step; a scene's own
  // limit below it makes check_health() refuse it.
  System ok =
      test::build_system(drag_scene({{0, 0, 0}}, {{0.01, 0, 0}}, {{2e-4, 0, 0}}, {{0, 0, 0}}));
  EXPECT_TRUE(RelativelyNear(ok.drag_step_number(), 0.01 * std::pow(kRf / kRn, 3), 1e-12));
  EXPECT_NO_THROW(ok.check_health());
  System big = test::build_system(
      drag_scene({{0, 0, 0}}, {{0.01, 0, 0}}, {{2e-4, 0, 0}}, {{0, 0, 0}}, 5e-7));
  EXPECT_TRUE(RelativelyNear(big.drag_step_number(), 4.0, 1e-12));
  EXPECT_NO_THROW(big.check_health());
  const double gamma = kMu / kK * fluid_volume();
  const double factor =
      implicit_step_factor(gamma, kRho * fluid_volume(), kRho * network_volume(), 5e-7);
  big.step();
  EXPECT_TRUE(RelativelyNear(big.spheres.velocity[test::free_row(big, 0)].x -
                                 big.spheres.velocity[test::free_row(big, 1)].x,
                             0.01 * factor, 1e-8));
  EXPECT_GE(big.drag_solve_stats().solves, 2u);
  big.limits.max_drag_step = 2.0;
  EXPECT_THROW(big.check_health(), std::runtime_error);
}

// ---- pore pressure ---------------------------------------------------------------------------

TEST(MechanismDrainage, KernelIsNormalisedCompactAndItsGradientIsRight) {
  const double h = 3e-4;
  // Integral over space, 4 pi int_0^h r^2 W dr (Simpson, 2000 intervals): 1.
  const int n = 2000;
  double sum = 0.0;
  for (int k = 0; k <= n; ++k) {
    const double r = h * k / n;
    const double c = (k == 0 || k == n) ? 1.0 : (k % 2 ? 4.0 : 2.0);
    sum += c * 4.0 * std::numbers::pi * r * r * contact::pore_kernel(r, h);
  }
  EXPECT_NEAR(sum * h / n / 3.0, 1.0, 1e-12);
  EXPECT_EQ(contact::pore_kernel(h, h), 0.0);
  EXPECT_EQ(contact::pore_kernel(1.5 * h, h), 0.0);
  EXPECT_EQ(contact::pore_kernel_gradient_over_r(h, h), 0.0);
  EXPECT_EQ(contact::pore_kernel_gradient_over_r(2.0 * h, h), 0.0);
  EXPECT_TRUE(RelativelyNear(contact::pore_kernel(0.0, h),
                             21.0 / (2.0 * std::numbers::pi * h * h * h), 1e-15));
  for (const double q : {0.1, 0.4, 0.7, 0.95}) {
    const double r = q * h, d = 1e-6 * h;
    const double numeric =
        (contact::pore_kernel(r + d, h) - contact::pore_kernel(r - d, h)) / (2 * d);
    EXPECT_TRUE(RelativelyNear(contact::pore_kernel_gradient_over_r(r, h) * r, numeric, 1e-7)) << q;
    EXPECT_LT(numeric, 0.0);
  }
}

TEST(MechanismDrainage, EquationOfStateAndItsEnergy) {
  const double k = 2e5, phi0 = 0.45;
  EXPECT_EQ(contact::pore_pressure(k, phi0, phi0), 0.0);
  EXPECT_EQ(contact::pore_pressure(k, 0.8 * phi0, phi0), 0.0);  // no suction in tension
  EXPECT_TRUE(RelativelyNear(contact::pore_pressure(k, 1.1 * phi0, phi0), 0.1 * k, 1e-13));
  EXPECT_EQ(contact::pore_energy_density(k, 0.9 * phi0, phi0), 0.0);
  EXPECT_EQ(contact::pore_energy_density(k, phi0, phi0), 0.0);
  for (const double phi : {0.46, 0.5, 0.7}) {
    const double d = 1e-6;
    const double de = (contact::pore_energy_density(k, phi + d, phi0) -
                       contact::pore_energy_density(k, phi - d, phi0)) /
                      (2 * d);
    EXPECT_TRUE(RelativelyNear(de, contact::pore_pressure(k, phi, phi0) / (phi * phi), 1e-7))
        << phi;
  }
}

// Fluid and network spheres on a jittered lattice, none touching, the pore pressure on.
Json pore_scene(std::uint64_t seed, double spacing = 2.2e-4) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<Vec3> fluid, fv, net, nv;
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b)
      for (int c = 0; c < 3; ++c) {
        const Vec3 x{a * spacing, b * spacing, c * spacing};
        const Vec3 jitter = Vec3{u(rng), u(rng), u(rng)} * (0.03 * spacing);
        if ((a + b + c) % 3 == 0) {
          net.push_back(x + jitter);
          nv.push_back({});
        } else {
          fluid.push_back(x + jitter);
          fv.push_back({});
        }
      }
  Json s = drag_scene(fluid, fv, net, nv);
  s["drainage"]["bulk_modulus"] = 1e5;
  s["drainage"]["pressure_range_factor"] = 1.5;
  return s;
}

TEST(MechanismDrainage, PorePressureIsZeroInTheReferenceState) {
  System sys = test::build_system(pore_scene(5));
  const std::vector<double> phi = sys.pore_volume_fractions();
  ASSERT_EQ(sys.pore_reference.size(), sys.spheres.size());
  std::size_t fluid = 0;
  for (std::size_t i = 0; i < phi.size(); ++i) {
    EXPECT_EQ(sys.pore_reference[i], phi[i]);
    if (sys.spheres.species[i] == 0) {
      ++fluid;
      EXPECT_GT(phi[i], 0.0);
    }
  }
  EXPECT_GT(fluid, 10u);
  for (const Vec3& f : sys.spheres.force) EXPECT_EQ(norm(f), 0.0);
  EXPECT_EQ(sys.pore_energy(), 0.0);
}

// Compacts the reference state: phi0 scaled by `factor` < 1, so every fluid sphere is under
// pressure K (1 / factor - 1) before it moves.
System pressurised(std::uint64_t seed, double factor) {
  System sys = test::build_system(pore_scene(seed));
  for (double& p : sys.pore_reference) p *= factor;
  sys.compute_forces();
  return sys;
}

TEST(MechanismDrainage, PorePressureForcesAreCentralAndSumToZero) {
  System sys = pressurised(5, 0.8);
  const SphereArrays& sp = sys.spheres;
  Vec3 total{}, torque{};
  double scale = 0.0;
  for (std::size_t i = 0; i < sp.size(); ++i) {
    total += sp.force[i];
    torque += cross(sp.position[i], sp.force[i]);
    scale += norm(sp.force[i]);
  }
  ASSERT_GT(scale, 0.0);
  EXPECT_LT(norm(total), 1e-13 * scale);
  EXPECT_LT(norm(torque), 1e-13 * scale * 6e-4);  // 6e-4 m: the cloud's size
  EXPECT_GT(sys.pore_energy(), 0.0);
  // No drag-free energy sink: the pore energy is in the potential energy.
  EXPECT_EQ(sys.energies().pore, sys.pore_energy());
}

TEST(MechanismDrainage, PorePressureForceIsMinusTheEnergyGradient) {
  // F_k = -dU/dx_k, U = sum_i V_i e_i(phi_i), by central differences of the energy, for a fluid
  // and a network sphere and all three directions.
  System sys = pressurised(11, 0.85);
  for (const std::size_t input : {std::size_t{4}, std::size_t{0}}) {
    const std::size_t row = test::free_row(sys, input);
    const Vec3 f = sys.spheres.force[row];
    ASSERT_GT(norm(f), 0.0);
    const double d = 1e-9;
    for (int axis = 0; axis < 3; ++axis) {
      System a = sys, b = sys;
      Vec3 step{};
      (axis == 0 ? step.x : axis == 1 ? step.y : step.z) = d;
      a.spheres.position[row] += step;
      b.spheres.position[row] -= step;
      const double grad = (a.pore_energy() - b.pore_energy()) / (2 * d);
      const double fc = axis == 0 ? f.x : axis == 1 ? f.y : f.z;
      EXPECT_NEAR(fc, -grad, 1e-6 * norm(f)) << "input " << input << " axis " << axis;
    }
  }
}

TEST(MechanismDrainage, CompactionPushesTheWaterApart) {
  // Two fluid spheres closer than in the reference state repel (pressure on compaction); pulled
  // apart they feel nothing (no suction).
  Json s = drag_scene({{0, 0, 0}, {2.5e-4, 0, 0}}, {{0, 0, 0}, {0, 0, 0}}, {}, {});
  s["drainage"]["bulk_modulus"] = 1e5;
  System sys = test::build_system(s);
  const std::size_t a = test::free_row(sys, 0), b = test::free_row(sys, 1);
  System closer = sys;
  closer.spheres.position[b].x = closer.spheres.position[a].x + 2.2e-4;
  closer.compute_forces();
  EXPECT_LT(closer.spheres.force[a].x, 0.0);
  EXPECT_GT(closer.spheres.force[b].x, 0.0);
  EXPECT_EQ(closer.spheres.force[a].x, -closer.spheres.force[b].x);
  System apart = sys;
  apart.spheres.position[b].x = apart.spheres.position[a].x + 2.8e-4;
  apart.compute_forces();
  EXPECT_EQ(norm(apart.spheres.force[a]), 0.0);
}

TEST(MechanismDrainage, SchemaNeedsTheModelAndTheParametersTogether) {
  Json s = drag_scene({{0, 0, 0}}, {{0, 0, 0}}, {{2e-4, 0, 0}}, {{0, 0, 0}});
  s["models"].erase("drainage");
  EXPECT_THROW(test::build_system(s), InputError);
  Json t = drag_scene({{0, 0, 0}}, {{0, 0, 0}}, {{2e-4, 0, 0}}, {{0, 0, 0}});
  t["drainage"]["network_species"] = "fluid";
  EXPECT_THROW(test::build_system(t), InputError);
  // Off by default: the same scene without the mechanism has no force at all.
  Json u = drag_scene({{0, 0, 0}}, {{0.01, 0, 0}}, {{2e-4, 0, 0}}, {{0, 0, 0}});
  u["models"].erase("drainage");
  u.erase("drainage");
  System off = test::build_system(u);
  EXPECT_EQ(norm(off.spheres.force[0]), 0.0);
  EXPECT_EQ(off.drag_step_number(), 0.0);
  EXPECT_TRUE(off.pore_volume_fractions().empty());
  EXPECT_EQ(off.pore_energy(), 0.0);
  // The pore pressure's parameters: K > 0, 1 <= range factor <= 4, no range without K.
  for (const auto& [key, value] :
       std::vector<std::pair<std::string, double>>{{"bulk_modulus", 0.0},
                                                   {"bulk_modulus", -1e5},
                                                   {"pressure_range_factor", 0.5},
                                                   {"pressure_range_factor", 5.0}}) {
    Json v = pore_scene(1);
    v["drainage"][key] = value;
    EXPECT_THROW(test::build_system(v), InputError) << key << " " << value;
  }
  Json w = pore_scene(1);
  w["drainage"].erase("bulk_modulus");
  EXPECT_THROW(test::build_system(w), InputError);
}

}  // namespace
}  // namespace tetragel
