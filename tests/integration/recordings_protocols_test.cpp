// Cyclic and relaxation recordings through the whole chain: tetragel synth's writer, the
// importer, the analysis; the metrics against the laws the simulator was given.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>

#include "orchestrator/recordings/analysis/analysis.h"
#include "orchestrator/recordings/import.h"
#include "orchestrator/recordings/synth/synthesizer.h"

namespace tetragel::recordings {
namespace {

namespace fs = std::filesystem;

class ProtocolsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("tetragel_protocols_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  SetAnalysis make_and_analyse(const SynthOptions& options) {
    write_synthetic_set(*make_paper_truth(), options, dir_);
    return analyse_set(read_recording_set(dir_, "protocols"), AnalysisOptions{});
  }
  fs::path dir_;
};

TEST_F(ProtocolsTest, CyclicHysteresisAndResidualStrain) {
  SynthOptions options;
  options.rates_mm_s = {0.5, 3.0};
  options.replicates = 8;
  options.protocol = {ProtocolKind::kCyclic, 0.3, std::nullopt};
  options.unloading = {0.3, 2.0};  // residual strain 0.3 * 0.3 = 0.09, quadratic unloading
  const SetAnalysis analysis = make_and_analyse(options);
  ASSERT_EQ(analysis.groups.size(), 2u);
  for (const RateGroup& g : analysis.groups) {
    EXPECT_EQ(g.members.size(), 8u);
    EXPECT_NEAR(g.max_strain.mean, 0.3, 0.003) << g.rate_mm_s;
    // The zero of the fitted unloading foot; the replicate mean's scatter is ~0.001.
    EXPECT_NEAR(g.residual_strain.mean, 0.09, 0.004) << g.rate_mm_s;
    // Quadratic unloading returns F_p (H_max - H_r) / 3 of the loading work W_l:
    // loss ratio = 1 - F_p (H_max - H_r) / (3 W_l), a few tenths here.
    EXPECT_GT(g.loss_ratio.mean, 0.3);
    EXPECT_LT(g.loss_ratio.mean, 0.5);
  }
}

TEST_F(ProtocolsTest, RelaxationTimesAgainstTheStretchedExponential) {
  SynthOptions options;
  options.rates_mm_s = {0.5};
  options.replicates = 3;
  options.protocol = {ProtocolKind::kRelaxation, 0.3, 60.0};
  options.relaxation = {0.45, 15.0, 0.6};
  const SetAnalysis analysis = make_and_analyse(options);
  ASSERT_EQ(analysis.groups.size(), 1u);
  const RateGroup& g = analysis.groups[0];
  ASSERT_EQ(g.members.size(), 3u);
  // F/F0 = c + (1 - c) exp(-(t/tau)^beta) over a hold T: F_end/F0 = c + (1 - c) e^{-(T/tau)^beta},
  // and the q-drop time solves exp(-(t/tau)^beta) = 1 - q (1 - e^{-(T/tau)^beta}).
  const double c = 0.45, tau = 15.0, beta = 0.6, hold = 60.0;
  const double tail = std::exp(-std::pow(hold / tau, beta));
  const auto drop = [&](double q) {
    return tau * std::pow(-std::log(1.0 - q * (1.0 - tail)), 1.0 / beta);
  };
  EXPECT_NEAR(g.final_ratio.mean, c + (1.0 - c) * tail, 0.005);
  // The hold starts within a few samples of the true one; F(t0) is the mean over its first 0.01 %.
  EXPECT_NEAR(g.t50_s.mean, drop(0.5), 0.05 * drop(0.5));
  EXPECT_NEAR(g.t80_s.mean, drop(0.8), 0.05 * drop(0.8));
  EXPECT_NEAR(g.stretched_tau_s.mean, tau, 0.05 * tau);
  EXPECT_NEAR(g.stretched_beta.mean, beta, 0.02);
  for (std::size_t i : g.members) {
    const auto& r = *analysis.recordings[i].relaxation;
    EXPECT_NEAR(r.hold_duration_s, hold, 0.01);
    ASSERT_TRUE(r.two_term.has_value());
    EXPECT_LT(r.two_term->rmse, 0.01);
  }
}

}  // namespace
}  // namespace tetragel::recordings
