// Rate-time similarity's resolution check (solver/protocol/bead_run.h, docs/mechanisms.md §3):
// the bead's wave time and each mechanism's half-time against closed forms, the alpha scaling,
// the measured hold half-time, and the threshold.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "solver/protocol/bead_run.h"

namespace tetragel::bead_run {
namespace {

// A bead of H0 = W0 = 1 mm at density 1000 kg/m^3 with 10 mN at 30 % strain:
// P = 0.01 / (pi/4 1e-6) = 12732 Pa, M = P / 0.3 = 42441 Pa, t_w = 1e-3 sqrt(1000 / M).
constexpr double kH = 1e-3, kForce = 0.01, kStrain = 0.3;
const double kMass = 1000.0 * std::numbers::pi / 6.0 * kH * kH * kH;
const double kModulus = kForce / (0.25 * std::numbers::pi * kH * kH) / kStrain;
const double kWave = kH * std::sqrt(1000.0 / kModulus);

TimeScaleCheck check(const MechanismSpec& m, const std::vector<double>& t = {},
                     const std::vector<double>& f = {}) {
  return time_scale_check(m, kH, kH, kForce, kStrain, kMass, t, f);
}

MechanismSpec maxwell(double tau, double alpha) {
  MechanismSpec m;
  m.maxwell = true;
  m.maxwell_stiffness_ratio = 1.0;
  m.maxwell_relaxation_time = tau;
  m.time_scale = alpha;
  return m;
}

TEST(TimeScaleCheck, TheWaveTimeIsTheHeightOverTheBeadsSoundSpeed) {
  const TimeScaleCheck c = check(maxwell(0.1, 1.0));
  ASSERT_TRUE(c.applies);
  EXPECT_NEAR(c.density, 1000.0, 1e-9);
  EXPECT_NEAR(c.apparent_modulus, 42441.318, 1e-3);
  EXPECT_NEAR(c.wave_time, kWave, 1e-15);
  EXPECT_NEAR(c.wave_time, 1.535e-4, 1e-7);
}

TEST(TimeScaleCheck, AMaxwellHalfTimeIsTauLn2OverAlpha) {
  // tau = 0.1 s: 69.3 ms at alpha = 1, 6.93 ms at 10 (45 wave times, resolved), 0.693 ms at 100
  // (4.5 wave times, not).
  for (const double alpha : {1.0, 10.0, 100.0}) {
    const TimeScaleCheck c = check(maxwell(0.1, alpha));
    ASSERT_EQ(c.times.size(), 1u);
    EXPECT_EQ(c.times[0].source, "maxwell");
    EXPECT_NEAR(c.times[0].half_time, 0.1 * std::log(2.0) / alpha, 1e-15);
    EXPECT_NEAR(c.times[0].ratio, c.times[0].half_time / kWave, 1e-12);
    EXPECT_DOUBLE_EQ(c.min_ratio, c.times[0].ratio);
    EXPECT_EQ(c.resolved, alpha < 50.0) << alpha;
  }
}

TEST(TimeScaleCheck, TheDrainageHalfTimeIsBiotsOverTheHalfHeight) {
  // 0.0305 a^2 mu (1/M + 1/K) / (alpha k), a = H0 / 2; without pore pressure 1/K = 0.
  MechanismSpec m;
  m.drainage = true;
  m.permeability = 1e-12;
  m.viscosity = 1e-3;
  const double a2 = 0.25 * kH * kH;
  TimeScaleCheck c = check(m);
  ASSERT_EQ(c.times.size(), 1u);
  EXPECT_EQ(c.times[0].source, "drainage");
  EXPECT_NEAR(c.times[0].half_time, 0.0305 * a2 * 1e-3 / kModulus / 1e-12, 1e-15);
  m.pore_pressure = true;
  m.pore_bulk_modulus = 1e6;
  c = check(m);
  const double t1 = 0.0305 * a2 * 1e-3 * (1.0 / kModulus + 1e-6) / 1e-12;
  EXPECT_NEAR(c.times[0].half_time, t1, 1e-15);
  EXPECT_NEAR(t1, 1.873e-4, 1e-7);  // 1.2 wave times: not resolved
  EXPECT_FALSE(c.resolved);
  m.time_scale = 4.0;  // k x 4: a quarter of the time
  EXPECT_NEAR(check(m).times[0].half_time, 0.25 * t1, 1e-15);
  m.time_scale = 1.0;
  m.permeability = 1e-14;  // 100 x the time: 120 wave times
  c = check(m);
  EXPECT_NEAR(c.times[0].half_time, 100.0 * t1, 1e-13);
  EXPECT_TRUE(c.resolved);
}

TEST(TimeScaleCheck, AHoldThatRelaxesIsCheckedAtItsMeasuredHalfTime) {
  // F = 1 + exp(-t / T) over 20 T: half the drop at T ln 2 (to a sample of 0.01 T). The element's
  // own half-time (tau = 1 s) is resolved; the hold's (T = 1 ms = 6.5 wave times) is not.
  const double T = 1e-3;
  std::vector<double> t, f;
  for (int k = 0; k <= 2000; ++k) {
    t.push_back(0.5 + 0.01 * T * k);  // a hold starting at 0.5 s
    f.push_back(1.0 + std::exp(-0.01 * k));
  }
  TimeScaleCheck c = check(maxwell(1.0, 1.0), t, f);
  ASSERT_EQ(c.times.size(), 2u);
  EXPECT_EQ(c.times[1].source, "hold");
  EXPECT_NEAR(c.times[1].half_time, T * std::log(2.0), 0.011 * T);
  EXPECT_NEAR(c.min_ratio, c.times[1].ratio, 1e-12);
  EXPECT_FALSE(c.resolved);
  // A hold that relaxes by less than 5 % has no half-time worth checking.
  for (double& x : f) x = 1.0 + 0.04 * (x - 1.0);
  c = check(maxwell(1.0, 1.0), t, f);
  ASSERT_EQ(c.times.size(), 1u);
  EXPECT_TRUE(c.resolved);
}

TEST(TimeScaleCheck, WithoutAMechanismOrALoadedBeadItDoesNotApply) {
  EXPECT_FALSE(check(MechanismSpec{}).applies);
  const MechanismSpec m = maxwell(1.0, 1.0);
  EXPECT_FALSE(time_scale_check(m, kH, kH, 0.0, kStrain, kMass, {}, {}).applies);
  EXPECT_FALSE(time_scale_check(m, 0.0, kH, kForce, kStrain, kMass, {}, {}).applies);
}

}  // namespace
}  // namespace tetragel::bead_run
