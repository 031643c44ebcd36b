// The analysis against synthetic recordings with known parameters, at the instrument's noise
// level (1 mN and 1 um quantisation, 0.3 mN and 0.2 um noise, load-cell offset, ringing after
// each speed change, 0.20 mm/s pre-compression, bead diameters 2.22 +- 0.04 mm). No stiffness
// scatter, so each recording's truth is known exactly.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include "orchestrator/recordings/analysis/analysis.h"
#include "orchestrator/recordings/synth/instrument.h"
#include "orchestrator/recordings/synth/truth.h"

namespace tetragel::recordings {
namespace {

struct Case {
  RecordingSet set;
  std::vector<SynthTruth> truths;  // parallel to set.recordings
};

// (rate, replicates) pairs.
Case make_case(const Truth& truth, const std::vector<std::pair<double, int>>& plan) {
  Case c;
  c.set.name = "recovery";
  c.set.synthetic = true;
  const InstrumentModel im;
  for (const auto& [rate, replicates] : plan) {
    for (int k = 0; k < replicates; ++k) {
      std::mt19937_64 rng(static_cast<std::uint64_t>(1000 * rate) * 97 +
                          static_cast<std::uint64_t>(k));
      std::normal_distribution<double> normal;
      const double d = 2.22 + 0.04 * normal(rng);
      TestPlan plan;
      plan.rate_mm_s = rate;
      plan.max_strain = 0.6;
      SynthRecording rec =
          simulate_recording(truth.bead(d, rate), d, plan, im, {}, {}, {}, {}, rng);
      Recording r;
      char name[64];
      std::snprintf(name, sizeof name, "v%.2f_r%02d.csv", rate, k);
      r.file_name = name;
      std::snprintf(name, sizeof name, "r%02d", k);
      r.metadata.replicate = name;
      r.metadata.rate_mm_s = rate;
      r.metadata.start_height_mm = im.start_height_mm;
      r.samples = std::move(rec.samples);
      c.set.recordings.push_back(std::move(r));
      c.truths.push_back(rec.truth);
    }
  }
  return c;
}

// Two truths: a Hertz sphere (Y*(v) from the default rate law) for the contact point and
// Y*_app, whose windows then all follow the fitted law; and the paper's law with Eq. (9)
// holding exactly on the exponential fit's window (0.10-0.50) for a and b.
PaperLawParams exponential_law() {
  PaperLawParams p;
  p.exponential_from_strain = 0.10;
  return p;
}

HertzLawParams hertz_law() {
  HertzLawParams p;
  p.rate = RateLaw{};
  return p;
}

// A single recording's Y*_app scatters by 2-3% at <= 1 mm/s and ~4% at 3 mm/s, where a 5-10%
// window holds only 20-40 samples; 20 and 40 replicates bring the mean's scatter below 1%,
// so that the 2% bound tests the estimator's bias rather than the luck of the draw.
const std::vector<std::pair<double, int>> kHertzPlan{
    {0.10, 20}, {0.50, 20}, {1.00, 20}, {3.00, 40}};
const std::vector<std::pair<double, int>> kPaperPlan{
    {0.10, 10}, {0.50, 10}, {1.00, 10}, {3.00, 10}};

class RecoveryTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    hertz_ = new Case(make_case(*make_hertz_truth(hertz_law()), kHertzPlan));
    hertz_analysis_ = new SetAnalysis(analyse_set(hertz_->set, AnalysisOptions{}));
    case_ = new Case(make_case(*make_paper_truth(exponential_law()), kPaperPlan));
    analysis_ = new SetAnalysis(analyse_set(case_->set, AnalysisOptions{}));
  }
  static void TearDownTestSuite() {
    delete analysis_;
    delete case_;
    delete hertz_analysis_;
    delete hertz_;
  }
  static Case* hertz_;
  static SetAnalysis* hertz_analysis_;
  static Case* case_;
  static SetAnalysis* analysis_;
};
Case* RecoveryTest::hertz_ = nullptr;
SetAnalysis* RecoveryTest::hertz_analysis_ = nullptr;
Case* RecoveryTest::case_ = nullptr;
SetAnalysis* RecoveryTest::analysis_ = nullptr;

TEST_F(RecoveryTest, EveryRecordingIsAnalysed) {
  for (const SetAnalysis* set : {hertz_analysis_, analysis_}) {
    for (const RecordingAnalysis& a : set->recordings) {
      EXPECT_FALSE(a.failure.has_value()) << a.file << ": " << a.failure.value_or("");
      EXPECT_TRUE(a.hertz.has_value()) << a.file;
    }
  }
}

TEST_F(RecoveryTest, ContactPointWithinTwoSamples) {
  // Within 2 samples at >= 1 mm/s (4-12 um). At slower rates 2 samples are 0.4-2 um, below
  // the 1 um displacement resolution and below what 0.3 mN of noise on the flat foot of a
  // Hertz curve allows (measured: sd ~2 um at 0.1 mm/s, ~1.2 um at 0.5 mm/s); there the bound
  // is 5 um of travel, 0.23% strain.
  for (const auto& [set, truths] : {std::pair{hertz_analysis_, hertz_}, {analysis_, case_}}) {
    for (std::size_t i = 0; i < set->recordings.size(); ++i) {
      const RecordingAnalysis& a = set->recordings[i];
      const SynthTruth& t = truths->truths[i];
      const double rate = a.metadata.rate_mm_s;
      const double samples = (a.contact_time_s - t.contact_time_s) * 500.0;
      const double travel_um = (a.contact_travel_mm - t.contact_travel_mm) * 1e3;
      std::printf("contact %5.2f mm/s: %+6.2f samples, %+5.2f um\n", rate, samples, travel_um);
      // The diameter is the start height minus the contact travel: the same error.
      const double bound_um = std::max(2.0 * rate * 1e3 / 500.0, 5.0);
      if (rate >= 1.0) {
        EXPECT_LE(std::abs(samples), 2.0) << a.file;
      }
      EXPECT_LE(std::abs(travel_um), bound_um) << a.file;
      EXPECT_LE(std::abs(a.diameter_mm - t.diameter_mm) * 1e3, bound_um) << a.file;
    }
  }
}

TEST_F(RecoveryTest, ReducedModulusWithinTwoPercent) {
  for (const RateGroup& g : hertz_analysis_->groups) {
    const double expected = 562e3 * RateLaw{}.factor(g.rate_mm_s);
    std::printf("Y*  %5.2f mm/s: %.1f kPa (truth %.1f), s %.1f kPa, window %.3f\n", g.rate_mm_s,
                g.reduced_modulus_pa.mean * 1e-3, expected * 1e-3,
                g.reduced_modulus_pa.s.value_or(0) * 1e-3, g.hertz_window_strain.mean);
    EXPECT_EQ(g.reduced_modulus_pa.n, g.members.size());
    EXPECT_NEAR(g.reduced_modulus_pa.mean / expected, 1.0, 0.02) << g.rate_mm_s;
  }
}

TEST_F(RecoveryTest, ExponentialFitWithinTwoPercent) {
  for (const RateGroup& g : analysis_->groups) {
    ASSERT_TRUE(g.mean_curve_fit.has_value());
    // The mean of beads of different size: force ~ d^2, and the mean of d^2 over the sample
    // is what the mean curve carries.
    double d2 = 0.0;
    for (std::size_t i : g.members) {
      d2 += case_->truths[i].diameter_mm * case_->truths[i].diameter_mm / 2.22 / 2.22;
    }
    d2 /= static_cast<double>(g.members.size());
    const double a = 0.023 * RateLaw{}.factor(g.rate_mm_s) * d2;
    std::printf("fit %5.2f mm/s: a %.5f N (truth %.5f), b %.4f, R2 %.5f\n", g.rate_mm_s,
                g.mean_curve_fit->a_n, a, g.mean_curve_fit->b, g.mean_curve_fit->r_squared);
    EXPECT_NEAR(g.mean_curve_fit->a_n / a, 1.0, 0.02) << g.rate_mm_s;
    EXPECT_NEAR(g.mean_curve_fit->b / 6.551, 1.0, 0.02) << g.rate_mm_s;
  }
}

TEST_F(RecoveryTest, TriggerRuleTakenLiterallyShiftsTheStrainAxis) {
  // The paper's rule (strain zero at the trigger point) loses the strain below the trigger:
  // most at slow rates, where the 2 mN trigger is reached only at ~3-4% strain.
  AnalysisOptions literal;
  literal.contact_method = ContactMethod::kTrigger;
  const SetAnalysis trigger = analyse_set(case_->set, literal);
  for (std::size_t i = 0; i < trigger.recordings.size(); ++i) {
    const double lost =
        (trigger.recordings[i].contact_travel_mm - case_->truths[i].contact_travel_mm) /
        case_->truths[i].diameter_mm;
    if (trigger.recordings[i].metadata.rate_mm_s == 0.10) {
      EXPECT_GT(lost, 0.02) << trigger.recordings[i].file;
      EXPECT_LT(lost, 0.06) << trigger.recordings[i].file;
    }
  }
}

}  // namespace
}  // namespace tetragel::recordings
