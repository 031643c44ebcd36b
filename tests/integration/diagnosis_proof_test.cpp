// The diagnosis proof, small version (issue 8 §4; docs/diagnosis-proof.md): the harness
// scripts/prove_diagnosis.py --plan small runs real solver campaigns (the small coarse bead;
// a model at 100 mm/s, and truths at 0.3, 3 and 30 mm/s by rate-time similarity, 3 beads per
// rate, one with hidden drainage), synthesises recording sets from them with tetragel synth (one
// with the instrument's frame compliance added), and diagnoses each with tetragel diagnose
// --quasi-static, which never sees the label. 24 solver runs of ~15 s.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "tests/support/process.h"

namespace tetragel {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;

class DiagnosisProof : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = fs::temp_directory_path() / ("tetragel_proof_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    const test::Exit e = test::run_in(
        TETRAGEL_SOURCE_DIR,
        {"/usr/bin/python3", std::string(TETRAGEL_SOURCE_DIR) + "/scripts/prove_diagnosis.py",
         "--plan", "small", "--db", (dir_ / "tetragel.db").string(), "--bin",
         std::string(TETRAGEL_BINARY_DIR) + "/bin", "--workers", "2"});
    ASSERT_EQ(e.code, 0) << e.out << e.err;
    summary_ = Json::parse(test::read_text(dir_ / "proof.json"));
  }
  static void TearDownTestSuite() {
    if (!::testing::UnitTest::GetInstance()->Failed()) fs::remove_all(dir_);
  }
  static const Json& set(const std::string& name) { return summary_.at("sets").at(name); }

  static fs::path dir_;
  static Json summary_;
};

fs::path DiagnosisProof::dir_;
Json DiagnosisProof::summary_;

TEST_F(DiagnosisProof, NoHiddenMechanismIsNamedNone) {
  const Json& s = set("none");
  EXPECT_EQ(s.at("named"), "none") << s.dump();
  EXPECT_EQ(summary_.at("false_on_none"), 0);
  // Nothing to improve: after equals before.
  EXPECT_DOUBLE_EQ(s.at("after_relative").get<double>(), s.at("before_relative").get<double>());
}

TEST_F(DiagnosisProof, HiddenDrainageIsNotMistakenForAnotherMechanism) {
  // The drag stiffens the fast rates (measured when this was written: F_sim/F_rec 1.03, 0.88,
  // 0.72 at 0.3, 3, 30 mm/s), but three beads per rate do not make that significant, and the
  // diagnosis says `none` (the full plan, 8 beads per rate, is docs/diagnosis-proof.md). What
  // must hold whatever the beads: nothing but drainage (alone, or tied with viscoelastic bonds,
  // which one bead size cannot tell apart) is named, and a named fit improves held out.
  const Json& s = set("drainage");
  const std::string named = s.at("named").get<std::string>();
  EXPECT_TRUE(named == "none" || named == "drainage" || named == "drainage|viscoelastic" ||
              named == "viscoelastic|drainage")
      << s.dump();
  if (named != "none") {
    EXPECT_LT(s.at("after_relative").get<double>(), s.at("before_relative").get<double>())
        << s.dump();
  }
}

TEST_F(DiagnosisProof, FrameComplianceIsNamedAndTheHeldOutFitImproves) {
  // k_c = 500 N/m: F / k_c reaches ~0.1 strain at the small bead's peak force; measured when this
  // was written: Delta 13.8 over none, held-out RMSLE 0.45 -> 0.22 (relative).
  const Json& s = set("compliance");
  EXPECT_EQ(s.at("named"), "compliance") << s.dump();
  EXPECT_LE(s.at("after_relative").get<double>(), 0.7 * s.at("before_relative").get<double>())
      << s.dump();
}

TEST_F(DiagnosisProof, TheReportFolderHoldsAVerificationCampaignForASolverMechanism) {
  const fs::path reports = dir_ / "reports";
  for (const std::string name : {"none", "drainage", "compliance"}) {
    EXPECT_TRUE(fs::exists(reports / name / "report.json")) << name;
    EXPECT_TRUE(fs::exists(reports / name / "report.md")) << name;
  }
  // Compliance is an instrument effect: no solver run switches it on.
  EXPECT_FALSE(fs::exists(reports / "compliance" / "verify-compliance.json"));
  const fs::path verify = reports / "drainage" / "verify-drainage.json";
  if (set("drainage").at("named").get<std::string>() == "none") {
    EXPECT_FALSE(fs::exists(verify));
    return;
  }
  ASSERT_TRUE(fs::exists(verify));
  const Json v = Json::parse(test::read_text(verify));
  EXPECT_EQ(v.at("kind"), "validation");
  EXPECT_EQ(v.at("validation").at("recordings"), "proof-drainage");
  EXPECT_TRUE(v.at("run").at("mechanisms").contains("drainage")) << v.dump();
  EXPECT_EQ(v.at("simulated_rate_mm_s"), 100);
}

}  // namespace
}  // namespace tetragel
