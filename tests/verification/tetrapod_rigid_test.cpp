// Verification group 5: rigid tetrapods.
//  - A free tetrapod (no contacts, no gravity) keeps its energy and angular momentum, turns by
//    exactly exp(omega t) (the integrator's exact rotation for an isotropic body), and its member
//    spheres sit at their body offsets with the rigid-body velocities V + omega x arm.
//  - A tetrapod hitting a wall on one member sphere:
//      frictionless, e = 1: kinetic energy is conserved across the impact; the wall force is
//      along the normal z, so V_x, V_y and the z component of the total angular momentum (about
//      any point) are conserved exactly; the impulse equals the rigid-body collision law
//      J = -(1 + e) u_n / (1/m + |a x n|^2 / I).
//      with friction: the only external force acts at the contact point P(t) on the plane, so the
//      angular momentum about the fixed first contact point P0 changes only by the moment of the
//      force about P0, integral (P(t) - P0) x F dt, which is small because P hardly moves.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "solver/contact/material.h"
#include "tests/support/compare.h"
#include "tests/support/scene.h"

namespace tetragel::test {
namespace {

constexpr double kR = 1.0e-3;    // member sphere radius
constexpr double kXi = 1.5e-3;   // circumradius
constexpr double kRho = 1723.0;  // paper's tetrapod density

Json tetrapod_scene(const ContactSpec& wall_contact, const std::string& tangential) {
  Json s = scene(Json::array({species("t", 1.0e8, 0.3, kRho)}),
                 {{"tangential", tangential}, {"rolling", "none"}}, 1.0, 0);
  s["time"] = {{"dt_rayleigh_fraction", 0.1}, {"steps", 0}};
  s["pairs"] = Json::array({pair("t", "t", {.restitution = 0.5})});
  s["tetrapod"] = {{"species", "t"}, {"sphere_radius", kR}, {"circumradius", kXi}};
  s["wall_material"] = {{"youngs_modulus", 2.0e8}, {"poisson_ratio", 0.25}};
  s["wall_pairs"] = Json::array({wall_pair("t", wall_contact)});
  return s;
}

Json tetrapod(const Vec3& x, const Quat& q, const Vec3& v, const Vec3& w) {
  return {{"position", vec(x)},
          {"orientation", Json::array({q.w, q.x, q.y, q.z})},
          {"velocity", vec(v)},
          {"angular_velocity", vec(w)}};
}

Vec3 omega_of(const System& s) {
  return s.tetrapods.angular_momentum[0] * (1.0 / s.tetrapods.inertia);
}

// Total angular momentum about the origin: orbital plus spin.
Vec3 total_angular_momentum(const System& s) {
  const TetrapodArrays& t = s.tetrapods;
  return cross(t.position[0], t.velocity[0] * t.mass) + t.angular_momentum[0];
}

TEST(TetrapodRigid, FreeTetrapodIsExactlyRigidAndConservative) {
  Json s = tetrapod_scene({.restitution = 1.0}, "history");
  const Quat q0 = normalized(Quat{0.9, 0.1, -0.3, 0.2});
  const Vec3 w0{30.0, -50.0, 80.0};
  s["tetrapods"] = Json::array({tetrapod({1e-3, 2e-3, 3e-3}, q0, {0.1, 0.2, -0.1}, w0)});
  System sys = build_system(s);
  ASSERT_EQ(sys.spheres.size(), 4u);
  ASSERT_EQ(sys.neighbors.entries(), 0u);  // members of one tetrapod never interact

  const double e0 = sys.energies().kinetic();
  const Vec3 l0 = total_angular_momentum(sys);
  const std::uint64_t n_steps = 100000;
  const double edge = kXi * std::sqrt(8.0 / 3.0);
  double worst_offset = 0.0, worst_edge = 0.0, worst_velocity = 0.0;
  std::vector<Vec3> before(4);
  for (std::uint64_t k = 1; k <= n_steps; ++k) {
    const bool probe = k % 9973 == 0;  // a dozen checks spread over the run
    if (probe) before = sys.spheres.position;
    sys.step();
    if (!probe) continue;
    const Vec3 w = omega_of(sys);
    std::vector<Vec3> now = sys.spheres.position;
    sys.step();
    ++k;
    // The step before, now and after: members at X + R(q) a_k, velocities = central difference
    // of the positions (error (|w| dt)^2 / 6 ~ 1e-8 relative) = V + w x arm.
    for (std::size_t m = 0; m < 4; ++m) {
      const Vec3 fd = (sys.spheres.position[m] - before[m]) * (0.5 / sys.dt);
      const Vec3 arm = now[m] - (sys.tetrapods.position[0] - sys.tetrapods.velocity[0] * sys.dt);
      const Vec3 rigid = sys.tetrapods.velocity[0] + cross(w, arm);
      worst_velocity = std::max(worst_velocity, norm(fd - rigid) / norm(cross(w, arm)));
    }
    for (std::size_t m = 0; m < 4; ++m) {
      const Vec3 arm = sys.spheres.position[m] - sys.tetrapods.position[0];
      worst_offset = std::max(
          worst_offset, norm(arm - rotate(sys.tetrapods.orientation[0], sys.tetrapods.offsets[m])));
      for (std::size_t j = m + 1; j < 4; ++j)
        worst_edge = std::max(
            worst_edge, std::fabs(norm(sys.spheres.position[m] - sys.spheres.position[j]) - edge));
    }
  }
  // Rigid to round-off of coordinates of size ~4e-2 m (the body drifts ~4 cm): 1e-12 of xi.
  EXPECT_LT(worst_offset, 1e-12 * kXi);
  EXPECT_LT(worst_edge, 1e-12 * kXi);
  EXPECT_LT(worst_velocity, 1e-6);

  // Conservation (issue: relative drift below 1e-8 over 1e5 steps).
  const double t_end = static_cast<double>(sys.step_count) * sys.dt;
  ASSERT_GT(norm(w0) * t_end, 10.0) << "the body must turn several times";
  EXPECT_TRUE(RelativelyNear(sys.energies().kinetic(), e0, 1e-8));
  EXPECT_LT(norm(total_angular_momentum(sys) - l0), 1e-8 * norm(l0));
  // The orientation is exp(w0 t) q0 (constant w for an isotropic free body). Round-off of 1e5
  // quaternion products and normalisations: ~1e-11; 1e-9 of xi catches any O(dt) error
  // (a first-order update would be off by ~(|w| dt)^2 N ~ 1e-3 rad).
  const Quat exact = from_rotation_vector(w0 * t_end) * q0;
  for (std::size_t m = 0; m < 4; ++m)
    EXPECT_LT(norm(rotate(sys.tetrapods.orientation[0], sys.tetrapods.offsets[m]) -
                   rotate(exact, sys.tetrapods.offsets[m])),
              1e-9 * kXi);
  // The members carry the body's spin, and the body's angular momentum equals the one of its
  // four spheres summed directly: sum m arm x (w x arm) + 4 (2/5 m r^2) w.
  const Vec3 w = omega_of(sys);
  Vec3 l_members{};
  for (std::size_t m = 0; m < 4; ++m) {
    EXPECT_EQ(norm(sys.spheres.angular_velocity[m] - w), 0.0);
    const Vec3 arm = sys.spheres.position[m] - sys.tetrapods.position[0];
    const double ms = sys.spheres.mass[m];
    l_members += cross(arm, (sys.spheres.velocity[m] - sys.tetrapods.velocity[0]) * ms) +
                 w * (0.4 * ms * kR * kR);
  }
  EXPECT_LT(norm(l_members - sys.tetrapods.angular_momentum[0]),
            1e-12 * norm(sys.tetrapods.angular_momentum[0]));
}

struct Impact {
  bool separated = false;
  std::uint64_t contact_steps = 0;
  double max_overlap = 0.0;
  std::vector<int> touched;  // member spheres that ever touched the wall
  Vec3 first_contact_point;  // on the plane
  Vec3 arm_at_deepest;       // contact member centre - body centre at the deepest overlap
  double moment_integral_x = 0.0, moment_integral_y = 0.0, moment_integral_z = 0.0;
};

// Places the tetrapod with its lowest member 1% of r above the wall z = 0, and runs the impact,
// integrating (P - P0) x F_body dt by the trapezoid rule over the steps.
Impact run_impact(System& sys) {
  Impact im;
  Vec3 prev_moment{};
  bool started = false;
  for (std::uint64_t k = 0; k < 200000; ++k) {
    sys.step();
    double deepest = 0.0;
    int member = -1;
    for (int m = 0; m < 4; ++m) {
      const double dn = kR - sys.spheres.position[m].z;
      if (dn > 0.0) {
        if (std::find(im.touched.begin(), im.touched.end(), m) == im.touched.end())
          im.touched.push_back(m);
        if (dn > deepest) {
          deepest = dn;
          member = m;
        }
      }
    }
    Vec3 moment{};
    if (member >= 0) {
      const Vec3 c = sys.spheres.position[member];
      const Vec3 p{c.x, c.y, 0.0};
      if (!started) {
        im.first_contact_point = p;
        started = true;
      }
      ++im.contact_steps;
      if (deepest > im.max_overlap) {
        im.max_overlap = deepest;
        im.arm_at_deepest = c - sys.tetrapods.position[0];
      }
      moment = cross(p - im.first_contact_point, -sys.walls[0].force);
    } else if (started) {
      im.separated = true;
    }
    const Vec3 trap = (moment + prev_moment) * (0.5 * sys.dt);
    im.moment_integral_x += trap.x;
    im.moment_integral_y += trap.y;
    im.moment_integral_z += trap.z;
    prev_moment = moment;
    if (im.separated) break;
  }
  return im;
}

Json impact_scene(const ContactSpec& c, const std::string& tangential, const Vec3& v, const Vec3& w,
                  const Quat& q) {
  Json s = tetrapod_scene(c, tangential);
  s["walls"] = Json::array({wall("floor", {0, 0, 0}, {0, 0, 1})});
  const std::array<Vec3, 4> a = regular_tetrahedron(kXi);
  std::array<double, 4> z{};
  for (int m = 0; m < 4; ++m) z[m] = rotate(q, a[m]).z;
  std::sort(z.begin(), z.end());
  // One member clearly lowest, so that only it can touch during the short impact.
  EXPECT_GT(z[1] - z[0], 0.3 * kR);
  s["tetrapods"] = Json::array({tetrapod({2e-3, -1e-3, 1.01 * kR - z[0]}, q, v, w)});
  return s;
}

TEST(TetrapodRigid, FrictionlessElasticWallImpact) {
  const Quat q = normalized(Quat{0.8, 0.4, -0.2, 0.3});
  const Vec3 v0{0.05, -0.03, -0.3};
  const Vec3 w0{5.0, -3.0, 4.0};  // slow: the arm turns by < 1e-3 rad during the contact
  Json s = impact_scene({.restitution = 1.0}, "none", v0, w0, q);
  System sys = build_system(s);
  const double e0 = sys.energies().kinetic();
  const Vec3 l0 = total_angular_momentum(sys);
  const double m = sys.tetrapods.mass, inertia = sys.tetrapods.inertia;

  const Impact im = run_impact(sys);
  ASSERT_TRUE(im.separated);
  ASSERT_EQ(im.touched.size(), 1u) << "exactly one member sphere should hit";
  ASSERT_GT(im.contact_steps, 20u);
  ASSERT_GT(im.max_overlap, 1e-4 * kR);

  const Vec3 v1 = sys.tetrapods.velocity[0];
  // It bounced.
  ASSERT_GT(v1.z, 0.0);
  // Exactly conserved: the wall force has no x, y components.
  EXPECT_EQ(v1.x, v0.x);
  EXPECT_EQ(v1.y, v0.y);
  EXPECT_LT(std::fabs(total_angular_momentum(sys).z - l0.z), 1e-12 * norm(l0));
  // Elastic and frictionless: the kinetic energy comes back. Verlet's energy error is bounded
  // and O((dt / t_contact)^2) ~ 1e-3 during the contact and returns to ~1e-4 after it.
  EXPECT_TRUE(RelativelyNear(sys.energies().kinetic(), e0, 1e-3));

  // The impulse of the rigid-body collision law (arm at the deepest overlap; it turns by
  // |w| t_contact ~ 1e-3 rad, which bounds the error).
  const Vec3 n{0, 0, 1};
  const Vec3 a = im.arm_at_deepest;
  const double un = v0.z + cross(w0, a).z;
  ASSERT_LT(un, 0.0);
  const double j = -2.0 * un / (1.0 / m + norm2(cross(a, n)) / inertia);
  EXPECT_TRUE(RelativelyNear(m * (v1.z - v0.z), j, 3e-3));
  const Vec3 dl = sys.tetrapods.angular_momentum[0] - w0 * inertia;
  EXPECT_LT(norm(dl - cross(a, n) * j), 3e-3 * norm(cross(a, n) * j));
}

TEST(TetrapodRigid, FrictionalWallImpactMomentAboutTheContactPoint) {
  const Quat q = normalized(Quat{0.8, 0.4, -0.2, 0.3});
  const Vec3 v0{0.15, -0.1, -0.3};  // an oblique impact: the friction works
  const Vec3 w0{5.0, -3.0, 4.0};
  Json s = impact_scene({.restitution = 0.7, .friction = 0.5}, "history", v0, w0, q);
  System sys = build_system(s);
  const double m = sys.tetrapods.mass;
  const Vec3 l_centre0 = sys.tetrapods.angular_momentum[0];

  const Impact im = run_impact(sys);
  ASSERT_TRUE(im.separated);
  ASSERT_EQ(im.touched.size(), 1u);
  ASSERT_GT(im.contact_steps, 20u);
  const Vec3 v1 = sys.tetrapods.velocity[0];
  // Friction acted: the tangential velocity changed by a sizeable part of the normal change.
  const double dvt = std::hypot(v1.x - v0.x, v1.y - v0.y);
  ASSERT_GT(dvt, 0.05 * (v1.z - v0.z));

  // Angular momentum about the first contact point P0 (a fixed point of space).
  const Vec3 p0 = im.first_contact_point;
  auto about_p0 = [&](const Vec3& x, const Vec3& v, const Vec3& l) {
    return l + cross(x - p0, v * m);
  };
  // Before the contact the body moved freely, so its momentum about P0 is the initial one
  // carried along; the initial position is that of the scene.
  const Vec3 x0 = Vec3{s["tetrapods"][0]["position"][0], s["tetrapods"][0]["position"][1],
                       s["tetrapods"][0]["position"][2]};
  const Vec3 lp_before = about_p0(x0, v0, l_centre0);
  const Vec3 lp_after = about_p0(sys.tetrapods.position[0], v1, sys.tetrapods.angular_momentum[0]);
  const Vec3 moment{im.moment_integral_x, im.moment_integral_y, im.moment_integral_z};
  // Judged against the change about the centre of mass (~|a| J), which is what a force applied
  // at a wrong point (the member centre instead of the contact point) or with a wrong lever
  // sign would add to the balance. 1e-3: trapezoid rule over > 20 steps of a smooth integrand.
  const double scale = norm(sys.tetrapods.angular_momentum[0] - l_centre0);
  ASSERT_GT(scale, 0.0);
  EXPECT_LT(norm(lp_after - lp_before - moment), 1e-3 * scale);
  // And it is the small remainder: the momentum about P0 is conserved up to the moment of the
  // force about P0 as the contact point slides (measured: 6.5% of the change about the centre).
  EXPECT_LT(norm(lp_after - lp_before), 0.2 * scale);
}

}  // namespace
}  // namespace tetragel::test
