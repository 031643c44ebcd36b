// The Maxwell bond element (solver/contact/laws.h, docs/mechanisms.md): the exact exponential
// update against the analytic stress relaxation of a held bond, the constant-rate solution, a
// fine RK4 solution of the ODE under a varying rate, the dissipated energy of a sinusoidal cycle
// against its closed form; then through a System: the force on a bonded pair, the state kept in
// ContactHistory::bond across neighbour-list rebuilds, and a reset when the bond breaks.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "solver/contact/laws.h"
#include "tests/support/compare.h"
#include "tests/support/scene.h"

namespace tetragel {
namespace {

using contact::MaxwellParams;
using contact::MaxwellStep;
using test::RelativelyNear;

constexpr MaxwellParams kElement{300.0, 2.0e-3};  // k_m [N/m], tau [s]

TEST(MechanismMaxwell, StepFactorsAreTheClosedForm) {
  const double dt = 1.0e-5;
  const MaxwellStep s = contact::maxwell_step(kElement, dt);
  EXPECT_TRUE(RelativelyNear(s.decay, std::exp(-dt / kElement.relaxation_time), 1e-15));
  EXPECT_TRUE(RelativelyNear(
      s.gain, kElement.relaxation_time * -std::expm1(-dt / kElement.relaxation_time), 1e-12));
  // dt >> tau: the spring forgets at once and the element is a dashpot, e = rdot tau.
  const MaxwellStep stiff = contact::maxwell_step({300.0, 1e-9}, 1e-5);
  EXPECT_EQ(stiff.decay, 0.0);
  EXPECT_TRUE(RelativelyNear(contact::maxwell_elongation(stiff, 1.0, 0.5), 0.5e-9, 1e-12));
}

TEST(MechanismMaxwell, SignOfTheForce) {
  // Elongation > 0 (the bond was stretched): the force on i pulls it back toward j (along -n).
  EXPECT_LT(contact::maxwell_force(kElement.stiffness, 1e-6), 0.0);
  EXPECT_GT(contact::maxwell_force(kElement.stiffness, -1e-6), 0.0);
  EXPECT_EQ(contact::maxwell_force(0.0, 1e-6), 0.0);
  // Stretching (rdot > 0) from rest builds a positive elongation.
  EXPECT_GT(contact::maxwell_elongation(contact::maxwell_step(kElement, 1e-6), 0.0, 1e-3), 0.0);
}

TEST(MechanismMaxwell, HeldBondRelaxesExactlyExponentially) {
  // Held at fixed length after a stretch e0: F(t) = -k e0 exp(-t / tau), for any step size
  // (also dt > tau). Tolerance: round-off of n products.
  const double e0 = 2.0e-6;
  for (const double dt : {1e-7, 1e-4, 5e-3}) {
    const MaxwellStep s = contact::maxwell_step(kElement, dt);
    double e = e0;
    for (int n = 1; n <= 200; ++n) {
      e = contact::maxwell_elongation(s, e, 0.0);
      const double t = n * dt;
      const double analytic = e0 * std::exp(-t / kElement.relaxation_time);
      if (analytic < 1e-280) break;
      ASSERT_TRUE(RelativelyNear(e, analytic, 1e-12)) << "dt " << dt << " step " << n;
    }
  }
}

TEST(MechanismMaxwell, ConstantRateIsExactAndSaturates) {
  // From rest at rate v: e(t) = v tau (1 - exp(-t / tau)), force saturating at -k v tau.
  const double v = 3e-3, dt = 2.5e-5;
  const MaxwellStep s = contact::maxwell_step(kElement, dt);
  double e = 0.0;
  for (int n = 1; n <= 2000; ++n) {
    e = contact::maxwell_elongation(s, e, v);
    const double t = n * dt;
    ASSERT_TRUE(RelativelyNear(
        e, v * kElement.relaxation_time * -std::expm1(-t / kElement.relaxation_time), 1e-11))
        << "step " << n;
  }
  EXPECT_TRUE(RelativelyNear(e, v * kElement.relaxation_time, 1e-9));
}

// de/dt = rdot(t) - e / tau with rdot = A w cos(w t), by classical RK4 at a tiny step.
double rk4_elongation(double amplitude, double omega, double tau, double t_end, int steps) {
  const double h = t_end / steps;
  auto f = [&](double t, double e) { return amplitude * omega * std::cos(omega * t) - e / tau; };
  double e = 0.0, t = 0.0;
  for (int n = 0; n < steps; ++n, t += h) {
    const double k1 = f(t, e), k2 = f(t + 0.5 * h, e + 0.5 * h * k1);
    const double k3 = f(t + 0.5 * h, e + 0.5 * h * k2), k4 = f(t + h, e + h * k3);
    e += h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4);
  }
  return e;
}

// The update as the pair loop uses it: the rate over a step is the half-step (midpoint) rate.
double exponential_elongation(double amplitude, double omega, double tau, double t_end, int steps) {
  const double dt = t_end / steps;
  const MaxwellStep s = contact::maxwell_step({1.0, tau}, dt);
  double e = 0.0;
  for (int n = 0; n < steps; ++n)
    e = contact::maxwell_elongation(s, e, amplitude * omega * std::cos(omega * (n + 0.5) * dt));
  return e;
}

TEST(MechanismMaxwell, UpdateConvergesToTheOdeAtSmallSteps) {
  // A varying rate (one and a half periods of a sinusoid, period ~ tau): the update is exact for
  // a constant rate, so its error comes from the rate's variation within a step, second order.
  const double amplitude = 1e-6, tau = kElement.relaxation_time;
  const double omega = 2.0 * std::numbers::pi / (1.3 * tau), t_end = 1.5 * 1.3 * tau;
  const double reference = rk4_elongation(amplitude, omega, tau, t_end, 200000);
  const double coarse =
      std::fabs(exponential_elongation(amplitude, omega, tau, t_end, 400) - reference);
  const double fine =
      std::fabs(exponential_elongation(amplitude, omega, tau, t_end, 800) - reference);
  // Small dt (t_end / 800 ~ tau / 400): within 1e-5 of the amplitude.
  EXPECT_LT(fine, 1e-5 * amplitude);
  // Second order: halving dt divides the error by about 4 (3 to 5 allowed for the phase of
  // the sampled sinusoid).
  EXPECT_GT(coarse / fine, 3.0);
  EXPECT_LT(coarse / fine, 5.0);
}

TEST(MechanismMaxwell, CycleDissipatesTheClosedFormEnergy) {
  // Bond length r = A sin(w t): in the steady state the work done on the element over a period is
  // pi A^2 k w tau / (1 + w^2 tau^2) (the loss modulus), always > 0: the element only dissipates.
  const double amplitude = 1e-6, k = kElement.stiffness, tau = kElement.relaxation_time;
  for (const double wtau : {0.3, 1.0, 4.0}) {
    const double omega = wtau / tau;
    const double period = 2.0 * std::numbers::pi / omega;
    const int per_period = 20000;
    const double dt = period / per_period;
    const MaxwellStep s = contact::maxwell_step(kElement, dt);
    double e = 0.0, work = 0.0;
    for (int n = 0; n < 30 * per_period; ++n) {  // 30 periods: the transient (tau) has died
      const double rdot = amplitude * omega * std::cos(omega * (n + 0.5) * dt);
      const double e_new = contact::maxwell_elongation(s, e, rdot);
      // Work on the element = integral of (k e) dr, trapezoidal in e over the step.
      if (n >= 29 * per_period) work += 0.5 * k * (e + e_new) * rdot * dt;
      e = e_new;
    }
    const double expected =
        std::numbers::pi * amplitude * amplitude * k * wtau / (1.0 + wtau * wtau);
    EXPECT_GT(work, 0.0);
    // Tolerance 0.1 %: discretisation of a 20000-step period.
    EXPECT_TRUE(RelativelyNear(work, expected, 1e-3))
        << "w tau " << wtau << ": " << work << " vs " << expected;
  }
}

// Two spheres of species "net" with cohesion and a Maxwell element, moving apart along x. Dense
// (1e7 kg/m^3), so that the bond forces barely slow them over a test.
test::Json bonded_pair(double gap_s, double v, const MaxwellParams& element = kElement) {
  using namespace test;
  Json s = scene(Json::array({species("net", 1e8, 0.3, 1.0e7)}),
                 {{"tangential", "history"},
                  {"rolling", "none"},
                  {"cohesion", "truncated_harmonic"},
                  {"bond_viscosity", "maxwell"}},
                 1e-8, 0);
  Json p = pair("net", "net", ContactSpec{.restitution = 0.5, .friction = 0.5});
  p["cohesion"] = {{"h", 200.0}, {"s_eq", 1.98}, {"s_max", 2.10}};
  p["maxwell"] = {{"stiffness", element.stiffness}, {"relaxation_time", element.relaxation_time}};
  s["pairs"] = Json::array({p});
  const double r = 1e-4;
  s["spheres"] = Json::array({sphere("net", r, {0, 0, 0}, {-0.5 * v, 0, 0}),
                              sphere("net", r, {gap_s * r, 0, 0}, {0.5 * v, 0, 0})});
  return s;
}

TEST(MechanismMaxwell, PairLoopAppliesTheElementBesideTheCohesion) {
  // At s = 2.05 (bonded, not touching), separating at v: after the first evaluation
  // e = gain v, and the force on the sphere at larger x is cohesion + Maxwell, both along -x.
  const double v = 0.02, r = 1e-4;
  System sys = test::build_system(bonded_pair(2.05, v));
  const std::size_t right = test::free_row(sys, 1);
  const double e = contact::maxwell_step(kElement, sys.dt).gain * v;
  const double cohesion = 2.0 * 200.0 * (1.98 * r - 2.05 * r);
  EXPECT_TRUE(RelativelyNear(sys.spheres.force[right].x, cohesion - kElement.stiffness * e, 1e-9));
  EXPECT_TRUE(RelativelyNear(sys.spheres.force[test::free_row(sys, 0)].x,
                             -(cohesion - kElement.stiffness * e), 1e-9));
  // The state is the history's bond slot, and survives a rebuild of the list.
  const ContactHistory& h = sys.neighbors.history_.at(0);
  EXPECT_TRUE(RelativelyNear(h.bond, e, 1e-12));
  sys.refresh_neighbors();
  ASSERT_EQ(sys.neighbors.entries(), 1u);
  EXPECT_TRUE(RelativelyNear(sys.neighbors.history_.at(0).bond, e, 1e-12));
  // Its spring energy is counted with the other springs.
  EXPECT_TRUE(RelativelyNear(sys.energies().spring, 0.5 * kElement.stiffness * e * e, 1e-9));
}

TEST(MechanismMaxwell, ElementFollowsTheOdeThroughTheSystemAndResetsWhenTheBondBreaks) {
  // Separating at about constant speed (the heavy spheres slow by < 1 % over the run): with
  // tau = 5 us, about a quarter of the bonded time, e tracks v tau (1 - exp(-t / tau)) within 2 %;
  // then the pair passes s_max, the bond breaks and the element is unstressed.
  const double v = 0.5, r = 1e-4;
  const MaxwellParams element{300.0, 5e-6};
  System sys = test::build_system(bonded_pair(2.0, v, element));
  const std::size_t a = test::free_row(sys, 0), b = test::free_row(sys, 1);
  double t_bonded = 0.0;
  while (norm(sys.spheres.position[b] - sys.spheres.position[a]) < 2.09 * r) {
    sys.step();
    t_bonded = sys.time;
  }
  const double vrel = sys.spheres.velocity[b].x - sys.spheres.velocity[a].x;
  EXPECT_TRUE(RelativelyNear(vrel, v, 0.02));
  const double expected =
      v * element.relaxation_time * -std::expm1(-t_bonded / element.relaxation_time);
  EXPECT_TRUE(RelativelyNear(sys.neighbors.history_.at(0).bond, expected, 0.02))
      << sys.neighbors.history_.at(0).bond << " vs " << expected;
  while (norm(sys.spheres.position[b] - sys.spheres.position[a]) < 2.12 * r) sys.step();
  sys.step();
  const ContactHistory h =
      sys.neighbors.entries() ? sys.neighbors.history_.at(0) : ContactHistory{};
  EXPECT_FALSE(h.current(sys.epoch()) && h.bond != 0.0);
  EXPECT_EQ(sys.spheres.force[b].x, 0.0);
}

TEST(MechanismMaxwell, SchemaRejectsMaxwellWithoutItsModelOrCohesion) {
  test::Json s = bonded_pair(2.05, 0.0);
  s["models"].erase("bond_viscosity");
  EXPECT_THROW(test::build_system(s), InputError);
  test::Json t = bonded_pair(2.05, 0.0);
  t["models"]["cohesion"] = "none";
  EXPECT_THROW(test::build_system(t), InputError);
  EXPECT_EQ(sizeof(ContactHistory), 64u);
}

}  // namespace
}  // namespace tetragel
