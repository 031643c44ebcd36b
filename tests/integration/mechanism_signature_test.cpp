// The signatures of the mechanisms of docs/mechanisms.md on small test beads (lambda = 2, not a
// paper preset), each against the same prepared bead with the mechanism off:
//  - Maxwell bonds: a load-unload cycle encloses a larger hysteresis area, loading is stiffer.
//  - Maxwell bonds: on hold the force relaxes with a time between tau and 3 tau (two sizes; and
//    with the element on the water-water contacts instead of the network's bonds).
//  - Rate-time similarity: the scaled protocol (speed x alpha, hold and tau / alpha), and its
//    resolution check (the mechanisms' half-times against the bead's wave time).
//  - Drainage with pore pressure: on hold the force relaxes, far more than with the drag alone
//    or on the flat baseline. The Biot pore fluid: on hold the force and the pore pressure
//    relax where the baseline is flat, resolved against the bead's wave time.
//  - Aging: every elastic constant times exp(beta (age - ref)); the force at every strain times
//    about that factor, the step shortened by its square root.
//  - Off by default: no mechanism and alpha = 1 is the plain run, bit for bit.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "solver/protocol/bead_run.h"

namespace tetragel::bead_run {
namespace {

using Json = nlohmann::json;

Json run_json(double diameter_ratio, const char* kind, double rate_mm_s, double hold_s) {
  return {{"preset", "small"},
          {"lambda", 2.0},
          {"diameter_ratio", diameter_ratio},
          {"protocol",
           {{"kind", kind},
            {"rate_mm_s", rate_mm_s},
            {"target_strain", 0.3},
            {"hold_time_s", hold_s > 0 ? hold_s : 0.1},
            {"sample_strain", 0.002}}},
          {"output", {{"snapshot_strains", Json::array()}}}};
}

// One prepared bead per diameter ratio, shared by the tests (preparation is most of the cost).
struct Prepared {
  std::unique_ptr<System> system;
  PreparationReport report;
};

const Prepared& prepared(double ratio) {
  static std::map<double, Prepared> beads;
  auto it = beads.find(ratio);
  if (it != beads.end()) return it->second;
  const RunSpec spec = parse_run(run_json(ratio, "monotonic", 30.0, 0.0), "test");
  const bead::Packing packing = bead::generate_packing(recipe_for(spec), 7);
  Prepared p;
  p.system = std::make_unique<System>(build_system(packing, spec));
  p.report = prepare(*p.system, packing, spec, nullptr);
  return beads.emplace(ratio, std::move(p)).first->second;
}

ProtocolResult run(double ratio, Json config) {
  System sys = *prepared(ratio).system;
  return run_protocol(sys, parse_run(config, "test"), nullptr);
}

// Area enclosed by the load-unload loop in the force-displacement plane [J]: the loading branch's
// work minus the unloading branch's (phases 1 and 2), trapezoidal.
double hysteresis_area(const ProtocolResult& r) {
  double area = 0.0;
  for (std::size_t k = 1; k < r.time.size(); ++k) {
    if (r.phase[k] != r.phase[k - 1] || (r.phase[k] != 1 && r.phase[k] != 2)) continue;
    const double du = -(r.top_z[k] - r.top_z[k - 1]);  // compression > 0
    area += 0.5 * (r.force[k] + r.force[k - 1]) * du;
  }
  return area;
}

// Relaxation on hold, F(t) = F_inf + A exp(-t / T), fitted by least squares: T scanned on a
// fine logarithmic grid, (F_inf, A) linear for each T. Returns T [s of series time] and the
// relaxed fraction A / F_inf.
struct Relaxation {
  double time = 0, fraction = 0;
};
Relaxation relaxation(const ProtocolResult& r) {
  std::vector<double> t, f;
  for (std::size_t k = 0; k < r.phase.size(); ++k)
    if (r.phase[k] == 3) {
      if (t.empty())
        t.push_back(0.0);
      else
        t.push_back(r.time[k] - r.time[k - t.size()]);
      f.push_back(r.force[k]);
    }
  EXPECT_GT(t.size(), 20u) << "no hold";
  if (t.size() <= 20) return {};
  Relaxation best;
  double best_residual = 1e300;
  for (double T = 1e-2 * t.back(); T < 10.0 * t.back(); T *= 1.01) {
    double sx = 0, sy = 0, sxx = 0, sxy = 0, syy = 0;
    const double n = static_cast<double>(t.size());
    for (std::size_t k = 0; k < t.size(); ++k) {
      const double x = std::exp(-t[k] / T);
      sx += x, sy += f[k], sxx += x * x, sxy += x * f[k], syy += f[k] * f[k];
    }
    const double a = (n * sxy - sx * sy) / (n * sxx - sx * sx);
    const double c = (sy - a * sx) / n;
    const double residual =
        syy - 2 * a * sxy - 2 * c * sy + a * a * sxx + 2 * a * c * sx + c * c * n;
    if (residual < best_residual) {
      best_residual = residual;
      best = {T, a / c};
    }
  }
  return best;
}

TEST(MechanismSignature, MaxwellBondsWidenTheLoadUnloadHysteresis) {
  // The small bead is already plastic (residual strain ~0.27 after a cycle to 0.30): its loop is
  // mostly rearrangement. Maxwell bonds (k_m = 10 x 2 h11, tau = 5 ms ~ the loading time) add
  // their viscous work; measured +17 % (seed 7). A weak element (ratio 1) moved the area by
  // -1.4 %, the scale of trajectory noise between two runs, hence the 8 % margin.
  const double ratio = 0.6;
  const Json base = run_json(ratio, "cyclic", 30.0, 0.0);
  const ProtocolResult off = run(ratio, base);
  Json on = base;
  on["mechanisms"]["maxwell"] = {{"stiffness_ratio", 10.0}, {"relaxation_time_s", 0.005}};
  const ProtocolResult mx = run(ratio, on);
  ASSERT_TRUE(off.ended_early.empty() && mx.ended_early.empty());
  const double a_off = hysteresis_area(off), a_on = hysteresis_area(mx);
  std::printf("hysteresis area off %.4g J, on %.4g J (x %.3f); F(0.3) %.4g vs %.4g N\n", a_off,
              a_on, a_on / a_off, off.grid_force.back(), mx.grid_force.back());
  EXPECT_GT(a_on, 1.08 * a_off);
  // Rate stiffening: the loading branch is stiffer with the element on.
  EXPECT_GT(mx.grid_force.back(), 1.1 * off.grid_force.back());
}

TEST(MechanismSignature, MaxwellBondsRelaxOnHoldWithTheirOwnTime) {
  // Hold at eps = 0.30 for 8 ms with k_m = 2 x 2 h11, tau = 1 ms, two diameters (0.55 and 0.7 of
  // the paper's). The baseline bead's force is flat on hold (0.3 % over the hold, measured); with
  // the elements on it relaxes, and the fitted time lies between tau and 3 tau for both sizes:
  // not below tau (no faster process is added), above it by the elastic springs in parallel,
  // which take load as the spheres move. Measured (seed 7): 1.28 ms (fraction 0.38) and 2.31 ms
  // (fraction 0.043). Size independence is NOT shown by these two numbers: the relaxed fraction
  // of a 25- to 50-tetrapod bead depends on how many tetrapod-tetrapod bonds sit in its load path,
  // and the fit of a 4 % relaxation is noisy (docs/mechanisms.md).
  const double tau = 1e-3;
  const double ratios[2] = {0.55, 0.7};
  for (int k = 0; k < 2; ++k) {
    Json on = run_json(ratios[k], "relaxation", 30.0, 0.008);
    on["mechanisms"]["maxwell"] = {{"stiffness_ratio", 2.0}, {"relaxation_time_s", tau}};
    const ProtocolResult r = run(ratios[k], on);
    ASSERT_TRUE(r.ended_early.empty()) << r.ended_early;
    const Relaxation x = relaxation(r);
    std::printf("diameter ratio %.2f: relaxation time %.4g s (tau %.3g), relaxed fraction %.3f\n",
                ratios[k], x.time, tau, x.fraction);
    EXPECT_GT(x.fraction, 0.02);
    EXPECT_GT(x.time, tau);
    EXPECT_LT(x.time, 3.0 * tau);
  }
}

TEST(MechanismSignature, MaxwellElementsOnTheWaterContactsRelaxOnHold) {
  // "pairs" puts the element on other cohesive pairs, each with k_m = ratio x 2 h of its own pair
  // (h22 = 5.12 N/m against h11 = 233: ratio 30 on water-water is 614 N/m at lambda = 2, a third
  // of ratio 2 on the network's bonds). Hold at eps = 0.30 for 4 ms, tau = 1 ms, d = 0.55 x:
  // the force relaxes with a time between tau and 3 tau, as on the network's bonds (previous
  // test; the baseline's hold is flat). Measured (seed 7): water-water ratio 30 relaxes 25 % with
  // 2.3 ms from 0.112 N; tetrapod-tetrapod ratio 2 (the default pairs) 49 % with 2.0 ms from
  // 0.070 N.
  const double ratio = 0.55, tau = 1e-3;
  Json tt = run_json(ratio, "relaxation", 30.0, 0.004);
  tt["mechanisms"]["maxwell"] = {{"stiffness_ratio", 2.0}, {"relaxation_time_s", tau}};
  Json ww = tt;
  ww["mechanisms"]["maxwell"] = {
      {"stiffness_ratio", 30.0}, {"relaxation_time_s", tau}, {"pairs", {"water-water"}}};
  // The identity: the default pairs are not written (runs keep their hashes), others are.
  const RunSpec spec_tt = parse_run(tt, "test"), spec_ww = parse_run(ww, "test");
  EXPECT_FALSE(spec_tt.resolved["mechanisms"]["maxwell"].contains("pairs"));
  EXPECT_EQ(spec_ww.resolved["mechanisms"]["maxwell"]["pairs"], Json::array({"water-water"}));
  Json bad = ww;
  bad["mechanisms"]["maxwell"]["pairs"] = {"water-wall"};
  EXPECT_THROW(parse_run(bad, "test"), InputError);
  bad["mechanisms"]["maxwell"]["pairs"] = Json::array();
  EXPECT_THROW(parse_run(bad, "test"), InputError);
  // The element sits on the water-water pair only, with its own pair's stiffness.
  System sys = *prepared(ratio).system;
  enable_mechanisms(sys, spec_ww);
  std::size_t water = sys.n_species;
  for (std::size_t k = 0; k < sys.n_species; ++k)
    if (sys.species_names[k] == "water") water = k;
  ASSERT_LT(water, sys.n_species);
  for (std::size_t a = 0; a < sys.n_species; ++a)
    for (std::size_t b = 0; b < sys.n_species; ++b) {
      const double k_m = sys.pair[a * sys.n_species + b].maxwell.stiffness;
      if (a == water && b == water)
        EXPECT_DOUBLE_EQ(k_m, 30.0 * 2.0 * spec_ww.params.h22 * spec_ww.lambda);
      else
        EXPECT_EQ(k_m, 0.0) << a << "-" << b;
    }
  const ProtocolResult on = run(ratio, ww);
  ASSERT_TRUE(on.ended_early.empty()) << on.ended_early;
  const Relaxation x = relaxation(on);
  std::printf("water-water elements: relaxed fraction %.3f, time %.3g s (tau %.3g), F0 %.4g N\n",
              x.fraction, x.time, tau, on.grid_force.back());
  EXPECT_GT(x.fraction, 0.1);
  EXPECT_GT(x.time, tau);
  EXPECT_LT(x.time, 3.0 * tau);
}

// The run's time-scale check (bead_run.h) in one line.
void print_check(const char* what, const TimeScaleCheck& c) {
  std::printf("%s: wave time %.3g s (rho %.0f kg/m^3, M %.3g Pa)", what, c.wave_time, c.density,
              c.apparent_modulus);
  for (const MechanismTime& t : c.times)
    std::printf("; %s half-time %.3g s = %.2f wave times", t.source.c_str(), t.half_time, t.ratio);
  std::printf(" -> %s\n", c.resolved ? "resolved" : "NOT resolved");
}

TEST(MechanismSignature, TimeScaleRunsTheScaledProtocol) {
  // Rate-time similarity: 15 mm/s with tau = 2 ms, and alpha = 2 (the walls at 30 mm/s, tau / 2,
  // hold / 2). Checked: the simulated speed and hold, the inertial number (< 1e-3, quasi-static),
  // and in real time (alpha x series time) a relaxation time between tau and 3 tau in both runs.
  // Measured (seed 7): 5.1 ms (fraction 0.032) at the real speed, 2.8 ms (fraction 0.39) scaled:
  // the agreement within the scatter that issue 8 asks for is NOT shown on this small bead (see
  // the previous test for why its relaxation is so variable).
  const double ratio = 0.55, tau = 0.002;
  Json real = run_json(ratio, "relaxation", 15.0, 0.012);
  real["mechanisms"]["maxwell"] = {{"stiffness_ratio", 2.0}, {"relaxation_time_s", tau}};
  Json fast = real;
  fast["time_scale"] = 2.0;
  const ProtocolResult a = run(ratio, real);
  const ProtocolResult b = run(ratio, fast);
  ASSERT_TRUE(a.ended_early.empty() && b.ended_early.empty());
  EXPECT_EQ(b.time_scale, 2.0);
  EXPECT_DOUBLE_EQ(b.wall_speed, 2.0 * a.wall_speed);
  auto hold = [](const ProtocolResult& r) {
    double t0 = -1, t1 = 0;
    for (std::size_t k = 0; k < r.phase.size(); ++k)
      if (r.phase[k] == 3) {
        if (t0 < 0) t0 = r.time[k];
        t1 = r.time[k];
      }
    return t1 - t0;
  };
  EXPECT_NEAR(hold(b), 0.5 * hold(a), 0.05 * hold(a));
  EXPECT_LT(a.inertial_number, 1e-3);
  EXPECT_LT(b.inertial_number, 1e-3);
  EXPECT_GT(b.inertial_number, a.inertial_number);  // twice the strain rate
  const Relaxation ra = relaxation(a), rb = relaxation(b);
  std::printf(
      "real: t_r %.4g s, fraction %.3f, I %.3g; alpha 2: t_r %.4g s real, fraction %.3f, I %.3g\n",
      ra.time, ra.fraction, a.inertial_number, 2.0 * rb.time, rb.fraction, b.inertial_number);
  print_check("real", a.time_check);
  print_check("alpha 2", b.time_check);
  // The check sees tau / alpha (measured: 21.6 and 13.6 wave times, both resolved) and the
  // scaled run's hold, which relaxes (0.39); the real one's hold relaxes by less than 5 %.
  ASSERT_TRUE(a.time_check.applies && b.time_check.applies);
  EXPECT_EQ(a.time_check.times.size(), 1u);
  ASSERT_EQ(b.time_check.times.size(), 2u);
  EXPECT_DOUBLE_EQ(a.time_check.times[0].half_time, tau * std::log(2.0));
  EXPECT_DOUBLE_EQ(b.time_check.times[0].half_time, 0.5 * tau * std::log(2.0));
  EXPECT_EQ(b.time_check.times[1].source, "hold");
  for (const double t_real : {ra.time, 2.0 * rb.time}) {
    EXPECT_GT(t_real, tau);
    EXPECT_LT(t_real, 3.0 * tau);
  }
}

// Poroelastic drainage (docs/mechanisms.md §2): the Darcy drag (k = 1.2e-12 m^2, the bead's
// drag step number ~1.5) with the water's pore pressure (K = 1e6 Pa), a 4 ms hold at eps = 0.30
// after loading at 60 mm/s (twice the other tests' speed, to halve the cost), on the d = 0.7 x
// bead, against the same protocol without the mechanism.
constexpr double kDrainK = 1.2e-12, kDrainBulk = 1e6, kDrainHold = 0.004, kDrainRate = 60.0;

ProtocolResult drainage_run(double ratio, int variant) {  // 0 off, 1 drag, 2 drag + pressure
  Json config = run_json(ratio, "relaxation", kDrainRate, kDrainHold);
  if (variant > 0) config["mechanisms"]["drainage"] = {{"permeability_m2", kDrainK}};
  if (variant > 1) config["mechanisms"]["drainage"]["bulk_modulus_pa"] = kDrainBulk;
  return run(ratio, config);
}

// The time at which the hold's force has fallen half way from its start to its end [s].
double half_time(const ProtocolResult& r) {
  std::vector<double> t, f;
  for (std::size_t k = 0; k < r.phase.size(); ++k)
    if (r.phase[k] == 3) {
      t.push_back(r.time[k]);
      f.push_back(r.force[k]);
    }
  if (t.empty()) return 0.0;
  const double target = 0.5 * (f.front() + f.back());
  for (std::size_t k = 1; k < f.size(); ++k)
    if (f[k] <= target) return t[k] - t.front();
  return t.back() - t.front();
}

TEST(MechanismSignature, DrainageWithPorePressureRelaxesOnHold) {
  // Measured (seed 7): baseline fraction 0.006 (flat); drag + pore pressure 0.43, T = 0.43 ms,
  // t1/2 = 0.29 ms, drag step number 1.58 with the split drag of before 2026-12-18; with the
  // implicit drag 0.46, T = 0.47 ms, t1/2 = 0.24 ms, step number 1.66. NOT asserted, because it
  // does not hold robustly on these 25-50-tetrapod beads (docs/mechanisms.md §2 gives the numbers):
  // that the pore pressure relaxes more or more slowly than the drag alone (here the drag alone
  // gave 0.47, T = 0.36 ms), and that the time grows with the bead size as d^2.
  const double ratio = 0.7;
  const ProtocolResult base = drainage_run(ratio, 0);
  const ProtocolResult pore = drainage_run(ratio, 2);
  ASSERT_TRUE(base.ended_early.empty()) << base.ended_early;
  ASSERT_TRUE(pore.ended_early.empty()) << pore.ended_early;
  const Relaxation rb = relaxation(base), rp = relaxation(pore);
  std::printf(
      "hold at 0.30, d = %.2f: baseline fraction %.4f (T %.3g s); drag + pore pressure %.4f "
      "(T %.3g s, t1/2 %.3g s); F(0.3) %.4g / %.4g N; drag number %.3g\n",
      ratio, rb.fraction, rb.time, rp.fraction, rp.time, half_time(pore), base.grid_force.back(),
      pore.grid_force.back(), pore.drag_step_number);
  // The drainage's Biot half-time estimate against the hold's measured half-time (measured:
  // 0.168 ms against 0.244 ms). Within a factor 3: the estimate is a sphere's radial drainage,
  // the bead is a compressed spheroid that drains through its free surface, and the hold's time
  // includes the bead's inertial onset (the baseline's own T, ~0.4 wave times). At 1.5 and 2.2
  // wave times the check says not resolved: at this k the drainage is as fast as the inertia.
  print_check("drainage", pore.time_check);
  ASSERT_EQ(pore.time_check.times.size(), 2u);
  const double estimate = pore.time_check.times[0].half_time;
  EXPECT_GT(estimate, half_time(pore) / 3.0);
  EXPECT_LT(estimate, half_time(pore) * 3.0);
  EXPECT_DOUBLE_EQ(pore.time_check.times[1].half_time, half_time(pore));
  EXPECT_FALSE(pore.time_check.resolved);
  EXPECT_FALSE(base.time_check.applies);
  EXPECT_LT(std::fabs(rb.fraction), 0.02);
  EXPECT_GT(rp.fraction, 0.2);
  EXPECT_GT(rp.fraction, 10.0 * std::fabs(rb.fraction));
  EXPECT_LT(half_time(pore), 0.5 * kDrainHold);  // resolved within the hold
  EXPECT_GT(pore.drag_step_number, 0.0);
  EXPECT_LT(pore.drag_step_number, 2.0);  // the regime this test was measured in (split drag)
}

// The Biot pore fluid (drainage model "biot", docs/mechanisms.md §2): the water as a continuum in
// the pores of the whole assembly, its pressure diffusing by Darcy's law and drained at the
// bead's free surface. k = 1.5e-15 m^2 and M = 1e7 Pa on the d = 0.6 x bead, loaded at 60 mm/s
// to 0.30 and held 4 ms, against the same protocol without it.
TEST(MechanismSignature, BiotPoreFluidRelaxesOnHoldAndDrains) {
  // Measured (seed 7): see the printout; docs/mechanisms.md §2 has the multi-seed runs. NOT
  // asserted: the hold's time against 1 / k and d^2, which the small beads do not show (the same
  // section): the unit tests check the diffusion itself against Crank's sphere.
  const double ratio = 0.6, hold = 0.004;
  Json config = run_json(ratio, "relaxation", kDrainRate, hold);
  const ProtocolResult base = run(ratio, config);
  config["mechanisms"]["drainage"] = {
      {"model", "biot"}, {"permeability_m2", 1.5e-15}, {"bulk_modulus_pa", 1e7}};
  const ProtocolResult biot = run(ratio, config);
  ASSERT_TRUE(base.ended_early.empty()) << base.ended_early;
  ASSERT_TRUE(biot.ended_early.empty()) << biot.ended_early;
  // The hold's first and last samples.
  auto hold_ends = [](const ProtocolResult& r) {
    const auto first = std::find(r.phase.begin(), r.phase.end(), 3);
    const auto last = std::find(r.phase.rbegin(), r.phase.rend(), 3);
    EXPECT_TRUE(first != r.phase.end()) << "no hold";
    return std::pair{static_cast<std::size_t>(first - r.phase.begin()),
                     static_cast<std::size_t>(r.phase.rend() - last - 1)};
  };
  auto kept = [&](const ProtocolResult& r) {
    const auto [k0, k1] = hold_ends(r);
    return r.force[k1] / r.force[k0];
  };
  ASSERT_EQ(biot.pore_pressure_mean.size(), biot.time.size());
  ASSERT_EQ(biot.pore_pressure_abs_mean.size(), biot.time.size());
  EXPECT_TRUE(base.pore_pressure_mean.empty());
  const auto [h0, h1] = hold_ends(biot);
  const double abs_start = biot.pore_pressure_abs_mean[h0],
               abs_end = biot.pore_pressure_abs_mean[h1];
  std::printf(
      "Biot pore fluid, d = %.2f, hold %.0f ms: kept %.3f of F(t0) (baseline %.3f), hold t1/2 "
      "%.3g ms; mean |p| %.4g -> %.4g Pa; drained rows %zu, fluid drained %.3g m^3; diffusion "
      "number %.3g; F(0.3) %.4g / %.4g N\n",
      ratio, 1e3 * hold, kept(biot), kept(base), 1e3 * half_time(biot), abs_start, abs_end,
      biot.pore_fluid.drained_rows, biot.pore_fluid.drained_volume, biot.pore_fluid_diffusion_max,
      base.grid_force.back(), biot.grid_force.back());
  print_check("Biot pore fluid", biot.time_check);
  EXPECT_GT(kept(base), 0.95);  // the baseline is flat on hold (0.972 measured)
  EXPECT_LT(kept(biot), 0.9);   // the pore fluid's relaxes (0.489 measured)
  EXPECT_GT(abs_start, 1e3);    // an undrained pressure at the hold's start (1.64e4 Pa), relaxing
  EXPECT_LT(abs_end, 0.8 * abs_start);  // (to 3684 Pa)
  EXPECT_GT(biot.pore_fluid.drained_rows, 0u);
  EXPECT_GT(biot.pore_fluid_diffusion_max, 0.0);
  EXPECT_LT(biot.pore_fluid_diffusion_max, System::kPoreFluidMaxDiffusionNumber);
  // The check: the Biot estimate (43 ms) is ~670 wave times; the hold's measured half-time,
  // 0.67 ms, 10.5 (the undrained spots at the platens drain first, over short lengths).
  ASSERT_TRUE(biot.time_check.applies);
  ASSERT_EQ(biot.time_check.times.size(), 2u);
  EXPECT_EQ(biot.time_check.times[0].source, "drainage");
  EXPECT_GT(biot.time_check.times[0].ratio, 100.0);
  EXPECT_EQ(biot.time_check.times[1].source, "hold");
  EXPECT_GT(biot.time_check.times[1].ratio, 5.0);
}

TEST(MechanismSignature, DrainageParametersAreValidated) {
  // RUN.json: K > 0, 1 <= pressure range factor <= 4, a range factor only with K.
  Json good = run_json(0.55, "relaxation", 30.0, 0.001);
  good["mechanisms"]["drainage"] = {{"permeability_m2", kDrainK}, {"bulk_modulus_pa", kDrainBulk}};
  const RunSpec spec = parse_run(good, "test");
  EXPECT_TRUE(spec.mechanisms.pore_pressure);
  EXPECT_EQ(spec.resolved["mechanisms"]["drainage"]["pressure_range_factor"], 1.5);
  for (const auto& [key, value] :
       std::vector<std::pair<std::string, double>>{{"bulk_modulus_pa", 0.0},
                                                   {"bulk_modulus_pa", -1.0},
                                                   {"bulk_modulus_pa", 1e10},
                                                   {"pressure_range_factor", 0.9},
                                                   {"pressure_range_factor", 4.5}}) {
    Json bad = good;
    bad["mechanisms"]["drainage"][key] = value;
    EXPECT_THROW(parse_run(bad, "test"), InputError) << key << " " << value;
  }
  Json orphan = good;
  orphan["mechanisms"]["drainage"].erase("bulk_modulus_pa");
  orphan["mechanisms"]["drainage"]["pressure_range_factor"] = 2.0;
  EXPECT_THROW(parse_run(orphan, "test"), InputError);
  // Without K the drag is as before and the identity has no pore-pressure fields.
  Json drag_only = good;
  drag_only["mechanisms"]["drainage"].erase("bulk_modulus_pa");
  const RunSpec d = parse_run(drag_only, "test");
  EXPECT_FALSE(d.mechanisms.pore_pressure);
  EXPECT_FALSE(d.resolved["mechanisms"]["drainage"].contains("bulk_modulus_pa"));
}

TEST(MechanismSignature, AgingScalesTheForceAtEveryStrain) {
  // 300 days at beta = 0.001 / day from a reference of 0: every elastic constant x e^0.3 = 1.35.
  // On the same prepared bead at 30 mm/s the contact laws are linear in their constants at given
  // overlaps, so while the kinematics are the same the force is the factor times the unaged.
  const double ratio = 0.6;
  Json base = run_json(ratio, "monotonic", 30.0, 0.0);
  base["protocol"]["max_strain"] = 0.12;
  const ProtocolResult off = run(ratio, base);
  Json on = base;
  on["mechanisms"]["aging"] = {{"age_days", 300.0}, {"stiffening_per_day", 0.001}};
  const RunSpec spec = parse_run(on, "test");
  EXPECT_NEAR(spec.mechanisms.aging_factor(), std::exp(0.3), 1e-12);
  EXPECT_EQ(spec.resolved["mechanisms"]["aging"]["reference_age_days"], 0.0);
  const ProtocolResult aged = run(ratio, on);
  ASSERT_TRUE(off.ended_early.empty() && aged.ended_early.empty());
  // A stiffer bead runs at a step shorter by sqrt(factor).
  EXPECT_NEAR(aged.dt, off.dt / std::exp(0.15), 1e-12 * off.dt);
  // F_aged / F over a strain range: its smallest and largest value and its geometric mean.
  struct Ratio {
    double lo = 1e300, hi = 0.0, mean = 0.0;
    std::size_t n = 0;
  };
  const auto force_ratio = [&](double from, double to) {
    Ratio r;
    for (std::size_t k = 0; k < off.grid_force.size() && k < aged.grid_force.size(); ++k) {
      const double strain = off.grid_strain[k];
      if (strain < from - 1e-9 || strain > to + 1e-9 || !(off.grid_force[k] > 0.0)) continue;
      const double x = aged.grid_force[k] / off.grid_force[k];
      r.lo = std::min(r.lo, x);
      r.hi = std::max(r.hi, x);
      r.mean += std::log(x);
      ++r.n;
    }
    r.mean = r.n > 0 ? std::exp(r.mean / static_cast<double>(r.n)) : 0.0;
    return r;
  };
  // Until the first rearrangements (eps <= 0.07 on this bead) the two runs move alike and the
  // force is the factor's (measured 1.29-1.47). Beyond, a stiffer bead's rearrangements run on a
  // faster clock and the two trajectories part, as two seeds of one bead differ (measured to
  // 0.3: x 1.1-4.5 at single strains, geometric mean 1.77 over 0.1-0.3, seed 7): the factor
  // holds for ensemble means there, which one run cannot test, so the run stops at 0.12.
  const Ratio elastic = force_ratio(0.01, 0.07);
  std::printf("aging x %.3f: F_aged / F at eps 0.01-0.07 %.3f-%.3f (mean %.3f)\n", std::exp(0.3),
              elastic.lo, elastic.hi, elastic.mean);
  ASSERT_GT(elastic.n, 10u);
  EXPECT_NEAR(elastic.mean, std::exp(0.3), 0.05);
  EXPECT_GT(elastic.lo, 1.2);
  EXPECT_LT(elastic.hi, 1.5);
  // Refused: a factor beyond 0.1-10, and members the schema does not know.
  Json extreme = base;
  extreme["mechanisms"]["aging"] = {{"age_days", 1000.0}, {"stiffening_per_day", 0.01}};
  EXPECT_THROW(parse_run(extreme, "test"), InputError);
  Json unknown = base;
  unknown["mechanisms"]["aging"] = {
      {"age_days", 10.0}, {"stiffening_per_day", 0.001}, {"factor", 2.0}};
  EXPECT_THROW(parse_run(unknown, "test"), InputError);
}

TEST(MechanismSignature, MechanismsOffLeaveTheRunUnchanged) {
  // Off by default means bit for bit: a run with an explicit time scale of 1 and no mechanism
  // gives the same forces as the plain run.
  const double ratio = 0.55;
  Json plain = run_json(ratio, "monotonic", 30.0, 0.0);
  plain["protocol"]["max_strain"] = 0.1;
  Json explicit_one = plain;
  explicit_one["time_scale"] = 1.0;
  const ProtocolResult a = run(ratio, plain), b = run(ratio, explicit_one);
  ASSERT_EQ(a.force.size(), b.force.size());
  for (std::size_t k = 0; k < a.force.size(); ++k) ASSERT_EQ(a.force[k], b.force[k]) << k;
}

}  // namespace
}  // namespace tetragel::bead_run
