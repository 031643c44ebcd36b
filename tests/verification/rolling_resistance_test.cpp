// Verification group 4: rolling resistance (epsd2, LIGGGHTS `rolling_friction epsd2`).
//
// 1. Saturation: between two pressed spheres turning relative to each other, the rolling spring
//    torque grows by kr |w_t| dt per step and stops at mu_r R* |Fn|, R* = r_i r_j / (r_i + r_j).
//
// 2. A solid sphere rolling on a wall comes to rest at the distance the model predicts.
//    Derivation (sphere rolling along +x, spin w about +y, contact point at -r z):
//      m dv/dt = F                     F: friction force on the sphere along x
//      I dw/dt = -r F - M              M = mu_r r N: the fully mobilised rolling torque, opposing w
//                                      (torque of F at -r z is (-r z) x (F x) = -r F y)
//    Rolling without slip, v = w r, so dw/dt = a / r:
//      I a / r = -r m a - M   =>   a = -M r / (I + m r^2) = -mu_r N r^2 / (7/5 m r^2)
//      a = -(5/7) mu_r g   (N = m g; solid sphere I = 2/5 m r^2)
//    and the friction needed to keep the no-slip condition, |F| = m |a| = 5/7 mu_r m g, must stay
//    below mu m g: mu >= 5/7 mu_r (here mu = 0.7, mu_r = 0.3). With constant deceleration the
//    sphere stops after t_stop = v0 / |a| = 7 v0 / (5 mu_r g) at the distance
//      s = v0^2 / (2 |a|) = 7 v0^2 / (10 mu_r g).
//    The rolling spring's elastic wind-up before it saturates, mu_r N / (kr) with kr = kt r^2, is
//    ~1e-5 rad here (~1e-8 m of travel), far below the tolerance.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "tests/support/compare.h"
#include "tests/support/numeric.h"
#include "tests/support/scene.h"

namespace tetragel::test {
namespace {

constexpr double kYoungs = 1.0e8, kPoisson = 0.3, kDensity = 1000.0;
constexpr double kMu = 0.7, kMuR = 0.3, kG = 9.81;

Json rolling_scene(double restitution) {
  Json s = scene(Json::array({species("s", kYoungs, kPoisson, kDensity)}),
                 {{"tangential", "history"}, {"rolling", "epsd2"}}, 1.0, 0);
  s["time"] = {{"dt_rayleigh_fraction", 0.1}, {"steps", 0}};
  const ContactSpec c{.restitution = restitution, .friction = kMu, .rolling_friction = kMuR};
  s["pairs"] = Json::array({pair("s", "s", c)});
  s["wall_material"] = {{"youngs_modulus", kYoungs}, {"poisson_ratio", kPoisson}};
  s["wall_pairs"] = Json::array({wall_pair("s", c)});
  return s;
}

TEST(RollingResistance, PairTorqueSaturatesAtMuRReffFn) {
  const double ri = 1.0e-3, rj = 1.8e-3, dn = 1e-5;
  const Vec3 n = Vec3{0, 0.6, 0.8};  // from j to i
  Json s = rolling_scene(0.5);
  // Spins chosen so that the contact points do not slip (w_i cri + w_j crj = 0 with cri =
  // ri - dn/2, crj = rj - dn/2): the tangential spring stays unloaded and the torque on i is the
  // rolling torque alone. The relative spin w_i - w_j is perpendicular to n.
  const double cri = ri - 0.5 * dn, crj = rj - 0.5 * dn;
  const Vec3 wi{100.0, 0, 0};
  const Vec3 wj = wi * (-cri / crj);
  s["spheres"].push_back(sphere("s", ri, n * (ri + rj - dn), {}, wi));
  s["spheres"].push_back(sphere("s", rj, {0, 0, 0}, {}, wj));
  System sys = build_system(s);
  const std::size_t ia = free_row(sys, 0), ib = free_row(sys, 1);

  const double fn = dot(sys.spheres.force[ia], n);
  ASSERT_GT(fn, 0.0);
  const double reff = ri * rj / (ri + rj);
  const double limit = kMuR * reff * fn;
  const double kt = 8.0 * sys.pair[0].hertz.effective_shear * std::sqrt(reff * dn);
  const double w_rel = norm(wi - wj);
  // After the first evaluation (in initialise) the torque is kr |w_t| dt, kr = kt R*^2.
  const double first = kt * reff * reff * w_rel * sys.dt;
  EXPECT_TRUE(RelativelyNear(norm(sys.spheres.torque[ia]), first, 1e-12));
  const int to_limit = static_cast<int>(std::ceil(limit / first));
  ASSERT_GT(to_limit, 5);
  ASSERT_LT(to_limit, 100000);
  // Evaluate the forces again and again without moving: the spring winds up to the limit.
  for (int k = 0; k < to_limit + 10; ++k) sys.compute_forces();
  const Vec3 ti = sys.spheres.torque[ia];
  EXPECT_TRUE(RelativelyNear(norm(ti), limit, 1e-12));
  EXPECT_TRUE(RelativelyNear(dot(ti, wi - wj) / (norm(ti) * w_rel), -1.0, 1e-12));  // opposes
  EXPECT_LT(norm(ti + sys.spheres.torque[ib]), 1e-12 * limit);
  // Nothing slipped, so no tangential force: the force is still the Hertz normal force.
  EXPECT_LT(norm(sys.spheres.force[ia] - n * fn), 1e-12 * fn);
}

// The energy the rolling spring stores, |M|^2 / (2 kr), is in energies().spring for both laws:
// kr = kt R*^2 (epsd2) and kr = 2.25 kn mu_r^2 R*^2 (epsd). Wound up below the limit without
// moving (as above), the stored energy is the closed form of the torque reached.
TEST(RollingResistance, RollingSpringEnergyIsCountedForEpsdAndEpsd2) {
  for (const char* law : {"epsd2", "epsd"}) {
    const double ri = 1.0e-3, rj = 1.8e-3, dn = 1e-5;
    const Vec3 n = Vec3{0, 0.6, 0.8};
    Json s = rolling_scene(0.5);
    s["models"]["rolling"] = law;
    s["pairs"][0]["rolling_damping"] = 0.0;
    const double cri = ri - 0.5 * dn, crj = rj - 0.5 * dn;
    const Vec3 wi{10.0, 0, 0};
    const Vec3 wj = wi * (-cri / crj);
    s["spheres"].push_back(sphere("s", ri, n * (ri + rj - dn), {}, wi));
    s["spheres"].push_back(sphere("s", rj, {0, 0, 0}, {}, wj));
    System sys = build_system(s);
    const std::size_t ia = free_row(sys, 0);
    for (int k = 0; k < 5; ++k) sys.compute_forces();  // 6 evaluations: far below the limit
    const double reff = ri * rj / (ri + rj);
    const double kt = 8.0 * sys.pair[0].hertz.effective_shear * std::sqrt(reff * dn);
    const double kn = 4.0 / 3.0 * sys.pair[0].hertz.effective_youngs * std::sqrt(reff * dn);
    const double kr =
        std::string(law) == "epsd2" ? kt * reff * reff : 2.25 * kn * kMuR * kMuR * reff * reff;
    const double m = norm(sys.spheres.torque[ia]);
    ASSERT_GT(m, 0.0) << law;
    EXPECT_TRUE(RelativelyNear(m, 6.0 * kr * norm(wi - wj) * sys.dt, 1e-9)) << law;
    EXPECT_TRUE(RelativelyNear(sys.energies().spring, 0.5 * m * m / kr, 1e-9)) << law;
  }
}

TEST(RollingResistance, RollingSphereStopsAtThePredictedDistance) {
  const double r = 1.0e-3, v0 = 0.05;
  const double mass = kDensity * 4.0 / 3.0 * M_PI * r * r * r;
  const double ystar = kYoungs / (2 * (1 - kPoisson * kPoisson));
  const double dn0 = std::pow(mass * kG / (4.0 / 3.0 * ystar * std::sqrt(r)), 2.0 / 3.0);
  const double lever = r - dn0;  // the solver's lever arm to the contact point on the wall
  Json s = rolling_scene(0.3);
  s["walls"] = Json::array({wall("floor", {0, 0, 0}, {0, 0, 1})});
  s["gravity"] = vec({0, 0, -kG});
  s["spheres"].push_back(sphere("s", r, {0, 0, lever}, {v0, 0, 0}, {0, v0 / lever, 0}));
  System sys = build_system(s);

  const double decel = 5.0 / 7.0 * kMuR * kG;
  const double t_stop = v0 / decel;
  const double distance = 7.0 * v0 * v0 / (10.0 * kMuR * kG);
  ASSERT_GT(t_stop / sys.dt, 1000.0);

  std::vector<double> t_fit, v_fit;
  double x_max = 0.0, max_slip = 0.0, t_first_stop = -1.0;
  const auto n_steps = static_cast<std::uint64_t>(1.5 * t_stop / sys.dt);
  for (std::uint64_t k = 0; k < n_steps; ++k) {
    sys.step();
    const double t = sys.time;
    const double v = sys.spheres.velocity[0].x;
    x_max = std::max(x_max, sys.spheres.position[0].x);
    if (t_first_stop < 0.0 && v <= 0.0) t_first_stop = t;
    if (t < 0.9 * t_stop) {
      max_slip = std::max(max_slip, std::fabs(v - sys.spheres.angular_velocity[0].y * lever));
      if (t > 0.1 * t_stop) {
        t_fit.push_back(t);
        v_fit.push_back(v);
      }
    }
  }
  // It rolled (the contact point did not slip by more than 1% of v0) ...
  EXPECT_LT(max_slip, 0.01 * v0);
  // ... decelerating at 5/7 mu_r g (fit over 80% of the way; the rolling torque uses |Fn| which
  // equals m g to dn/r ~ 1e-4; the ringing of the stuck tangential spring averages out) ...
  const LinearFit fit = linear_fit(t_fit, v_fit);
  EXPECT_TRUE(RelativelyNear(fit.slope, -decel, 2e-3));
  // ... and stopped at t_stop, having travelled 7 v0^2 / (10 mu_r g). 0.5%: the discretisation
  // (t_stop / dt ~ 1e4 steps) and the elastic wind-up are both < 1e-4; without rolling
  // resistance it would not stop at all, with the torque mu_r r N applied as in a sliding
  // sphere (a = mu_r g) it would stop at 5/7 of the distance.
  ASSERT_GT(t_first_stop, 0.0) << "the sphere never stopped";
  EXPECT_TRUE(RelativelyNear(t_first_stop, t_stop, 5e-3));
  EXPECT_TRUE(RelativelyNear(x_max, distance, 5e-3));
  // At rest it stays put: no creep beyond the elastic spring-back (< 1e-3 of the distance).
  EXPECT_GT(sys.spheres.position[0].x, (1 - 1e-3) * distance);
  EXPECT_LT(std::fabs(sys.spheres.velocity[0].x), 1e-3 * v0);
}

}  // namespace
}  // namespace tetragel::test
