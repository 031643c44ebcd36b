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

// One test: gtest_discover_tests runs every TEST of a file as its own process, so a fixture
// would run the whole harness once per test.
TEST(DiagnosisProof, SmallPlanNamesWhatItCanAndNothingFalse) {
  const fs::path dir = fs::temp_directory_path() / ("tetragel_proof_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  // The harness's output goes to dir/out.txt and dir/err.txt, not into the source tree (the
  // script finds the project from its own path).
  const test::Exit e = test::run_in(
      dir, {"/usr/bin/python3", std::string(TETRAGEL_SOURCE_DIR) + "/scripts/prove_diagnosis.py",
            "--plan", "small", "--db", (dir / "tetragel.db").string(), "--bin",
            std::string(TETRAGEL_BINARY_DIR) + "/bin", "--workers", "2"});
  ASSERT_EQ(e.code, 0) << e.out << e.err;
  const Json summary = Json::parse(test::read_text(dir / "proof.json"));
  const auto set = [&](const std::string& name) -> const Json& {
    return summary.at("sets").at(name);
  };

  {
    SCOPED_TRACE("no hidden mechanism: none, and nothing to improve");
    const Json& s = set("none");
    EXPECT_EQ(s.at("named"), "none") << s.dump();
    EXPECT_EQ(summary.at("false_on_none"), 0);
    EXPECT_DOUBLE_EQ(s.at("after_relative").get<double>(), s.at("before_relative").get<double>());
    // The model is exact here, so what it leaves is the scatter floor (docs/diagnose.md, Step 4;
    // measured when this was written: 0.273 against a floor of 0.232).
    const double floor = s.at("floor_relative").get<double>();
    EXPECT_GT(s.at("before_relative").get<double>(), 0.5 * floor) << s.dump();
    EXPECT_LT(s.at("before_relative").get<double>(), 2.0 * floor) << s.dump();
  }
  {
    // The drag stiffens the fast rates (measured when this was written: F_sim/F_rec 1.03, 0.88,
    // 0.72 at 0.3, 3, 30 mm/s), but three beads per rate do not make that significant, and the
    // diagnosis says `none` (the full plan, 8 beads per rate: docs/diagnosis-proof.md). What
    // must hold whatever the beads: nothing but drainage (alone, or tied with viscoelastic
    // bonds, which one bead size cannot tell apart) is named, and a named fit improves.
    SCOPED_TRACE("hidden drainage: not mistaken for another mechanism");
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
  {
    // k_c = 500 N/m: F / k_c reaches ~0.1 strain at the small bead's peak force; measured when
    // this was written: Delta 13.8 over none, held-out RMSLE 0.45 -> 0.22 (relative).
    SCOPED_TRACE("frame compliance: named, the held-out fit improves");
    const Json& s = set("compliance");
    EXPECT_EQ(s.at("named"), "compliance") << s.dump();
    EXPECT_LE(s.at("after_relative").get<double>(), 0.7 * s.at("before_relative").get<double>())
        << s.dump();
  }
  {
    // The solver's time-scale check (docs/mechanisms.md §3) reaches the harness from the store.
    // The drainage truth runs at 3.3-333 x its real rates: alpha k = 1.7e-12 m^2 and more, a
    // Biot half-time of ~0.1 ms or less against a wave time of ~0.1 ms, so no realisation is
    // resolved; the none truth has no mechanism and no check.
    SCOPED_TRACE("the time-scale check of the truths");
    const Json& ts = set("drainage").at("time_scale");
    EXPECT_EQ(ts.at("checked"), 9) << ts.dump();
    EXPECT_EQ(ts.at("unresolved"), 9) << ts.dump();
    EXPECT_LT(ts.at("min_wave_times").get<double>(), 1.0) << ts.dump();
    EXPECT_EQ(set("none").at("time_scale").at("checked"), 0);
  }
  {
    SCOPED_TRACE("the report folders");
    const fs::path reports = dir / "reports";
    for (const std::string name : {"none", "drainage", "compliance"}) {
      EXPECT_TRUE(fs::exists(reports / name / "report.json")) << name;
      EXPECT_TRUE(fs::exists(reports / name / "report.md")) << name;
    }
    // Compliance is an instrument effect: no solver run switches it on.
    EXPECT_FALSE(fs::exists(reports / "compliance" / "verify-compliance.json"));
    const fs::path verify = reports / "drainage" / "verify-drainage.json";
    if (set("drainage").at("named").get<std::string>() == "none") {
      EXPECT_FALSE(fs::exists(verify));
    } else {
      ASSERT_TRUE(fs::exists(verify));
      const Json v = Json::parse(test::read_text(verify));
      EXPECT_EQ(v.at("kind"), "validation");
      EXPECT_EQ(v.at("validation").at("recordings"), "proof-drainage");
      EXPECT_TRUE(v.at("run").at("mechanisms").contains("drainage")) << v.dump();
      EXPECT_EQ(v.at("simulated_rate_mm_s"), 100);
    }
  }
  if (!::testing::Test::HasFailure()) fs::remove_all(dir);
}

}  // namespace
}  // namespace tetragel
