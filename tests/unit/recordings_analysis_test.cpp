// The analysis steps one at a time, on constructed data with known answers.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <random>
#include <vector>

#include "orchestrator/recordings/analysis/analysis.h"
#include "orchestrator/recordings/analysis/least_squares.h"
#include "orchestrator/recordings/analysis/signal.h"

namespace tetragel::recordings {
namespace {

TEST(RecordingsSignal, RunningAverageShrinksAtTheEnds) {
  const std::vector<double> x{1, 2, 3, 4, 5};
  const auto a = running_average(x, 3);
  EXPECT_DOUBLE_EQ(a[0], 1.5);  // (1 + 2) / 2
  EXPECT_DOUBLE_EQ(a[2], 3.0);
  EXPECT_DOUBLE_EQ(a[4], 4.5);
}

TEST(RecordingsSignal, DescribeAgainstHandValues) {
  const std::vector<double> x{1, 2, 3, 4};
  const Stats s = describe(x);
  EXPECT_EQ(s.n, 4u);
  EXPECT_DOUBLE_EQ(s.mean, 2.5);
  EXPECT_NEAR(*s.s, std::sqrt(5.0 / 3.0), 1e-15);  // sum of squares 5, n - 1 = 3
  EXPECT_NEAR(*s.cv, std::sqrt(5.0 / 3.0) / 2.5, 1e-15);
  EXPECT_EQ(s.min, 1.0);
  EXPECT_EQ(s.max, 4.0);
  EXPECT_FALSE(describe(std::vector<double>{7.0}).s.has_value());
}

TEST(RecordingsSignal, InterpolateAndTrapezoid) {
  const std::vector<double> x{0, 1, 3}, y{0, 2, 6};
  EXPECT_DOUBLE_EQ(*interpolate(x, y, 2.0), 4.0);
  EXPECT_FALSE(interpolate(x, y, 3.5).has_value());
  EXPECT_DOUBLE_EQ(trapezoid(x, y), 1.0 + 8.0);  // exact for a piecewise-linear integrand
}

TEST(RecordingsLeastSquares, SolvesAndFitsAKnownModel) {
  std::vector<double> x;
  ASSERT_TRUE(solve_dense({2, 1, 1, 3}, {3, 5}, x));
  EXPECT_NEAR(x[0], 0.8, 1e-14);
  EXPECT_NEAR(x[1], 1.4, 1e-14);
  EXPECT_FALSE(solve_dense({1, 2, 2, 4}, {1, 1}, x));
  // y = 3 exp(-t / 2) + 1, exact data: the minimum is at the true parameters.
  std::vector<double> t, y;
  for (int i = 0; i < 40; ++i) {
    t.push_back(0.25 * i);
    y.push_back(3.0 * std::exp(-t.back() / 2.0) + 1.0);
  }
  const auto fit = levenberg_marquardt(
      [&](std::span<const double> p, std::vector<double>& r) {
        r.resize(t.size());
        for (std::size_t i = 0; i < t.size(); ++i)
          r[i] = p[0] * std::exp(-t[i] / p[1]) + p[2] - y[i];
      },
      {1.0, 1.0, 0.0});
  EXPECT_TRUE(fit.converged);
  EXPECT_NEAR(fit.parameters[0], 3.0, 1e-6);
  EXPECT_NEAR(fit.parameters[1], 2.0, 1e-6);
  EXPECT_NEAR(fit.parameters[2], 1.0, 1e-6);
}

// ---------------------------------------------------------------------------------- contact
TEST(RecordingsContact, TriggerIgnoresSpikesAndFindsTheConsistentRise) {
  ContactOptions options;
  options.window = 5;
  options.trigger_n = 0.002;
  options.baseline_samples = 10;
  std::vector<double> f(200, 0.0005);  // a 0.5 mN tare offset
  f[40] = 0.02;                        // a 20 mN spike: its 5-sample average crosses, then falls
  for (int i = 100; i < 200; ++i) f[i] += 0.00021 * (i - 100);  // 0.21 mN per sample from 100
  const auto trigger = find_trigger(f, options);
  ASSERT_TRUE(trigger.has_value());
  EXPECT_NEAR(trigger->baseline_n, 0.0005, 1e-12);
  // The centred 5-sample average exceeds baseline + 2 mN first where its mean excess
  // 0.21 (i - 100) mN passes 2 mN: i - 100 > 9.5, i.e. at i = 110 (2.1 mN).
  EXPECT_EQ(trigger->index, 110u);
  EXPECT_FALSE(find_trigger(std::vector<double>(100, 0.001), options).has_value());
}

// ---------------------------------------------------------------------------------- Hertz
TEST(RecordingsHertz, ForceAgainstEq4ByHand) {
  // Y* = 562 kPa, d = 2.22 mm, H = 7.5% of d: (4/3) Y* sqrt(R) (H/2)^{3/2} = 18.963 mN.
  EXPECT_NEAR(hertz_force(562e3, 2.22e-3, 0.1665e-3), 0.0189632558631694, 1e-15);
  EXPECT_EQ(hertz_force(562e3, 2.22e-3, -1e-6), 0.0);
  EXPECT_NEAR(youngs_modulus(reduced_modulus(500e3, 0.103), 0.103), 500e3, 1e-9);
  EXPECT_NEAR(reduced_modulus(500e3, 0.3), 500e3 / 0.91, 1e-9);
}

struct HertzScene {
  std::vector<double> travel, force;
  std::size_t trigger = 0;
};

// Exact Hertz data sampled every `step` mm, contact at travel `onset`, optional offset.
HertzScene hertz_scene(double ystar, double d, double onset, double step, double offset) {
  HertzScene scene;
  for (double s = 0.0; s < onset + 0.3 * d; s += step) {
    scene.travel.push_back(s);
    scene.force.push_back(offset + hertz_force(ystar, d * 1e-3, (s - onset) * 1e-3));
  }
  while (scene.force[scene.trigger] - offset < 0.002) ++scene.trigger;
  return scene;
}

TEST(RecordingsHertz, FreeOnsetFitRecoversModulusOnsetAndOffset) {
  const double d = 2.2, onset = 0.18, start = onset + d;
  const HertzScene scene = hertz_scene(300e3, d, onset, 0.0005, 0.0007);
  const auto fit =
      fit_hertz(scene.travel, scene.force, scene.trigger, [&](double s0) { return start - s0; });
  ASSERT_TRUE(fit.has_value());
  // Exact data: only the golden-section tolerance and the window edge limit the estimates.
  EXPECT_NEAR(fit->reduced_modulus_pa / 300e3, 1.0, 1e-4);
  EXPECT_NEAR(fit->onset_travel_mm, onset, 1e-5);
  EXPECT_NEAR(fit->diameter_mm, d, 1e-5);
  EXPECT_NEAR(fit->baseline_offset_n, 0.0007, 1e-7);
  EXPECT_LT(fit->rmse_n, 1e-6);
  EXPECT_GE(fit->window_end_strain, 0.05 - 1e-3);
  EXPECT_LE(fit->window_end_strain, 0.15 + 1e-3);
}

TEST(RecordingsHertz, FixedOnsetIsThePapersLiteralRule) {
  // With H = 0 at the trigger point the fit sees a shifted curve; on exact data with the
  // trigger exactly at the onset it is exact, and the shift is what free onset removes.
  const double d = 2.2, onset = 0.18;
  HertzScene scene = hertz_scene(300e3, d, onset, 0.0005, 0.0);
  std::size_t at_onset = 0;
  while (scene.travel[at_onset] < onset - 1e-12) ++at_onset;
  HertzOptions options;
  options.free_onset = false;
  const auto exact = fit_hertz(
      scene.travel, scene.force, at_onset, [&](double s0) { return onset + d - s0; }, options);
  ASSERT_TRUE(exact.has_value());
  EXPECT_NEAR(exact->reduced_modulus_pa / 300e3, 1.0, 1e-9);
  const auto late = fit_hertz(
      scene.travel, scene.force, scene.trigger, [&](double s0) { return onset + d - s0; }, options);
  ASSERT_TRUE(late.has_value());
  EXPECT_GT(late->onset_travel_mm, onset + 0.02);  // 2 mN at 300 kPa is ~2.6% strain in
}

// ---------------------------------------------------------------------------------- grid
TEST(RecordingsGrid, ResamplesALinearCurveExactly) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-0.02, 0.43);
  std::vector<double> e, f;
  for (int i = 0; i < 4000; ++i) {
    e.push_back(u(rng));
    f.push_back(0.1 + 2.0 * e.back());
  }
  const StrainGrid grid;
  EXPECT_EQ(grid.size(), 121u);
  const auto out = resample_to_grid(e, f, grid);
  for (std::size_t g = 0; g < out.size(); ++g) {
    if (grid.at(g) <= 0.42) {
      ASSERT_TRUE(out[g].has_value()) << g;
      EXPECT_NEAR(*out[g], 0.1 + 2.0 * grid.at(g), 1e-12);  // a local line fit is exact here
    } else if (grid.at(g) > 0.431) {
      EXPECT_FALSE(out[g].has_value()) << g;
    }
  }
}

TEST(RecordingsGrid, ReplicateStatisticsCountOnlyReachingCurves) {
  const std::vector<std::vector<std::optional<double>>> curves{{1.0, 2.0, 3.0},
                                                               {3.0, 4.0, std::nullopt}};
  const auto stats = replicate_statistics(curves);
  EXPECT_EQ(stats[1].n, 2u);
  EXPECT_DOUBLE_EQ(stats[1].mean, 3.0);
  EXPECT_NEAR(*stats[1].s, std::sqrt(2.0), 1e-15);
  EXPECT_EQ(stats[2].n, 1u);
}

TEST(RecordingsGrid, ExponentialFitRecoversEq9) {
  const StrainGrid grid;
  std::vector<std::optional<double>> f(grid.size());
  for (std::size_t g = 0; g < f.size(); ++g) f[g] = 0.023 * std::exp(6.551 * grid.at(g));
  const auto fit = fit_exponential(grid, f);
  ASSERT_TRUE(fit.has_value());
  EXPECT_NEAR(fit->a_n, 0.023, 1e-9);
  EXPECT_NEAR(fit->b, 6.551, 1e-7);
  EXPECT_NEAR(fit->r_squared, 1.0, 1e-12);
  EXPECT_EQ(fit->points, 81u);  // 0.10, 0.105, ..., 0.50
}

TEST(RecordingsGrid, RmsleFormsAgainstHandComputedValues) {
  const std::vector<double> a{0.1, 0.2, 0.4}, b{0.12, 0.18, 0.5};
  // sqrt(mean(d^2)) with d = ln(1.1/1.12), ln(1.2/1.18), ln(1.4/1.5) and with d = ln(a/b).
  EXPECT_NEAR(*rmsle(a, b, RmsleForm::kLog1p), 0.042297210636, 1e-12);
  EXPECT_NEAR(*rmsle(a, b, RmsleForm::kRelative), 0.177139335764, 1e-12);
  EXPECT_FALSE(rmsle(std::vector<double>{0.0}, std::vector<double>{1.0}, RmsleForm::kRelative));
}

TEST(RecordingsGrid, RmsleOverAStrainWindowUsesOnlyItsPoints) {
  const StrainGrid grid;
  std::vector<std::optional<double>> a(grid.size()), b(grid.size());
  for (std::size_t g = 0; g < a.size(); ++g) {
    a[g] = 0.023 * std::exp(6.551 * grid.at(g));
    // 10% too high inside 0.10-0.50, wildly off outside it.
    b[g] = *a[g] * (StrainWindow{}.contains(grid.at(g)) ? 1.1 : 100.0);
  }
  EXPECT_NEAR(*rmsle(grid, a, b, RmsleForm::kRelative), std::log(1.1), 1e-12);
}

// ---------------------------------------------------------------------------------- relaxation
TEST(RecordingsRelaxation, DropTimesOfASingleExponential) {
  // F/F0 = c + (1 - c) exp(-t/tau) over a hold T: the q-drop time is
  // t_q = -tau ln(1 - q (1 - exp(-T/tau))), independent of c.
  const double c = 0.4, tau = 12.0, hold = 60.0;
  std::vector<double> t, f;
  for (int i = 0; i <= 60000; ++i) {
    t.push_back(i * 1e-3);
    f.push_back(c + (1.0 - c) * std::exp(-t.back() / tau));
  }
  for (const double q : {0.5, 0.8}) {
    const double expected = -tau * std::log(1.0 - q * (1.0 - std::exp(-hold / tau)));
    EXPECT_NEAR(*drop_time(t, f, q), expected, 1e-5) << q;  // linear interpolation of 1 ms steps
  }
}

TEST(RecordingsRelaxation, FitsRecoverTheirLaws) {
  std::vector<double> t, two, stretched;
  for (int i = 0; i <= 1300; ++i) {
    t.push_back(0.1 * i);
    two.push_back(0.3 + 0.4 * std::exp(-t.back() / 2.0) + 0.3 * std::exp(-t.back() / 40.0));
    stretched.push_back(0.45 + 0.55 * std::exp(-std::pow(t.back() / 15.0, 0.6)));
  }
  const auto f2 = fit_two_term_exponential(t, two);
  ASSERT_TRUE(f2.has_value());
  EXPECT_NEAR(f2->c, 0.3, 1e-4);
  EXPECT_NEAR(f2->a1, 0.4, 1e-4);
  EXPECT_NEAR(f2->tau1_s, 2.0, 1e-3);
  EXPECT_NEAR(f2->a2, 0.3, 1e-4);
  EXPECT_NEAR(f2->tau2_s, 40.0, 1e-2);
  const auto fs = fit_stretched_exponential(t, stretched);
  ASSERT_TRUE(fs.has_value());
  EXPECT_NEAR(fs->c, 0.45, 1e-4);
  EXPECT_NEAR(fs->tau_s, 15.0, 1e-2);
  EXPECT_NEAR(fs->beta, 0.6, 1e-4);
}

TEST(RecordingsRelaxation, FindsTheHoldInARampAndHoldRecording) {
  std::vector<double> t, s, f;
  for (int i = 0; i < 20000; ++i) {
    const double time = i * 0.002;
    t.push_back(time);
    if (time < 2.0) {
      s.push_back(0.3 * time);
      f.push_back(0.1 * time);
    } else {
      const double th = time - 2.0;
      s.push_back(0.6);
      f.push_back(0.2 * (0.5 + 0.5 * std::exp(-th / 5.0)));
    }
  }
  const auto m = analyse_relaxation(t, s, f);
  ASSERT_TRUE(m.has_value());
  // Where the ramp reaches the plateau: t = 2 s, sample 1000 (the first sample within 2 um of the
  // plateau, 0.3 t >= 0.598 at t = 1.994, is three samples early, on the ramp).
  EXPECT_EQ(m->hold_start_index, 1000u);
  const double hold = m->hold_duration_s;
  EXPECT_NEAR(hold, 39.998 - 2.0, 1e-9);
  // F(t0) is the mean over the hold's first 0.01 % (3.8 ms: two samples of a 5 s relaxation from
  // 0.2 N).
  double window = 0.0;
  int samples = 0;
  for (double th = 0.0; th <= RelaxationOptions{}.t0_fraction * hold + 1e-12;
       th += 0.002, ++samples)
    window += 0.2 * (0.5 + 0.5 * std::exp(-th / 5.0));
  EXPECT_EQ(samples, 2);
  EXPECT_NEAR(m->peak_force_n, window / samples, 1e-9);
  EXPECT_NEAR(*m->t50_s, -5.0 * std::log(1.0 - 0.5 * (1.0 - std::exp(-hold / 5.0))), 0.02);
  ASSERT_TRUE(m->stretched.has_value());
  EXPECT_NEAR(m->stretched->beta, 1.0, 0.02);  // a single exponential is beta = 1
}

// A ramp-and-hold recording at 5 kHz: the probe at `rate` [mm/s] to `top` [mm], its travel read
// with 0.2 um of noise at the 1 um resolution (so it flickers between two steps near each
// boundary), and the force of the exact travel at each time.
struct RampAndHold {
  std::vector<double> t, s, f;
};
RampAndHold ramp_and_hold(double rate, double top, int samples, std::uint64_t seed,
                          const std::function<double(double time, double travel)>& force) {
  RampAndHold r;
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, 2e-4);
  for (int i = 0; i < samples; ++i) {
    const double time = i * 2e-4;
    const double exact = std::min(rate * time, top);
    r.t.push_back(time);
    r.s.push_back(std::round((exact + noise(rng)) * 1e3) * 1e-3);
    r.f.push_back(force(time, exact));
  }
  return r;
}

TEST(RecordingsRelaxation, QuantisedTravelFlickeringOnTheApproachIsStillOneHold) {
  // 0.1 mm/s: 50 samples per 1 um step of the travel. The hold (1 s at 0.624 mm) must be found
  // whole, from where the loading meets the plateau to the last sample.
  const double rate = 0.1, top = 0.624, t_hold = top / rate;
  const RampAndHold r = ramp_and_hold(rate, top, 36200, 3, [&](double time, double) {
    return time < t_hold ? 0.05 * time / t_hold
                         : 0.05 * (0.7 + 0.3 * std::exp(-(time - t_hold) / 0.3));
  });
  const auto m = analyse_relaxation(r.t, r.s, r.f);
  ASSERT_TRUE(m.has_value());
  // Where the loading's line meets the plateau: within 0.5 um of travel (the first sample within
  // the 2 um band is up to 2 um early).
  EXPECT_NEAR(m->hold_start_time_s, t_hold, 0.005);
  EXPECT_NEAR(m->hold_duration_s, r.t.back() - t_hold, 0.03);
  EXPECT_NEAR(m->final_ratio, 0.7 + 0.3 * std::exp(-(r.t.back() - t_hold) / 0.3), 0.01);
}

TEST(RecordingsRelaxation, AHoldThatDoesNotRelaxIsFlatThoughTheLoadingIsSteepAtTheTurn) {
  // A mN bead at 0.3 mm/s whose force still rises 8 % over the last 2 um of travel
  // (d ln F / dx = 40 / mm, as on the proof's 1.3 mm beads), then holds without relaxing. The
  // first sample within the 2 um band is 6.7 ms before the stop: taken as t0, the hold would
  // "relax" upwards by ~8 % (it read 1.061 so).
  const double rate = 0.3, top = 0.62, t_stop = top / rate;
  const RampAndHold r = ramp_and_hold(rate, top, 20000, 5, [&](double, double travel) {
    return 0.04 * std::exp(40.0 * (travel - top));
  });
  const auto m = analyse_relaxation(r.t, r.s, r.f);
  ASSERT_TRUE(m.has_value());
  EXPECT_NEAR(m->hold_start_time_s, t_stop, 0.002);  // within 0.6 um of travel
  EXPECT_NEAR(m->final_ratio, 1.0, 0.005);
}

// ---------------------------------------------------------------------------------- cyclic
TEST(RecordingsCyclic, TriangleCycleAgainstClosedForms) {
  // Linear loading F = k H to H_max, linear unloading to zero at H_r: W_l = F_p H_max / 2,
  // W_u = F_p (H_max - H_r) / 2, hysteresis F_p H_r / 2.
  const double k = 2.0, h_max = 0.6, h_r = 0.15, d = 2.0;
  const double peak = k * h_max;
  std::vector<double> s, f;
  for (int i = 0; i <= 600; ++i) {
    s.push_back(0.001 * i);
    f.push_back(k * s.back());
  }
  for (int i = 1; i <= 600; ++i) {
    s.push_back(h_max - 0.001 * i);
    f.push_back(std::max(0.0, peak * (s.back() - h_r) / (h_max - h_r)));
  }
  CyclicOptions options;
  options.window = 1;  // exact data, nothing to smooth
  options.zero_force_n = 1e-9;
  const auto m = analyse_cycle(s, f, 0.0, d, options);
  ASSERT_TRUE(m.has_value());
  EXPECT_NEAR(m->loading_work_mj, peak * h_max / 2.0, 1e-9);
  EXPECT_NEAR(m->unloading_work_mj, peak * (h_max - h_r) / 2.0, 1e-9);
  EXPECT_NEAR(m->hysteresis_mj, peak * h_r / 2.0, 1e-9);
  EXPECT_NEAR(m->loss_ratio, h_r / h_max, 1e-9);
  EXPECT_NEAR(*m->residual_strain, h_r / d, 1e-6);
  EXPECT_NEAR(m->max_strain, h_max / d, 1e-12);
  // The loop's shape: F / F_p per strain bin of 0.01, the mean over the bin's samples of each
  // branch (the closed forms F / F_p = s / h_max loading and (s - h_r) / (h_max - h_r)
  // unloading, averaged here over the samples whose strain s / d falls in the bin). The
  // unloading branch ends where the force is back to zero (the residual strain, 0.075).
  ASSERT_EQ(m->loading_ratio.size(), kCycleBins);
  ASSERT_EQ(m->unloading_ratio.size(), kCycleBins);
  const auto expected = [&](std::size_t k, bool loading) {
    double sum = 0.0;
    int n = 0;
    for (std::size_t i = loading ? 0 : 600; i < (loading ? 601 : s.size()); ++i) {
      if (static_cast<std::size_t>(s[i] / d / kCycleBinStrain) != k) continue;
      sum += loading ? s[i] / h_max : (s[i] - h_r) / (h_max - h_r);
      ++n;
    }
    EXPECT_GE(n, 19) << k;  // strain steps of 0.0005: 20 samples per bin
    return sum / n;
  };
  for (const std::size_t k : {8u, 20u, 28u}) {
    ASSERT_TRUE(m->loading_ratio[k] && m->unloading_ratio[k]) << k;
    EXPECT_NEAR(*m->loading_ratio[k], expected(k, true), 1e-9) << k;
    EXPECT_NEAR(*m->unloading_ratio[k], expected(k, false), 1e-9) << k;
    EXPECT_LT(*m->unloading_ratio[k], *m->loading_ratio[k]);  // the loop
  }
  EXPECT_FALSE(m->unloading_ratio[3].has_value());
  EXPECT_FALSE(m->loading_ratio[40].has_value());  // beyond the turn
}

TEST(RecordingsCyclic, ResidualStrainFromTheUnloadingFoot) {
  // Quadratic unloading F = F_p ((H - H_r)/(H_max - H_r))^2: a 1 mN threshold is crossed
  // sqrt(1 mN / F_p) of the way up, far above H_r; the fitted foot finds H_r itself.
  const double h_max = 0.66, h_r = 0.2, d = 2.2, peak = 0.16;
  std::vector<double> s, f;
  for (int i = 0; i <= 660; ++i) {
    s.push_back(0.001 * i);
    f.push_back(peak * std::pow(s.back() / h_max, 3.0));
  }
  for (int i = 1; i <= 600; ++i) {
    s.push_back(h_max - 0.001 * i);
    const double x = (s.back() - h_r) / (h_max - h_r);
    f.push_back(x > 0.0 ? peak * x * x : 0.0);
  }
  CyclicOptions options;
  options.window = 1;
  const auto m = analyse_cycle(s, f, 0.0, d, options);
  ASSERT_TRUE(m.has_value());
  const double threshold_h = h_r + std::sqrt(options.zero_force_n / peak) * (h_max - h_r);
  EXPECT_NEAR(*m->threshold_residual_strain, threshold_h / d, 1e-3 / d);  // 1 um sampling
  EXPECT_NEAR(*m->residual_strain, h_r / d, 1e-5);
}

}  // namespace
}  // namespace tetragel::recordings
