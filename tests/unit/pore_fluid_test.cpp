// The Biot pore fluid (solver/contact/laws.h, solver/engine/pore_fluid.cpp, docs/mechanisms.md §2).
// The laws: the pressure's zero at the reference, the energy's derivative p / phi^2, the Laplacian
// factor's sign and support. Through a System, on a ball of spheres on a cubic lattice so heavy
// that the pressure cannot move them in the test's time (a rigid skeleton, storage 1 / M): an
// excess fluid content drains through the ball's surface with the half-time of a sphere's
// diffusion, c t / a^2 = 0.0305 (Crank), c = k M / mu; the time scales as 1 / k exactly and as
// the square of the ball's radius; the fluid is conserved (what the interior loses is what left
// through the surface); the pressure forces are central (no net force or torque); compaction
// raises the pressure and dilation gives suction. The bead run's refusals of a bad configuration.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>

#include "solver/contact/laws.h"
#include "solver/protocol/bead_run.h"
#include "tests/support/scene.h"

namespace tetragel {
namespace {

using test::Json;

constexpr double kR = 5e-5;          // sphere radius [m]
constexpr double kSpacing = 1.1e-4;  // lattice spacing [m]: no two spheres touch
constexpr double kMu = 1e-3, kM = 1e6;

TEST(PoreFluid, LawsAtTheirClosedForms) {
  const contact::BiotParams p{1e-12, kMu, kM, 1.5};
  EXPECT_EQ(contact::biot_pressure(p, 0.6, 0.6, 0.0), 0.0);
  EXPECT_NEAR(contact::biot_pressure(p, 0.66, 0.6, 0.0), 0.1 * kM, 1e-6);
  EXPECT_NEAR(contact::biot_pressure(p, 0.6, 0.6, -0.02), -0.02 * kM, 1e-6);  // suction
  // de/dphi = p / phi^2 at fixed zeta (central difference).
  for (double zeta : {-0.03, 0.0, 0.05})
    for (double phi : {0.5, 0.6, 0.7}) {
      const double h = 1e-6;
      const double de = (contact::biot_energy_density(p, phi + h, 0.6, zeta) -
                         contact::biot_energy_density(p, phi - h, 0.6, zeta)) /
                        (2.0 * h);
      const double expected = contact::biot_pressure(p, phi, 0.6, zeta) / (phi * phi);
      EXPECT_NEAR(de, expected, 1e-6 * kM) << "phi " << phi << " zeta " << zeta;
    }
  EXPECT_EQ(contact::biot_energy_density(p, 0.6, 0.6, 0.0), 0.0);
  const double support = 3.0 * kR;
  EXPECT_EQ(contact::biot_laplacian_factor(support, support), 0.0);
  EXPECT_EQ(contact::biot_laplacian_factor(1.2 * support, support), 0.0);
  for (double r = 0.05 * support; r < support; r += 0.1 * support)
    EXPECT_LT(contact::biot_laplacian_factor(r, support), 0.0);
}

// A ball of free spheres on a cubic lattice, radius `cells` spacings, of density `density`, no
// contacts (spacing > diameter), no walls.
System lattice_ball(int cells, double density, double dt) {
  using namespace test;
  Json s = scene(Json::array({species("gel", 1e7, 0.3, density)}),
                 {{"tangential", "history"}, {"rolling", "none"}}, dt, 0);
  s["pairs"] = Json::array({pair("gel", "gel", {.restitution = 0.5, .friction = 0.5})});
  for (int i = -cells; i <= cells; ++i)
    for (int j = -cells; j <= cells; ++j)
      for (int k = -cells; k <= cells; ++k)
        if (i * i + j * j + k * k <= cells * cells)
          s["spheres"].push_back(sphere("gel", kR, Vec3{1.0 * i, 1.0 * j, 1.0 * k} * kSpacing));
  return build_system(s);
}

// The ball with the Biot pore fluid on, its reference recorded (one force evaluation).
System fluid_ball(int cells, double density, double dt, double permeability, double fp) {
  System sys = lattice_ball(cells, density, dt);
  PoreFluidSettings set;
  set.params = {permeability, kMu, kM, fp};
  sys.enable_pore_fluid(set);
  sys.refresh_neighbors();
  sys.compute_forces();
  return sys;
}

struct Drain {
  double half_time = 0.0;        // time to half the initial mean excess pressure [s]
  double interior_radius = 0.0;  // the outermost undrained row's distance from the centre [m]
  double fluid_error = 0.0;      // |interior fluid + drained - initial| / initial
  std::size_t rows = 0, drained = 0;
};

// Fills every row with the fluid content zeta0 and lets it drain: the excess pressure's
// mixture-volume mean over the undrained rows, to its half.
Drain drain_ball(int cells, double permeability, double dt, double fp = 2.5) {
  System sys = fluid_ball(cells, 1e15, dt, permeability, fp);
  const std::size_t n = sys.spheres.size();
  const double zeta0 = 1e-3;
  sys.pore_fluid_content.assign(n, zeta0);
  sys.compute_forces();  // the surface rows drain at once
  const std::vector<double>& phi0 = sys.pore_fluid_reference;
  const double volume = 4.0 / 3.0 * std::numbers::pi * kR * kR * kR;
  auto interior = [&](double& fluid, double& mean_p) {
    const std::vector<double>& p = sys.pore_fluid_pressure();
    fluid = 0.0;
    double omega_sum = 0.0, p_sum = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      if (p[i] == 0.0) continue;  // a drained row (an undrained one keeps p > 0 here)
      const double omega = volume / phi0[i];
      fluid += omega * sys.pore_fluid_content[i];
      omega_sum += omega;
      p_sum += omega * p[i];
    }
    mean_p = p_sum / omega_sum;
  };
  Drain d;
  d.rows = n;
  d.drained = sys.pore_fluid_stats().drained_rows;
  double total0 = 0.0;
  for (std::size_t i = 0; i < n; ++i) total0 += volume / phi0[i] * zeta0;
  double fluid = 0.0, p0 = 0.0;
  interior(fluid, p0);
  {
    Vec3 c{};
    for (const Vec3& x : sys.spheres.position) c += x;
    c = c * (1.0 / static_cast<double>(n));
    const std::vector<double>& p = sys.pore_fluid_pressure();
    for (std::size_t i = 0; i < n; ++i)
      if (p[i] != 0.0)
        d.interior_radius = std::max(d.interior_radius, norm(sys.spheres.position[i] - c));
  }
  double previous_t = 0.0, previous_p = p0;
  for (int step = 0; step < 200000; ++step) {
    sys.step();
    double mean_p = 0.0;
    interior(fluid, mean_p);
    const PoreFluidStats st = sys.pore_fluid_stats();
    d.fluid_error = std::max(d.fluid_error, std::fabs(fluid + st.drained_volume - total0) / total0);
    if (mean_p <= 0.5 * p0) {  // interpolated between the two samples
      d.half_time =
          previous_t + (sys.time - previous_t) * (previous_p - 0.5 * p0) / (previous_p - mean_p);
      break;
    }
    previous_t = sys.time;
    previous_p = mean_p;
  }
  return d;
}

// The mean excess of a sphere draining at its surface falls to half at c t / a^2 = 0.0305.
double crank_half_time(double radius, double permeability) {
  return bead_run::kSphereConsolidationHalfTime * radius * radius * kMu / (permeability * kM);
}

TEST(PoreFluid, ABallDrainsAsASphereDiffuses) {
  const double k = 1e-12, dt = 2e-8;
  // Three balls, 6, 9 and 12 spacings: the half-time against the outermost undrained row's
  // distance a_i. The discrete drained surface lies a fixed distance delta beyond a_i (the
  // kernel reaches into the drained layer), so sqrt(t) is linear in a_i with Crank's slope
  // sqrt(0.0305 mu / (k M)) when the Laplacian is right.
  std::vector<Drain> balls;
  for (int cells : {6, 9, 12}) {
    balls.push_back(drain_ball(cells, k, dt));
    const Drain& b = balls.back();
    ASSERT_GT(b.half_time, 0.0) << "did not drain";
    EXPECT_GT(b.drained, b.rows / 8);  // the outer layer, not the interior
    EXPECT_LT(b.drained, b.rows / 2);
    EXPECT_LT(b.fluid_error, 1e-9);  // pairwise fluxes: conserved to round-off
  }
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (const Drain& b : balls) {
    const double x = b.interior_radius, y = std::sqrt(b.half_time);
    sx += x;
    sy += y;
    sxx += x * x;
    sxy += x * y;
  }
  const double slope = (3.0 * sxy - sx * sy) / (3.0 * sxx - sx * sx);
  const double delta = (sy - slope * sx) / 3.0 / slope;
  const double crank_slope = std::sqrt(crank_half_time(1.0, k));
  std::printf("sqrt(t_half) slope / Crank's %.4f, delta %.2f spacings\n", slope / crank_slope,
              delta / kSpacing);
  // The kernel's Laplacian is 0.94 of the exact one (LaplacianOfAQuadraticField): 3 % on the
  // slope; the fit of three points adds a few more.
  EXPECT_NEAR(slope / crank_slope, 1.0, 0.08) << "slope " << slope << " Crank " << crank_slope;
  EXPECT_GT(delta, 0.5 * kSpacing);
  EXPECT_LT(delta, 2.5 * kSpacing);
  for (const Drain& b : balls)  // each point on the line within 3 %
    EXPECT_NEAR(std::sqrt(b.half_time) / (slope * (b.interior_radius + delta)), 1.0, 0.03);

  // Darcy: the time is 1 / k (a linear system on a skeleton that does not move).
  const Drain slow = drain_ball(6, k / 3.0, 3.0 * dt);
  EXPECT_NEAR(slow.half_time / balls[0].half_time, 3.0, 0.03);
  std::printf("t_half(k / 3) / t_half(k) %.4f\n", slow.half_time / balls[0].half_time);
}

TEST(PoreFluid, ForcesAreCentralAndPressureFollowsCompaction) {
  System sys = fluid_ball(4, 1000.0, 1e-8, 1e-14, 1.5);
  const std::size_t n = sys.spheres.size();
  // A non-uniform fluid content: the pressure forces still sum to zero, with zero torque.
  for (std::size_t i = 0; i < n; ++i)
    sys.pore_fluid_content[i] = 1e-3 * std::sin(3e4 * sys.spheres.position[i].x + 1.0);
  sys.compute_forces();
  Vec3 f{}, t{};
  double scale = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    f += sys.spheres.force[i];
    t += cross(sys.spheres.position[i], sys.spheres.force[i]);
    scale += norm(sys.spheres.force[i]);
  }
  ASSERT_GT(scale, 0.0);
  EXPECT_LT(norm(f), 1e-12 * scale);
  EXPECT_LT(norm(t), 1e-12 * scale * kSpacing * 4);

  // Compaction (the lattice scaled by 0.97 about its centre) raises the pressure; dilation (1.03)
  // gives suction: the mixture-volume mean over all rows (the drained ones at 0). Measured 0.0141
  // and -0.0115 of M, below the volumetric strains 0.097 and -0.085: at this range factor (1.5)
  // each row's own kernel term, which the spacing does not change, is about three quarters of its
  // phi, and the surface layer is drained.
  std::vector<Vec3> x0 = sys.spheres.position;
  for (double scale_factor : {0.97, 1.03}) {
    std::fill(sys.pore_fluid_content.begin(), sys.pore_fluid_content.end(), 0.0);
    for (std::size_t i = 0; i < n; ++i) sys.spheres.position[i] = x0[i] * scale_factor;
    sys.refresh_neighbors();
    sys.compute_forces();
    const PoreFluidStats st = sys.pore_fluid_stats();
    std::printf("scaled by %.2f: mean p / M %.5f\n", scale_factor, st.mean_pressure / kM);
    if (scale_factor < 1.0) {
      EXPECT_GT(st.mean_pressure, 0.01 * kM);
      EXPECT_LT(st.mean_pressure, 0.097 * kM);
    } else {
      EXPECT_LT(st.mean_pressure, -0.008 * kM);
      EXPECT_GT(st.mean_pressure, -0.085 * kM);
    }
  }
}

TEST(PoreFluid, RefusesAnUnstableDiffusionNumber) {
  // k M / mu large against h^2 / dt: the explicit update would oscillate; the health check says
  // which parameters to lower.
  System sys = fluid_ball(3, 1000.0, 1e-6, 1e-9, 1.5);
  EXPECT_GT(sys.pore_fluid_stats().diffusion_number, System::kPoreFluidMaxDiffusionNumber);
  try {
    sys.check_health();
    FAIL() << "an unstable diffusion number was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("lower the permeability"), std::string::npos) << e.what();
  }
  EXPECT_THROW(sys.enable_pore_fluid({{0.0, kMu, kM, 1.5}, 2.0}), std::invalid_argument);
  EXPECT_THROW(sys.enable_pore_fluid({{1e-12, kMu, kM, 0.5}, 2.0}), std::invalid_argument);
  EXPECT_THROW(sys.enable_pore_fluid({{1e-12, kMu, kM, 1.5}, 0.0}), std::invalid_argument);
}

TEST(PoreFluid, BeadRunRefusesAnIncompleteConfiguration) {
  Json run = {{"preset", "small"},
              {"diameter_ratio", 0.6},  // the default 0.5 has no feasible packing at lambda = 2
              {"protocol", {{"kind", "relaxation"}, {"rate_mm_s", 60.0}}},
              {"mechanisms", {{"drainage", {{"model", "biot"}, {"permeability_m2", 1e-14}}}}}};
  try {
    bead_run::parse_run(run, "RUN.json");
    FAIL() << "a Biot pore fluid without its modulus was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/mechanisms/drainage/bulk_modulus_pa"), std::string::npos)
        << e.what();
  }
  run["mechanisms"]["drainage"]["bulk_modulus_pa"] = 1e7;
  run["mechanisms"]["drainage"]["range_factor"] = 2.0;
  try {
    bead_run::parse_run(run, "RUN.json");
    FAIL() << "the drag's range factor was accepted for the Biot pore fluid";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/mechanisms/drainage/range_factor"), std::string::npos)
        << e.what();
  }
  run["mechanisms"]["drainage"].erase("range_factor");
  run["mechanisms"]["drainage"]["model"] = "percolation";
  EXPECT_THROW(bead_run::parse_run(run, "RUN.json"), InputError);  // the schema's enum
  run["mechanisms"]["drainage"]["model"] = "biot";
  const bead_run::RunSpec spec = bead_run::parse_run(run, "RUN.json");
  EXPECT_EQ(spec.mechanisms.drainage_model, "biot");
  EXPECT_EQ(spec.resolved["mechanisms"]["drainage"]["model"], "biot");
  EXPECT_FALSE(spec.resolved["mechanisms"]["drainage"].contains("range_factor"));
}

// The SPH Laplacian of zeta = s |x|^2 (p = M zeta on the reference lattice), 6 M s exactly, read
// from one step's change of the content on the ball's inner rows (their kernels are whole).
TEST(PoreFluid, LaplacianOfAQuadraticField) {
  for (double fp : {1.5, 2.0, 2.5, 3.0}) {
    System sys = fluid_ball(8, 1e15, 1e-9, 1e-12, fp);
    const std::size_t n = sys.spheres.size();
    const double s = 1e-3 / (kSpacing * kSpacing);  // zeta = s |x|^2: laplacian 6 s
    for (std::size_t i = 0; i < n; ++i)
      sys.pore_fluid_content[i] = s * norm2(sys.spheres.position[i]);
    sys.compute_forces();
    std::vector<double> z0 = sys.pore_fluid_content;
    sys.step();
    double sum = 0.0;
    int cnt = 0;
    for (std::size_t i = 0; i < n; ++i)
      if (norm(sys.spheres.position[i]) < 3.5 * kSpacing) {
        sum += (sys.pore_fluid_content[i] - z0[i]) / sys.dt / (1e-12 / kMu * kM * 6 * s);
        ++cnt;
      }
    const double ratio = sum / cnt;
    std::printf("range factor %.1f: Laplacian / exact %.4f\n", fp, ratio);
    if (fp == 1.5) {
      EXPECT_LT(ratio, 0.5);  // the pore pressure's narrow kernel: too few neighbours
    }
    if (fp >= 2.5) {  // measured 0.9426 and 0.9436: 6 % short of exact on this lattice
      EXPECT_NEAR(ratio, 0.943, 0.01) << "range factor " << fp;
    }
  }
}

}  // namespace
}  // namespace tetragel
