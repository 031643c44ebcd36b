// The instrument simulator's parts: truths, rate law, replicate scatter, instrument model.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "orchestrator/recordings/analysis/hertz.h"
#include "orchestrator/recordings/synth/instrument.h"
#include "orchestrator/recordings/synth/scatter.h"
#include "orchestrator/recordings/synth/truth.h"

namespace tetragel::recordings {
namespace {

TEST(RecordingsSynth, RateLawReproducesThePapersModulusRange) {
  const RateLaw law;
  EXPECT_DOUBLE_EQ(law.factor(3.0), 1.0);
  // 190 kPa at 0.10 mm/s and 97% of the plateau at 0.50 mm/s: the conditions n and v50 were
  // solved from (to the three digits they are given with).
  EXPECT_NEAR(562.0 * law.factor(0.10), 190.0, 1.0);
  EXPECT_NEAR(law.factor(0.50), 0.97, 0.002);
  EXPECT_LT(law.factor(0.15), law.factor(0.30));
  EXPECT_EQ(RateLaw::rate_independent().factor(0.1), 1.0);
}

TEST(RecordingsSynth, PaperTruthIsHertzBelowAndEq9Above) {
  const auto truth = make_paper_truth();
  const double d = 2.22;
  const BeadLaw law = truth->bead(d, 3.0);
  for (const double eps : {0.01, 0.05, 0.075}) {
    EXPECT_NEAR(law.force_n(eps * d), hertz_force(562e3, d * 1e-3, eps * d * 1e-3), 1e-12) << eps;
  }
  for (const double eps : {0.15, 0.3, 0.5, 0.6}) {
    EXPECT_NEAR(law.force_n(eps * d), 0.023 * std::exp(6.551 * eps), 1e-12) << eps;
  }
  EXPECT_EQ(law.force_n(0.0), 0.0);
  // Monotonic through the blend, and scaled by the rate law and by d^2.
  for (double eps = 0.07; eps < 0.16; eps += 0.001) {
    EXPECT_LT(law.force_n(eps * d), law.force_n((eps + 0.001) * d));
  }
  const BeadLaw slow = truth->bead(d, 0.1);
  EXPECT_NEAR(slow.force_n(0.3 * d) / law.force_n(0.3 * d), RateLaw{}.factor(0.1), 1e-12);
  const BeadLaw big = truth->bead(2.0 * d, 3.0);
  EXPECT_NEAR(big.force_n(0.3 * 2.0 * d) / law.force_n(0.3 * d), 4.0, 1e-12);
}

TEST(RecordingsSynth, ScatterMeetsTable4sExperimentalCv) {
  const double size_cv = 0.04 / 2.22;
  const double other = 4.0 * std::log1p(size_cv * size_cv);
  const StiffnessScatter s = scatter_from_cv({{0.2, 0.141}, {0.4, 0.0703}, {0.5, 0.0634}}, other);
  // Together with the size scatter the total CV is the target at each strain.
  for (const auto& [eps, cv] : {std::pair{0.2, 0.141}, {0.4, 0.0703}, {0.5, 0.0634}}) {
    EXPECT_NEAR(std::sqrt(std::expm1(s.log_variance(eps) + other)), cv, 1e-12) << eps;
  }
  EXPECT_LT(s.correlation, -0.9);  // scatter that falls with strain needs anti-correlation
  const StiffnessScatter one = scatter_from_cv({{0.0, 0.1}}, 0.0);
  EXPECT_NEAR(one.cv(0.1), 0.1, 1e-12);
  EXPECT_NEAR(one.cv(0.5), 0.1, 1e-12);
  EXPECT_THROW(scatter_from_cv({{0.2, 0.001}}, other), std::invalid_argument);
  EXPECT_THROW(scatter_from_cv({{0.2, 0.2}, {0.4, 0.01}, {0.5, 0.2}}, 0.0), std::invalid_argument);
}

TEST(RecordingsSynth, MatchedBeadsHaveExactlyTheStatedMoments) {
  const StiffnessScatter s{0.22, 0.46, -0.97};
  std::mt19937_64 rng(11);
  const auto beads = draw_beads(2.22, 0.04, s, 10, true, rng);
  double md = 0, ma = 0, mb = 0;
  for (const auto& b : beads) {
    md += b.diameter_mm / 10;
    ma += b.stiffness.alpha / 10;
    mb += b.stiffness.beta / 10;
  }
  double vd = 0, va = 0, vb = 0, cab = 0, cda = 0;
  for (const auto& b : beads) {
    vd += (b.diameter_mm - md) * (b.diameter_mm - md) / 9;
    va += (b.stiffness.alpha - ma) * (b.stiffness.alpha - ma) / 9;
    vb += (b.stiffness.beta - mb) * (b.stiffness.beta - mb) / 9;
    cab += (b.stiffness.alpha - ma) * (b.stiffness.beta - mb) / 9;
    cda += (b.diameter_mm - md) * (b.stiffness.alpha - ma) / 9;
  }
  EXPECT_NEAR(md, 2.22, 1e-12);
  EXPECT_NEAR(std::sqrt(vd), 0.04, 1e-12);
  EXPECT_NEAR(ma, 0.0, 1e-12);
  EXPECT_NEAR(std::sqrt(va), 0.22, 1e-12);
  EXPECT_NEAR(std::sqrt(vb), 0.46, 1e-12);
  EXPECT_NEAR(cab / std::sqrt(va * vb), -0.97, 1e-12);
  EXPECT_NEAR(cda, 0.0, 1e-12);
}

struct Simulated {
  SynthRecording rec;
  InstrumentModel im;
};

Simulated simulate(double rate, const InstrumentModel& im, const Truth& truth, double d = 2.22,
                   double max_strain = 0.6) {
  TestPlan plan;
  plan.rate_mm_s = rate;
  plan.max_strain = max_strain;
  std::mt19937_64 rng(5);
  return {simulate_recording(truth.bead(d, rate), d, plan, im, {}, {}, {}, {}, rng), im};
}

TEST(RecordingsSynth, InstrumentSamplesQuantisesAndMovesAsConfigured) {
  const auto truth = make_paper_truth();
  InstrumentModel im;
  const auto [rec, model] = simulate(1.0, im, *truth);
  const Samples& s = rec.samples;
  ASSERT_GT(s.size(), 100u);
  for (std::size_t i = 1; i < s.size(); ++i) {
    ASSERT_NEAR(s.time_s[i] - s.time_s[i - 1], 0.002, 1e-12);
    ASSERT_NEAR(s.force_n[i] * 1e3, std::round(s.force_n[i] * 1e3), 1e-9);
    ASSERT_NEAR(s.displacement_mm[i] * 1e3, std::round(s.displacement_mm[i] * 1e3), 1e-9);
  }
  // Pre-compression at 0.20 mm/s over its 0.05 mm (samples 0-125), then the test speed.
  // Quantisation (1 um) and noise (0.2 um) move each end point by at most ~1.5 um.
  EXPECT_NEAR((s.displacement_mm[120] - s.displacement_mm[5]) / 0.23, 0.2, 0.003 / 0.23);
  EXPECT_NEAR((s.displacement_mm[800] - s.displacement_mm[350]) / 0.9, 1.0, 0.003 / 0.9);
  // The recording ends at the maximum strain, and the truth records the contact point.
  EXPECT_NEAR(rec.truth.contact_travel_mm, 2.40 - 2.22, 1e-12);
  EXPECT_NEAR(s.displacement_mm.back(), rec.truth.contact_travel_mm + 0.6 * 2.22, 0.003);
  EXPECT_NEAR(rec.truth.contact_time_s, 0.05 / 0.2 + (0.18 - 0.05) / 1.0, 1e-12);
}

TEST(RecordingsSynth, FrameComplianceAddsTheDeflectionToTheRecordedTravel) {
  // The same bead and noise stream on a rigid and on a compliant frame (k_c = 2e4 N/m): at every
  // sample the travels differ by F / k_c, to the 1 um quantisation; the force program is the
  // bead's, so the forces are the same.
  const auto truth = make_paper_truth();
  InstrumentModel rigid, compliant;
  rigid.displacement_noise_mm = compliant.displacement_noise_mm = 0.0;
  compliant.frame_stiffness_n_per_m = 2e4;
  const auto [a, ma] = simulate(1.0, rigid, *truth);
  const auto [b, mb] = simulate(1.0, compliant, *truth);
  ASSERT_EQ(a.samples.size(), b.samples.size());
  double largest = 0.0;
  for (std::size_t i = 0; i < a.samples.size(); ++i) {
    ASSERT_EQ(a.samples.force_n[i], b.samples.force_n[i]);
    const double deflection = 1e3 * std::max(0.0, a.samples.force_n[i]) / 2e4;
    ASSERT_NEAR(b.samples.displacement_mm[i] - a.samples.displacement_mm[i], deflection, 0.0011)
        << i;
    largest = std::max(largest, deflection);
  }
  EXPECT_GT(largest, 0.05);  // the paper bead's ~1-2 N at 60 % strain: 50-100 um
}

// A solver truth's hold and unloading branch come from its series, its loading curve from its
// strain grid; at the turn the two differ by a fluctuation. The recording starts each branch at
// the loading's force of the turn and keeps the branch's own shape: no step that the analysis
// would read as a relaxation or an unloading the truth does not have.
TEST(RecordingsSynth, ATruthsOwnHoldAndUnloadingStartAtTheTurnsForce) {
  BeadLaw law;
  law.force_n = [](double h) { return 10.0 * h; };  // 6 N at the turn (0.3 of 2 mm)
  law.max_compression_mm = 1.2;
  // The series' hold starts 20 % below the curve's turn and relaxes by half with tau = 1 s.
  law.hold_force_n = [](double t) { return 4.8 * (0.5 + 0.5 * std::exp(-t)); };
  law.hold_duration_s = 10.0;
  law.hold_compression_mm = 0.6;
  // The series' unloading starts at 9 N, a third above the curve's, linear to zero at 0.3 mm.
  law.unloading_force_n = [](double h) { return h <= 0.3 ? 0.0 : 9.0 * (h - 0.3) / 0.3; };
  law.unloading_turn_compression_mm = 0.6;
  law.unloading_zero_compression_mm = 0.3;
  InstrumentModel im;
  im.force_noise_n = im.displacement_noise_mm = im.force_offset_sd_n = 0.0;
  im.ringing_amplitude_n = 0.0;
  im.start_height_mm = 2.0;  // contact at the start
  im.precompression_travel_mm = 0.0;
  const auto record = [&](ProtocolKind kind) {
    TestPlan plan;
    plan.rate_mm_s = 0.1;
    plan.protocol.kind = kind;
    plan.protocol.target_strain = 0.3;
    if (kind == ProtocolKind::kRelaxation) plan.protocol.hold_time_s = 5.0;
    std::mt19937_64 rng(3);
    return simulate_recording(law, 2.0, plan, im, {}, {}, {}, {}, rng).samples;
  };
  const Samples hold = record(ProtocolKind::kRelaxation);
  const double turn_time = 0.6 / 0.1;
  std::size_t first = 0;
  while (hold.time_s[first] < turn_time + 1e-9) ++first;
  // The last loading sample and the first hold sample: 6 N and the hold's relaxation from it over
  // one sample (2 ms), to the 1 mN resolution.
  EXPECT_NEAR(hold.force_n[first - 1], 6.0, 2e-3);
  const double since = hold.time_s[first] - turn_time;
  EXPECT_NEAR(hold.force_n[first], 6.0 * (0.5 + 0.5 * std::exp(-since)), 1e-3);
  // The hold's relaxation is the truth's own: F(5 s) / F(0) = 0.5 + 0.5 exp(-5).
  EXPECT_NEAR(hold.force_n.back() / 6.0, 0.5 + 0.5 * std::exp(-5.0), 1e-3);
  const Samples cycle = record(ProtocolKind::kCyclic);
  double largest_step = 0.0, at_half = -1.0;
  for (std::size_t i = 1; i < cycle.size(); ++i) {
    largest_step = std::max(largest_step, std::abs(cycle.force_n[i] - cycle.force_n[i - 1]));
    if (cycle.time_s[i] > turn_time && at_half < 0.0 && cycle.displacement_mm[i] <= 0.45)
      at_half = cycle.force_n[i];
  }
  // At 500 Hz and 0.1 mm/s a sample moves 0.2 um: 2 mN of loading, 6 mN of unloading (6 N over
  // 0.3 mm); the 3 N step of the series' turn is gone.
  EXPECT_LT(largest_step, 0.01);
  EXPECT_NEAR(at_half, 3.0, 0.01);  // half way down the branch: half of the turn's 6 N
}

TEST(RecordingsSynth, StopForceEndsTheTest) {
  HertzLawParams stiff;
  stiff.reduced_modulus_pa = 5e9;  // reaches 100 N at ~7% strain
  const auto truth = make_hertz_truth(stiff);
  const auto [rec, im] = simulate(1.0, InstrumentModel{}, *truth);
  EXPECT_GE(rec.samples.force_n.back(), 100.0 - 0.01);
  EXPECT_LT(rec.samples.force_n[rec.samples.size() - 2], 100.0);
  EXPECT_LT(rec.samples.displacement_mm.back(), 0.18 + 0.1 * 2.22);
}

TEST(RecordingsSynth, DecimationKeepsOneSamplePerResolutionStep) {
  const auto truth = make_paper_truth();
  InstrumentModel im;
  im.decimate = true;
  const auto [rec, model] = simulate(0.1, im, *truth);
  // 500 Hz x 1 um / 0.1 mm/s = 5 samples per micrometre: every fifth is kept.
  EXPECT_NEAR(rec.samples.time_s[1] - rec.samples.time_s[0], 0.010, 1e-12);
}

TEST(RecordingsSynth, CsvTruthScalesBySimilarity) {
  // A tabulated Hertz curve for d = 2.22 mm must give Hertz for another diameter: Hertz
  // obeys exactly the similarity rule (F ~ d^2 at equal strain).
  const std::string path = testing::TempDir() + "truth_curve.csv";
  {
    std::FILE* f = std::fopen(path.c_str(), "w");
    std::fputs("compression (mm),force (N)\n", f);
    for (int i = 0; i <= 2000; ++i) {
      const double h = 0.001 * i;
      std::fprintf(f, "%.6f,%.12g\n", h, hertz_force(400e3, 2.22e-3, h * 1e-3));
    }
    std::fclose(f);
  }
  const auto truth = load_csv_truth(path, 2.22, RateLaw::rate_independent());
  const BeadLaw law = truth->bead(2.0, 1.0);
  const double h = 0.2;
  // Linear interpolation between 1 um steps of a smooth curve: 1e-5 relative.
  EXPECT_NEAR(law.force_n(h) / hertz_force(400e3, 2.0e-3, h * 1e-3), 1.0, 1e-5);
  EXPECT_NEAR(law.max_compression_mm, 2.0 * 2.0 / 2.22, 1e-12);
}

}  // namespace
}  // namespace tetragel::recordings
