// The contact laws (solver/contact/laws.h, material.h) against closed forms, hand values and the
// derivatives of their own energies. Reference numbers marked "python" were computed with
// /usr/bin/python3 from the LIGGGHTS 3.8.0 formulas (gran_model_hertz.txt), not from this code.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "solver/contact/laws.h"
#include "solver/contact/material.h"
#include "tests/support/compare.h"
#include "tests/support/numeric.h"

namespace tetragel::contact {
namespace {

using test::central_derivative;
using test::RelativelyNear;

// Two different materials so that Y* and G* depend on both.
constexpr ElasticMaterial kStiff{1.0e8, 0.30};
constexpr ElasticMaterial kSoft{5.0e7, 0.45};

TEST(ContactMaterial, EffectiveModuliMatchHandValues) {
  // python: 1/((1-.3^2)/1e8 + (1-.45^2)/5e7) and 1/(2(2-.3)(1.3)/1e8 + 2(2-.45)(1.45)/5e7).
  // Tolerance: a few ulps of the 4-term sums.
  EXPECT_TRUE(RelativelyNear(effective_youngs_modulus(kStiff, kSoft), 39920159.680638716, 1e-14));
  EXPECT_TRUE(RelativelyNear(effective_shear_modulus(kStiff, kSoft), 7457121.551081282, 1e-14));
  // Symmetric in the two partners.
  EXPECT_DOUBLE_EQ(effective_youngs_modulus(kSoft, kStiff),
                   effective_youngs_modulus(kStiff, kSoft));
  // Same material: Y* = Y / (2 (1 - nu^2)).
  EXPECT_TRUE(RelativelyNear(effective_youngs_modulus(kStiff, kStiff), 1e8 / (2 * 0.91), 1e-14));
}

TEST(ContactMaterial, DampingBetaAndRayleighTime) {
  EXPECT_EQ(damping_beta(1.0), 0.0);
  EXPECT_TRUE(RelativelyNear(damping_beta(0.5), -0.2154537619662468, 1e-14));  // python
  EXPECT_LT(damping_beta(0.1), damping_beta(0.9));  // more dissipation, more negative
  // python: pi r sqrt(rho/G) / (0.1631 nu + 0.8766), r = 1 mm, rho = 1000, G = 1e8/2.6.
  EXPECT_TRUE(RelativelyNear(rayleigh_time(1e-3, 1000.0, kStiff), 1.7307966510447087e-05, 1e-14));
}

struct HertzCase {
  HertzParams params;
  double reff;
  double meff;
};

HertzCase unequal_pair(double restitution) {
  const double r1 = 1.0e-3, r2 = 2.5e-3, m1 = 4e-6, m2 = 7e-5;
  return {{effective_youngs_modulus(kStiff, kSoft), effective_shear_modulus(kStiff, kSoft),
           -2.0 * std::sqrt(5.0 / 6.0) * damping_beta(restitution)},
          r1 * r2 / (r1 + r2),
          m1 * m2 / (m1 + m2)};
}

TEST(ContactHertz, ForceOverlapIsTheClosedForm) {
  const HertzCase c = unequal_pair(0.5);
  const double ys = c.params.effective_youngs, gs = c.params.effective_shear;
  for (double dn : {1e-9, 3e-7, 1e-5, 2e-4}) {
    const HertzResult h = hertz(c.params, dn, 0.0, c.reff, c.meff);
    // At zero approach speed there is no damping: F = 4/3 Y* sqrt(R*) dn^(3/2). Tolerance:
    // the law computes sqrt(R* dn) dn, the closed form sqrt(R*) dn^1.5 -- a few ulps apart.
    EXPECT_TRUE(
        RelativelyNear(h.force, 4.0 / 3.0 * ys * std::sqrt(c.reff) * std::pow(dn, 1.5), 1e-14))
        << "dn = " << dn;
    EXPECT_TRUE(RelativelyNear(h.kn, 4.0 / 3.0 * ys * std::sqrt(c.reff * dn), 1e-14));
    EXPECT_TRUE(RelativelyNear(h.kt, 8.0 * gs * std::sqrt(c.reff * dn), 1e-14));
  }
}

TEST(ContactHertz, DampingIsLiggghtsViscous) {
  const HertzCase c = unequal_pair(0.3);
  const double dn = 2e-5, vn = -0.7;  // approaching
  const double sn = 2.0 * c.params.effective_youngs * std::sqrt(c.reff * dn);
  const double st = 8.0 * c.params.effective_shear * std::sqrt(c.reff * dn);
  const double beta = std::log(0.3) / std::sqrt(std::log(0.3) * std::log(0.3) + M_PI * M_PI);
  const double gamma_n = -2.0 * std::sqrt(5.0 / 6.0) * beta * std::sqrt(sn * c.meff);
  const double gamma_t = -2.0 * std::sqrt(5.0 / 6.0) * beta * std::sqrt(st * c.meff);
  const HertzResult h = hertz(c.params, dn, vn, c.reff, c.meff);
  EXPECT_TRUE(RelativelyNear(h.force, 2.0 / 3.0 * sn * dn - gamma_n * vn, 1e-14));
  EXPECT_TRUE(RelativelyNear(h.gamma_t, gamma_t, 1e-14));
  // Approaching adds repulsion; receding can make the total attractive (limitForce off).
  EXPECT_GT(h.force, hertz(c.params, dn, 0.0, c.reff, c.meff).force);
  EXPECT_LT(hertz(c.params, 1e-9, 5.0, c.reff, c.meff).force, 0.0);
}

TEST(ContactHertz, ForceIsTheDerivativeOfTheEnergy) {
  const HertzCase c = unequal_pair(1.0);
  for (double dn : {1e-8, 1e-6, 3e-5, 2e-4}) {
    const double h = 1e-3 * dn;
    const double dudn =
        central_derivative([&](double d) { return hertz_energy(c.params, d, c.reff); }, dn, h);
    // Five-point stencil at h = dn/1000: truncation ~ (h/dn)^4 ~ 1e-12, round-off ~ 1e-16 U/h ~
    // 1e-13 F; 1e-9 leaves a margin while any wrong prefactor or exponent fails by > 1e-2.
    EXPECT_TRUE(RelativelyNear(hertz(c.params, dn, 0.0, c.reff, c.meff).force, dudn, 1e-9))
        << "dn = " << dn;
  }
  EXPECT_EQ(hertz_energy(c.params, 0.0, c.reff), 0.0);
}

// Cohesion of the paper's Table 3a 11 pair, on spheres of unequal radius.
constexpr CohesionParams kBond{233.0, 1.98, 2.10};
constexpr double kRbar = 0.5 * (3.0e-5 + 2.0e-5);

TEST(ContactCohesion, ForceAtSampledDistances) {
  const double d_eq = 1.98 * kRbar, d_max = 2.10 * kRbar;
  // Exact zeros: overlapping well inside equilibrium, at equilibrium, beyond the cut-off.
  EXPECT_EQ(cohesion_force(kBond, 1.90 * kRbar, kRbar), 0.0);
  EXPECT_EQ(cohesion_force(kBond, d_eq, kRbar), 0.0);
  EXPECT_EQ(cohesion_force(kBond, d_max * (1 + 1e-12), kRbar), 0.0);
  EXPECT_EQ(cohesion_force(kBond, 3.0 * kRbar, kRbar), 0.0);
  // Between: F = 2 h (d_eq - d) < 0 (attractive); hand values for s = 2 (touching), s = 2.05 and
  // at the cut-off itself (included: the bond breaks just beyond s_max).
  const double touching = 2.0 * kRbar;
  EXPECT_TRUE(
      RelativelyNear(cohesion_force(kBond, touching, kRbar), 2 * 233.0 * (-0.02 * kRbar), 1e-12));
  EXPECT_TRUE(RelativelyNear(cohesion_force(kBond, 2.05 * kRbar, kRbar),
                             2 * 233.0 * (-0.07 * kRbar), 1e-12));
  EXPECT_TRUE(
      RelativelyNear(cohesion_force(kBond, d_max, kRbar), 2 * 233.0 * (d_eq - d_max), 1e-12));
  EXPECT_LT(cohesion_force(kBond, d_max, kRbar), 0.0);
}

TEST(ContactCohesion, ForceIsMinusTheEnergyGradient) {
  const double d_eq = kBond.s_eq * kRbar, d_max = kBond.s_max * kRbar;
  auto u = [&](double d) { return cohesion_energy(kBond, d, kRbar); };
  // Away from the kinks (d_eq, d_max) the stencil (h = 1e-4 of the bond range) is exact for
  // the quadratic; tolerance is round-off of U / h.
  const double h = 1e-4 * (d_max - d_eq);
  for (double f : {0.05, 0.3, 0.5, 0.9, 0.99}) {
    const double d = d_eq + f * (d_max - d_eq);
    EXPECT_TRUE(RelativelyNear(cohesion_force(kBond, d, kRbar), -central_derivative(u, d, h), 1e-7))
        << "fraction of bond range " << f;
  }
  // Flat inside equilibrium and beyond the cut-off (up to the stencil's round-off on the
  // constant -h (d_max - d_eq)^2, ~1e-16 |U| / h, far below the force scale).
  const double scale = 2.0 * kBond.strength * (d_max - d_eq);
  EXPECT_NEAR(central_derivative(u, 0.95 * d_eq, h), 0.0, 1e-9 * scale);
  EXPECT_EQ(central_derivative(u, 1.2 * d_max, h), 0.0);
  // Continuous at both kinks: no energy jump when a bond forms or breaks.
  // (Judged against the bond's depth |U(d_eq)|; a jump would be of that size.)
  const double depth = 233.0 * (d_max - d_eq) * (d_max - d_eq);
  EXPECT_TRUE(RelativelyNear(u(d_eq), -depth, 1e-12));
  EXPECT_EQ(u(d_max), 0.0);
  EXPECT_NEAR(u(d_max * (1 - 1e-12)), u(d_max * (1 + 1e-12)), 1e-9 * depth);
  EXPECT_DOUBLE_EQ(u(0.9 * d_eq), u(d_eq));
}

TEST(ContactTangential, SticksElasticallyThenSlidesAtTheCoulombLimit) {
  const TangentialParams p{0.4};
  const Vec3 n{0, 0, 1};
  const Vec3 vt{0.01, 0, 0};
  const double dt = 1e-6, kt = 2e4, gamma_t = 1e-3, fn = 1e-2;
  Vec3 shear{};
  // Sticking: F = -kt shear - gamma_t vt with shear = vt * (steps dt).
  Vec3 f = tangential_history(p, n, vt, dt, kt, gamma_t, fn, shear);
  EXPECT_TRUE(RelativelyNear(f.x, -kt * 0.01 * dt - gamma_t * 0.01, 1e-14));
  EXPECT_EQ(f.y, 0.0);
  // Keep loading until kt |shear| passes mu Fn = 4e-3 N, i.e. shear > 2e-7 m, i.e. > 20 steps.
  int steps = 1;
  while (kt * norm(shear) < p.friction * fn * (1 - 1e-12) && steps < 1000) {
    f = tangential_history(p, n, vt, dt, kt, gamma_t, fn, shear);
    ++steps;
  }
  ASSERT_GT(steps, 15);
  ASSERT_LT(steps, 30);
  for (int k = 0; k < 10; ++k) f = tangential_history(p, n, vt, dt, kt, gamma_t, -fn, shear);
  // Sliding: |F| = mu |Fn| (sign of Fn irrelevant), opposing the slip, spring held at the limit.
  EXPECT_TRUE(RelativelyNear(norm(f), p.friction * fn, 1e-14));
  EXPECT_LT(f.x, 0.0);
  EXPECT_TRUE(RelativelyNear(kt * norm(shear), p.friction * fn, 1e-14));
}

TEST(ContactTangential, HistoryIsProjectedIntoTheTangentPlane) {
  const TangentialParams p{10.0};  // no sliding
  Vec3 shear{1e-6, 0, 0};
  const Vec3 n = Vec3{1, 0, 1} * (1.0 / std::sqrt(2.0));  // the normal has rotated by 45 degrees
  const Vec3 f = tangential_history(p, n, {}, 1e-6, 1.0, 0.0, 1.0, shear);
  // Round-off of a 1e-6 m vector: ~1e-22.
  EXPECT_NEAR(dot(shear, n), 0.0, 1e-21);
  EXPECT_NEAR(shear.x, 0.5e-6, 1e-21);
  EXPECT_NEAR(dot(f, n), 0.0, 1e-21);
}

TEST(ContactRolling, Epsd2SaturatesAtMuRReffFn) {
  const RollingParams p{0.3, 0.0};
  const double reff = 1.2e-3, kt = 5e3, fn = 2e-2, dt = 1e-6;
  // Relative spin with a torsional part along n, which the rolling law must ignore.
  const Vec3 n{0, 0, 1};
  const Vec3 spin{3.0, -4.0, 50.0};
  const RollingInput in{n, spin, dt, reff, 1e4, kt, fn, 0.0};
  const double kr = kt * reff * reff;
  const double limit = 0.3 * reff * fn;  // mu_r R* |Fn|
  Vec3 spring{};
  Vec3 m = rolling_torque<RollingKind::kEpsd2>(p, in, spring);
  // Elastic: M = -kr wt dt after one step; |wt| = 5.
  EXPECT_TRUE(RelativelyNear(m.x, -kr * 3.0 * dt, 1e-14));
  EXPECT_TRUE(RelativelyNear(m.y, kr * 4.0 * dt, 1e-14));
  EXPECT_EQ(m.z, 0.0);
  // Saturation after limit / (kr |wt| dt) steps.
  const double steps_to_limit = limit / (kr * 5.0 * dt);
  ASSERT_GT(steps_to_limit, 10.0);
  for (int k = 0; k < static_cast<int>(steps_to_limit) + 5; ++k)
    m = rolling_torque<RollingKind::kEpsd2>(p, in, spring);
  EXPECT_TRUE(RelativelyNear(norm(m), limit, 1e-14));
  EXPECT_TRUE(RelativelyNear(m.x / norm(m), -0.6, 1e-14));  // opposes wt = (3, -4)/5
  EXPECT_TRUE(RelativelyNear(m.y / norm(m), 0.8, 1e-14));
  // Reversing the spin unloads the spring elastically (no jump to the opposite limit).
  const RollingInput back{n, -spin, dt, reff, 1e4, kt, fn, 0.0};
  const Vec3 m1 = rolling_torque<RollingKind::kEpsd2>(p, back, spring);
  EXPECT_TRUE(RelativelyNear(norm(m1), limit - kr * 5.0 * dt, 1e-12));
}

TEST(ContactRolling, EpsdStiffnessAndDamping) {
  const RollingParams p{0.2, 0.5};
  const double reff = 1e-3, kn = 3e4, fn = 1.0, dt = 1e-6, ir = 2e-12;
  const Vec3 spin{10.0, 0, 0};
  const RollingInput in{{0, 0, 1}, spin, dt, reff, kn, 1.0, fn, ir};
  const double kr = 2.25 * kn * 0.2 * 0.2 * reff * reff;  // Ai et al. (2011)
  const double cr = 0.5 * 2.0 * std::sqrt(ir * kr);
  Vec3 spring{};
  const Vec3 m = rolling_torque<RollingKind::kEpsd>(p, in, spring);
  EXPECT_TRUE(RelativelyNear(spring.x, -kr * 10.0 * dt, 1e-14));
  EXPECT_TRUE(RelativelyNear(m.x, -kr * 10.0 * dt - cr * 10.0, 1e-14));
  // At full mobilisation the damping is off: |M| = mu_r R* |Fn| exactly.
  for (int k = 0; k < 100000 && norm(spring) < 0.2 * reff * fn; ++k)
    rolling_torque<RollingKind::kEpsd>(p, in, spring);
  const Vec3 ms = rolling_torque<RollingKind::kEpsd>(p, in, spring);
  EXPECT_TRUE(RelativelyNear(norm(ms), 0.2 * reff * fn, 1e-14));
}

}  // namespace
}  // namespace tetragel::contact
