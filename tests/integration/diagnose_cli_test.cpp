// tetragel diagnose end to end, with a real solver process, a real campaign database and
// recordings synthesised (tetragel synth --truth csv) from that campaign's own result:
//   (a) recordings of the same curve -> "mechanism": "none", nothing located;
//   (b) recordings of the curve with every force x 1.3 -> located over the strain range,
//       pattern "uniform factor", F_sim / F_rec ~ 1/1.3, report.json and report.md written; not
//       named, since one rate leaves nothing to hold out (leave-one-rate-out);
//   (c) the same with --holdout none: named in sample, every candidate in the evidence table,
//       RMSLE before and after for the one rate, "after_source": "surrogate".
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "tests/support/process.h"

namespace tetragel {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;

const fs::path kBin = fs::path(TETRAGEL_BINARY_DIR) / "bin";

using test::Exit;
using test::read_text;

class DiagnoseCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = fs::temp_directory_path() / ("tetragel_diagnose_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    std::ofstream(dir_ / "sim.json") << R"({
  "name": "sim", "kind": "ensemble",
  "run": {"preset": "small", "lambda": 2, "diameter_ratio": 0.6,
          "protocol": {"kind": "monotonic", "rate_mm_s": 100, "max_strain": 0.5}},
  "seeds": {"count": 1, "first": 1}
})";
    Exit e = tetragel({"run", (dir_ / "sim.json").string(), "--workers", "1", "--quiet"});
    ASSERT_EQ(e.code, 0) << e.out << e.err;
    fs::path result;
    for (const auto& f : fs::recursive_directory_iterator(dir_)) {
      if (f.path().extension() == ".h5") result = f.path();
    }
    ASSERT_FALSE(result.empty());
    // The truth curves: the realisation's loading curve as compression [mm] and force [N],
    // once as it is and once with every force x 1.3.
    e = run({"/usr/bin/python3", "-c", R"PY(
import json, sys
import h5py
with h5py.File(sys.argv[1], "r") as f:
    strain, force = f["curve/strain"][:], f["curve/force"][:]
    height = json.loads(f.attrs["derived"])["initial_height"] * 1e3
for name, scale in (("same.csv", 1.0), ("scaled.csv", 1.3)):
    with open(sys.argv[2] + "/" + name, "w") as out:
        out.write("compression (mm),force (N)\n")
        for e, F in zip(strain, force):
            out.write("%.9g,%.9g\n" % (e * height, F * scale))
print("%.9g" % height)
)PY",
             result.string(), dir_.string()});
    ASSERT_EQ(e.code, 0) << e.err;
    const std::string height = e.out.substr(0, e.out.find('\n'));
    // "rates": the same curve recorded at three rates (a rate-independent truth), for
    // --quasi-static.
    for (const std::string set : {"same", "scaled", "rates"}) {
      const std::string truth = set == "rates" ? "same" : set;
      std::vector<std::string> argv = {(kBin / "tetragel").string(),
                                       "synth",
                                       "--out",
                                       (dir_ / set).string(),
                                       "--truth",
                                       "csv",
                                       "--truth-file",
                                       (dir_ / (truth + ".csv")).string(),
                                       "--truth-diameter",
                                       height,
                                       "--diameter",
                                       height,
                                       "--diameter-sd",
                                       "0",
                                       "--rates"};
      if (set == "rates") {
        argv.insert(argv.end(), {"25", "50", "100"});
      } else {
        argv.push_back("100");
      }
      argv.insert(argv.end(),
                  {"--replicates", "5", "--cv", "0.05", "--max-strain", "0.5", "--seed", "7",
                   // As in calibration_test: 100 mm/s needs a fast sample rate, the
                   // small bead's mN forces a finer load cell than the paper's.
                   "--sample-rate", "50000", "--start-height", "1.4", "--force-resolution",
                   "0.0001", "--force-offset-sd", "0.0002", "--force-noise", "0.00003"});
      e = run(argv);
      ASSERT_EQ(e.code, 0) << e.out << e.err;
      e = tetragel({"recordings", "import", (dir_ / set).string(), "--name", set});
      ASSERT_EQ(e.code, 0) << e.out << e.err;
    }
  }
  static void TearDownTestSuite() {
    if (!::testing::UnitTest::GetInstance()->Failed()) fs::remove_all(dir_);
  }

  static Exit run(std::vector<std::string> argv) { return test::run_in(dir_, std::move(argv)); }
  static Exit tetragel(std::vector<std::string> args) {
    args.insert(args.begin(), (kBin / "tetragel").string());
    args.insert(args.end(), {"--db", (dir_ / "tetragel.db").string()});
    return run(args);
  }

  static fs::path dir_;
};

fs::path DiagnoseCli::dir_;

TEST_F(DiagnoseCli, SameCurveGivesNone) {
  const Exit e =
      tetragel({"diagnose", "--campaign", "sim", "--recordings", "same", "--format", "json"});
  ASSERT_EQ(e.code, 0) << e.out << e.err;
  const Json j = Json::parse(e.out);
  EXPECT_EQ(j.at("mechanism"), "none") << j.at("groups").dump();
  EXPECT_FALSE(j.at("named").get<bool>());
  EXPECT_TRUE(j.at("located").empty());
  ASSERT_EQ(j.at("groups").size(), 1u);
  const Json& g = j.at("groups").at(0);
  EXPECT_EQ(g.at("n_sim"), 1);
  EXPECT_EQ(g.at("n_rec"), 5);
  EXPECT_TRUE(g.at("recordings_scatter_only").get<bool>());
  EXPECT_GE(g.at("points").get<int>(), 60);
  // The model matches its own recordings to within a few per cent on average.
  EXPECT_LT(std::abs(g.at("mean_log_ratio").get<double>()), 0.06);
}

TEST_F(DiagnoseCli, ScaledRecordingsAreLocatedAsAUniformFactor) {
  const fs::path report = dir_ / "report";
  Exit e = tetragel({"diagnose", "--campaign", "sim", "--recordings", "scaled", "--format", "json",
                     "--report", report.string()});
  ASSERT_EQ(e.code, 0) << e.out << e.err;
  const Json j = Json::parse(e.out);
  EXPECT_TRUE(j.at("mechanism").is_null());
  EXPECT_FALSE(j.at("named").get<bool>());
  EXPECT_NE(j.at("naming").get<std::string>().find("two or more rates"), std::string::npos)
      << j.at("naming");
  ASSERT_FALSE(j.at("located").empty()) << j.at("groups").dump();
  double covered = 0.0;
  for (const Json& l : j.at("located")) {
    EXPECT_EQ(l.at("pattern"), "uniform factor") << l.dump();
    EXPECT_EQ(l.at("protocol"), "monotonic");
    EXPECT_EQ(l.at("phase"), "loading");
    EXPECT_NEAR(l.at("rate").get<double>(), 100.0, 1e-9);
    EXPECT_NEAR(l.at("mean_ratio").get<double>(), 1.0 / 1.3, 0.05) << l.dump();
    covered += l.at("window").at(1).get<double>() - l.at("window").at(0).get<double>();
  }
  // Located over most of the compared strain range (0.02 to the end of the shorter side).
  const Json& g = j.at("groups").at(0);
  const double range = g.at("strain").back().get<double>() - g.at("strain").front().get<double>();
  EXPECT_GT(covered, 0.7 * range) << g.at("windows").dump();
  EXPECT_EQ(g.at("extent"), "throughout");
  // The report folder: the same JSON, and the Markdown in plain words; no temporary files left.
  EXPECT_EQ(Json::parse(read_text(report / "report.json")), j);
  const std::string md = read_text(report / "report.md");
  EXPECT_NE(md.find("stiffer than the model"), std::string::npos) << md;
  EXPECT_NE(md.find("not named: leave-one-rate-out needs two or more rates"), std::string::npos)
      << md;
  std::size_t files = 0;
  for ([[maybe_unused]] const auto& f : fs::directory_iterator(report)) ++files;
  EXPECT_EQ(files, 2u);

  e = tetragel({"diagnose", "--campaign", "sim", "--recordings", "scaled"});
  ASSERT_EQ(e.code, 0) << e.err;
  EXPECT_NE(e.out.find("% stiffer than the model at every strain"), std::string::npos) << e.out;
  EXPECT_NE(e.out.find("[uniform factor]"), std::string::npos) << e.out;
}

TEST_F(DiagnoseCli, HoldoutNoneNamesInSample) {
  const Exit e = tetragel({"diagnose", "--campaign", "sim", "--recordings", "scaled", "--format",
                           "json", "--holdout", "none"});
  ASSERT_EQ(e.code, 0) << e.out << e.err;
  const Json j = Json::parse(e.out);
  EXPECT_TRUE(j.at("named").get<bool>()) << j.at("naming");
  EXPECT_TRUE(j.at("mechanism").is_string());
  EXPECT_EQ(j.at("evidence").size(), 7u);
  ASSERT_EQ(j.at("rmsle_before").size(), 1u);
  ASSERT_EQ(j.at("rmsle_after").size(), 1u);
  EXPECT_NEAR(j.at("rmsle_before").at(0).at("rate").get<double>(), 100.0, 1e-9);
  // Before: the model against recordings 1.3 x its force, |ln 1.3| = 0.26 on average.
  EXPECT_NEAR(j.at("rmsle_before").at(0).at("relative").get<double>(), std::log(1.3), 0.08);
  EXPECT_EQ(j.at("after_source"), "surrogate");
  EXPECT_EQ(j.at("name_rule").at("holdout"), "none");
  const Exit bad =
      tetragel({"diagnose", "--campaign", "sim", "--recordings", "scaled", "--holdout", "batch"});
  EXPECT_EQ(bad.code, 2) << bad.out << bad.err;
}

TEST_F(DiagnoseCli, QuasiStaticComparesTheOneSimulatedRateWithEveryRecordedRate) {
  // Without it only the campaign's own rate is compared.
  Exit e = tetragel({"diagnose", "--campaign", "sim", "--recordings", "rates", "--format", "json"});
  ASSERT_EQ(e.code, 0) << e.out << e.err;
  Json j = Json::parse(e.out);
  ASSERT_EQ(j.at("groups").size(), 1u);
  EXPECT_EQ(j.at("not_compared").size(), 2u) << j.at("not_compared").dump();
  EXPECT_FALSE(j.at("named").get<bool>());
  e = tetragel({"diagnose", "--campaign", "sim", "--recordings", "rates", "--format", "json",
                "--quasi-static"});
  ASSERT_EQ(e.code, 0) << e.out << e.err;
  j = Json::parse(e.out);
  ASSERT_EQ(j.at("groups").size(), 3u) << j.at("not_compared").dump();
  std::vector<double> rates;
  for (const Json& g : j.at("groups")) {
    rates.push_back(g.at("rate").get<double>());
    EXPECT_EQ(g.at("n_sim"), 1);
    EXPECT_LT(std::abs(g.at("mean_log_ratio").get<double>()), 0.06) << g.dump();
  }
  std::sort(rates.begin(), rates.end());
  EXPECT_EQ(rates, (std::vector<double>{25.0, 50.0, 100.0}));
  // Three rates: leave-one-rate-out names, and the same curve at every rate is "none".
  EXPECT_TRUE(j.at("named").get<bool>()) << j.at("naming");
  EXPECT_EQ(j.at("mechanism"), "none") << j.at("verdict");
  EXPECT_EQ(j.at("rmsle_before").size(), 3u);
}

TEST_F(DiagnoseCli, UnknownRecordingSetIsAUsageError) {
  const Exit e = tetragel({"diagnose", "--campaign", "sim", "--recordings", "nosuchset"});
  EXPECT_EQ(e.code, 2) << e.out << e.err;
  EXPECT_NE(e.err.find("nosuchset"), std::string::npos) << e.err;
}

}  // namespace
}  // namespace tetragel
