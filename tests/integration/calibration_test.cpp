// Calibration and validation campaigns end to end, with real solver processes and real SQLite
// files: recordings are synthesised (tetragel synth) from a solver run of a small bead with
// known h11 and s_max; a calibration over those two parameters runs its stages against them;
// killing it (kill -9) in the middle of an optimisation batch and running it again must give
// exactly the points and objectives of an uninterrupted run; a validation campaign against the
// same recordings reports its RMSLE per rate.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <sstream>
#include <thread>
#include <utility>
#include <vector>

#include "tests/support/process.h"
#include "tests/support/sqlite_query.h"
#include "tests/support/truth_curve.h"

namespace tetragel {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;
using namespace std::chrono_literals;

const fs::path kBin = fs::path(TETRAGEL_BINARY_DIR) / "bin";

using test::Exit;
using test::read_text;
using test::spawn;
using test::wait_for;

// A count from a database another process is writing; -1 when it cannot be read.
std::int64_t count_in(const fs::path& db, const std::string& sql) {
  const std::optional<double> n = test::query_number(db, sql);
  return n ? static_cast<std::int64_t>(*n) : -1;
}

constexpr double kTrueH11 = 233.0, kTrueSmax = 2.10;

class CalibrationCampaign : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = fs::temp_directory_path() / ("tetragel_calibration_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    // The truth: one solver run with known parameters, turned into 3 recordings at 100 mm/s.
    Json truth = Json::parse(R"({"preset": "small", "lambda": 2, "diameter_ratio": 0.6,
      "protocol": {"kind": "monotonic", "rate_mm_s": 100, "max_strain": 0.5}})");
    truth["overrides"]["cohesion"] = {{"h11", kTrueH11}, {"s_max", kTrueSmax}};
    make_recordings("truth", truth, dir_ / "recordings");
  }
  // One solver run of `truth` (seed 1) as 3 synthetic recordings at 100 mm/s in `out`.
  static void make_recordings(const std::string& name, const Json& truth, const fs::path& out) {
    std::ofstream(dir_ / (name + ".json")) << truth.dump(2);
    const fs::path h5 = dir_ / (name + ".h5");
    ASSERT_EQ(
        run({(kBin / "tetragel-solver").string(), "run", "--config",
             (dir_ / (name + ".json")).string(), "--seed", "1", "--out", h5.string(), "--quiet"})
            .code,
        0);
    synthesise(name, out, {"100"});
  }
  // The run `name` (dir_/name.h5) as 3 synthetic recordings at each of `rates` [mm/s] in `out`.
  static void synthesise(const std::string& name, const fs::path& out,
                         const std::vector<std::string>& rates) {
    const fs::path h5 = dir_ / (name + ".h5"), csv_file = dir_ / (name + ".csv");
    const Exit csv = test::write_truth_curve(dir_, h5, csv_file);
    ASSERT_EQ(csv.code, 0) << csv.err;
    const std::string height = csv.out.substr(0, csv.out.find('\n'));
    // The small bead's truth and instrument (0.1 mN resolution, 0.2 mN offset: 10x finer than
    // the paper's), three replicates.
    std::vector<std::string> argv = {(kBin / "tetragel").string(), "synth", "--out", out.string()};
    std::vector<std::pair<std::string, std::string>> options =
        test::small_bead_synth_options(csv_file, height);
    options.emplace_back("--replicates", "3");
    for (const auto& [flag, value] : options) argv.insert(argv.end(), {flag, value});
    argv.push_back("--rates");
    argv.insert(argv.end(), rates.begin(), rates.end());
    const Exit synth = run(argv);
    ASSERT_EQ(synth.code, 0) << synth.out << synth.err;
  }
  static void TearDownTestSuite() {
    if (!::testing::UnitTest::GetInstance()->Failed()) fs::remove_all(dir_);
  }

  static Exit run(std::vector<std::string> argv) { return test::run_in(dir_, std::move(argv)); }
  // tetragel with a database of its own in dir_/<name>/ (results beside it).
  static Exit tetragel(const std::string& name, std::vector<std::string> args) {
    args.insert(args.begin(), (kBin / "tetragel").string());
    args.insert(args.end(), {"--db", db(name).string()});
    return run(args);
  }
  static fs::path db(const std::string& name) { return dir_ / name / "tetragel.db"; }
  static void import_recordings(const std::string& name) {
    fs::create_directories(dir_ / name);
    const Exit e =
        tetragel(name, {"recordings", "import", (dir_ / "recordings").string(), "--name", "truth"});
    ASSERT_EQ(e.code, 0) << e.out << e.err;
  }
  // h11 and s_max against the 100 mm/s recordings. The runs go to 40 % strain and at 200 mm/s
  // (time_scale 2: no mechanism, so only the wall speed changes), to save the suite's time: the
  // calibration runs twice, uninterrupted and killed.
  static fs::path calibration_file() {
    const fs::path path = dir_ / "calibration.json";
    std::ofstream(path) << R"({
  "name": "calib", "kind": "calibration", "simulated_rate_mm_s": 200,
  "run": {"preset": "small", "lambda": 2, "diameter_ratio": 0.6,
          "protocol": {"kind": "monotonic", "rate_mm_s": 100, "max_strain": 0.4}},
  "seeds": {"count": 1},
  "calibration": {
    "parameters": {"h11": [100, 500], "s_max": [2.04, 2.16]},
    "target": {"recordings": "truth", "rate_mm_s": 100},
    "objective": {"form": "log1p", "window": [0.10, 0.40]},
    "screening": "none", "initial_points": 3,
    "batch_size": 2, "min_iterations": 2, "max_iterations": 2, "seed": 1
  }
})";
    return path;
  }

  static fs::path dir_;
};

fs::path CalibrationCampaign::dir_;

TEST_F(CalibrationCampaign, RunsItsStagesAndResumesToTheSameResult) {
  import_recordings("a");
  import_recordings("b");
  const fs::path file = calibration_file();

  // Uninterrupted.
  Exit e = tetragel("a", {"run", file.string(), "--workers", "2", "--quiet"});
  ASSERT_EQ(e.code, 0) << e.out << e.err;
  e = tetragel("a", {"query", "calibration", "--campaign", "calib", "--format", "json"});
  ASSERT_EQ(e.code, 0) << e.err;
  const Json a = Json::parse(e.out);
  EXPECT_TRUE(a.at("finished").get<bool>());
  ASSERT_FALSE(a.at("best").is_null());
  // Recovery of h11 and s_max to a tolerance is NOT asserted here (scripts/recovery.sh shows it
  // with 3-seed ensembles per point): at this bead size one realisation's curve is
  // ragged (single contacts forming and breaking), and near-identical parameter sets differ by
  // 0.02-0.04 in the log1p objective (0.3-0.5 relative) -- as much as the whole parameter box
  // changes it -- while the truth's own parameters and seed give 0.008. Identification needs
  // ensembles per point at a finer resolution (docs/calibration.md, "What a calibration can
  // resolve"). What is asserted: the stages ran to the stopping rule, every point has its
  // objective or its recorded failure, and an interrupted calibration ends exactly where an
  // uninterrupted one does.
  for (const Json& p : a.at("points")) {
    EXPECT_NE(p.at("status"), "pending") << p.dump();
    EXPECT_EQ(p.at("objective").is_null(), p.at("status") == "failed") << p.dump();
    if (p.at("status") == "failed") {
      EXPECT_EQ(p.at("done"), 0) << p.dump();
    }
  }
  EXPECT_EQ(a.at("iterations").size(), 2u);
  EXPECT_EQ(a.at("stage"), "max_iterations");
  EXPECT_EQ(a.at("points").size(), 3u + 2u * a.at("iterations").size());
  // What the calibration claims to know must not exclude the truth (identify.h): the
  // indistinguishable region's interval of each parameter holds its true value.
  ASSERT_FALSE(a.at("identifiability").is_null()) << a.dump();
  for (const Json& p : a.at("identifiability").at("parameters")) {
    const double truth = p.at("name") == "h11" ? kTrueH11 : kTrueSmax;
    EXPECT_LE(p.at("interval").at(0).get<double>(), truth) << p.dump();
    EXPECT_GE(p.at("interval").at(1).get<double>(), truth) << p.dump();
  }

  // Killed with kill -9 while an optimisation batch runs, then resumed.
  const fs::path b_db = db("b");
  const pid_t pid = spawn({(kBin / "tetragel").string(), "run", file.string(), "--workers", "2",
                           "--quiet", "--db", b_db.string()},
                          dir_ / "b.out", dir_ / "b.err");
  bool killed_mid_batch = false;
  for (int i = 0; i < 3000; ++i) {
    std::this_thread::sleep_for(100ms);
    if (count_in(b_db, "SELECT count(*) FROM calibration_points WHERE iteration = 1") > 0 &&
        count_in(b_db, "SELECT count(*) FROM jobs WHERE state = 'running'") > 0) {
      ::kill(pid, SIGKILL);
      killed_mid_batch = true;
      break;
    }
    int status = 0;
    if (::waitpid(pid, &status, WNOHANG) == pid) break;  // ended before: the test would be void
  }
  ASSERT_TRUE(killed_mid_batch) << read_text(dir_ / "b.err");
  EXPECT_EQ(wait_for(pid), 128 + SIGKILL);
  e = tetragel("b", {"run", "--campaign", "calib", "--workers", "2", "--quiet"});
  ASSERT_EQ(e.code, 0) << e.out << e.err;
  e = tetragel("b", {"query", "calibration", "--campaign", "calib", "--format", "json"});
  ASSERT_EQ(e.code, 0) << e.err;
  const Json b = Json::parse(e.out);
  ASSERT_EQ(b.at("points").size(), a.at("points").size());
  for (std::size_t i = 0; i < a.at("points").size(); ++i) {
    const Json& pa = a.at("points").at(i);
    const Json& pb = b.at("points").at(i);
    EXPECT_EQ(pa.at("parameters"), pb.at("parameters")) << i;
    EXPECT_EQ(pa.at("objective"), pb.at("objective")) << i;
    EXPECT_EQ(pa.at("status"), pb.at("status")) << i;
  }
  EXPECT_EQ(a.at("best"), b.at("best"));
  EXPECT_EQ(a.at("identifiability"), b.at("identifiability"));
  EXPECT_EQ(a.at("stage"), b.at("stage"));
  // Every realisation ran to a result once (the killed attempts were lost, not done): one done
  // job per point that did not fail.
  std::int64_t evaluated = 0;
  for (const Json& p : b.at("points")) evaluated += p.at("status") == "evaluated";
  EXPECT_EQ(count_in(b_db, "SELECT count(*) FROM jobs WHERE state = 'done'"), evaluated);
  EXPECT_EQ(count_in(b_db, "SELECT count(*) FROM attempts WHERE outcome = 'succeeded'"), evaluated);

  e = tetragel("a", {"query", "calibration", "--campaign", "calib"});
  EXPECT_EQ(e.code, 0) << e.err;
  EXPECT_NE(e.out.find("best: objective"), std::string::npos) << e.out;
  e = tetragel("a", {"plot", "--campaign", "calib", "--kind", "calibration"});
  ASSERT_EQ(e.code, 0) << e.out << e.err;
  EXPECT_EQ(read_text(dir_ / "a" / "calib" / "calibration.png").substr(0, 4), "\x89PNG");
}

// A mechanism's parameter through the same machinery: the truth has a Maxwell element on the
// water-water contacts (stiffness ratio 5, tau 1 s: at 100 mm/s the loading lasts ms, so the
// element acts as a spring) and the calibration searches the ratio in [0, 10]. The solver must
// see each point's ratio (the stored job configs), each point must be a parameter set of its own
// (param_set_id includes the mechanisms), and what the calibration claims to know must not
// exclude the truth.
TEST_F(CalibrationCampaign, CalibratesAMechanismParameterOnTheSolver) {
  Json truth = Json::parse(R"({"preset": "small", "lambda": 2, "diameter_ratio": 0.6,
    "protocol": {"kind": "monotonic", "rate_mm_s": 100, "max_strain": 0.5},
    "mechanisms": {"maxwell": {"stiffness_ratio": 5, "relaxation_time_s": 1,
                               "pairs": ["water-water"]}}})");
  make_recordings("truth-maxwell", truth, dir_ / "recordings-maxwell");
  if (HasFatalFailure()) return;
  fs::create_directories(dir_ / "m");
  Exit e = tetragel(
      "m", {"recordings", "import", (dir_ / "recordings-maxwell").string(), "--name", "maxwell"});
  ASSERT_EQ(e.code, 0) << e.out << e.err;
  const fs::path file = dir_ / "calibration-maxwell.json";
  // The other members of the element as the truth has them; the ratio starts elsewhere, and is
  // searched in log10 over its range of 1.6 decades. The runs go to 40 % strain at 200 mm/s
  // (time_scale 2: tau is halved with the loading time, so the element acts as the truth's).
  std::ofstream(file) << R"({
  "name": "calib-maxwell", "kind": "calibration", "simulated_rate_mm_s": 200,
  "run": {"preset": "small", "lambda": 2, "diameter_ratio": 0.6,
          "protocol": {"kind": "monotonic", "rate_mm_s": 100, "max_strain": 0.4},
          "mechanisms": {"maxwell": {"stiffness_ratio": 1, "relaxation_time_s": 1,
                                     "pairs": ["water-water"]}}},
  "seeds": {"count": 1},
  "calibration": {
    "parameters": {"maxwell.stiffness_ratio": [0.5, 20]},
    "log_scale": ["maxwell.stiffness_ratio"],
    "target": {"recordings": "maxwell", "rate_mm_s": 100, "diameter_mm": [1.0, 1.6]},
    "objective": {"form": "log1p", "window": [0.10, 0.40]},
    "screening": "none", "initial_points": 3,
    "batch_size": 2, "min_iterations": 1, "max_iterations": 1, "seed": 1
  }
})";
  // One worker: ctest -j2 starts this suite beside the proof's (COST), both CPU-bound.
  e = tetragel("m", {"run", file.string(), "--workers", "1", "--quiet"});
  ASSERT_EQ(e.code, 0) << e.out << e.err;
  e = tetragel("m", {"query", "calibration", "--campaign", "calib-maxwell", "--format", "json"});
  ASSERT_EQ(e.code, 0) << e.err;
  const Json q = Json::parse(e.out);
  ASSERT_EQ(q.at("points").size(), 5u) << q.dump();
  const fs::path m_db = db("m");
  // Every point is its own parameter set, and its jobs ran with its ratio.
  EXPECT_EQ(count_in(m_db, "SELECT count(DISTINCT param_set_id) FROM calibration_points"), 5);
  EXPECT_EQ(count_in(m_db,
                     "SELECT count(*) FROM jobs j JOIN calibration_points p "
                     "ON p.param_set_id = j.param_set_id WHERE "
                     "json_extract(j.config_json, '$.mechanisms.maxwell.stiffness_ratio') = "
                     "json_extract(p.parameters_json, '$.\"maxwell.stiffness_ratio\"') AND "
                     "json_extract(j.config_json, '$.mechanisms.maxwell.relaxation_time_s') = 1"),
            5);
  // The solver's time-scale check reached the store for every point: tau ln 2 / 2 = 0.35 s at
  // time_scale 2 against a wave time of ~0.1 ms, resolved by far (docs/mechanisms.md §3).
  EXPECT_EQ(count_in(m_db,
                     "SELECT count(*) FROM result_scalars WHERE name = 'time_scale_wave_times' "
                     "AND value > 1000"),
            5);
  EXPECT_EQ(count_in(m_db,
                     "SELECT count(*) FROM result_scalars WHERE name = 'time_scale_unresolved' "
                     "AND value = 0"),
            5);
  std::set<double> objectives;
  std::vector<double> start;
  for (const Json& p : q.at("points")) {
    ASSERT_EQ(p.at("status"), "evaluated") << p.dump();
    objectives.insert(p.at("objective").get<double>());
    const double ratio = p.at("parameters").at("maxwell.stiffness_ratio").get<double>();
    EXPECT_GE(ratio, 0.5);
    EXPECT_LE(ratio, 20.0);
    if (p.at("stage") == "initial") start.push_back(ratio);
  }
  // The start design in log10: the three strata's log-centres, 0.5 x 40^(1/6, 1/2, 5/6) (on the
  // linear scale they would be 3.75, 10.25 and 16.75).
  std::sort(start.begin(), start.end());
  ASSERT_EQ(start.size(), 3u);
  for (std::size_t i = 0; i < 3; ++i)
    EXPECT_NEAR(start[i], 0.5 * std::pow(40.0, (2.0 * static_cast<double>(i) + 1.0) / 6.0), 1e-9)
        << i;
  EXPECT_EQ(objectives.size(), 5u);  // the ratio changes the curve
  // The best point is ready to paste: its mechanisms with the calibrated ratio.
  const Json& best = q.at("best");
  ASSERT_FALSE(best.is_null());
  EXPECT_EQ(best.at("mechanisms").at("maxwell").at("stiffness_ratio"),
            best.at("parameters").at("maxwell.stiffness_ratio"));
  EXPECT_EQ(best.at("mechanisms").at("maxwell").at("pairs"), Json::parse(R"(["water-water"])"));
  ASSERT_FALSE(q.at("identifiability").is_null()) << q.dump();
  const Json& ratio = q.at("identifiability").at("parameters").at(0);
  EXPECT_EQ(ratio.at("scale"), "log");
  EXPECT_EQ(ratio.at("bounds"), Json::parse("[0.5, 20]"));  // natural units, not log10
  // The GP's minimum too, inside the interval (log10 of it would lie in [-0.3, 1.3]).
  EXPECT_GE(ratio.at("model_best").get<double>(), ratio.at("interval").at(0).get<double>());
  EXPECT_LE(ratio.at("model_best").get<double>(), ratio.at("interval").at(1).get<double>());
  EXPECT_LE(ratio.at("interval").at(0).get<double>(), 5.0) << ratio.dump();
  EXPECT_GE(ratio.at("interval").at(1).get<double>(), 5.0) << ratio.dump();
}

// A target at two rates: every point runs at both, its objective is the root mean square of its
// two RMSLEs, and the query gives each rate's target, best curve and RMSLE. The recordings are
// the truth's curve at 100 and 200 mm/s (the same curve: the fit sees the two rates' noise).
// To save the suite's time the runs go to 40 % strain, and the 100 mm/s ones at 200 mm/s
// (time_scale 2: no mechanism, so it only changes the wall speed; still two jobs per point).
TEST_F(CalibrationCampaign, FitsSeveralRatesAtOnce) {
  synthesise("truth", dir_ / "recordings-two-rates", {"100", "200"});
  if (HasFatalFailure()) return;
  fs::create_directories(dir_ / "r");
  Exit e = tetragel(
      "r", {"recordings", "import", (dir_ / "recordings-two-rates").string(), "--name", "two"});
  ASSERT_EQ(e.code, 0) << e.out << e.err;
  const auto write = [&](const fs::path& path, const std::string& rates) {
    std::ofstream(path) << R"({
  "name": "calib-two-rates", "kind": "calibration", "simulated_rate_mm_s": 200,
  "run": {"preset": "small", "lambda": 2, "diameter_ratio": 0.6,
          "protocol": {"kind": "monotonic", "rate_mm_s": 100, "max_strain": 0.4}},
  "seeds": {"count": 1},
  "calibration": {
    "parameters": {"h11": [150, 350]},
    "target": {"recordings": "two", "rates_mm_s": )" +
                               rates + R"(},
    "objective": {"form": "log1p", "window": [0.10, 0.40]},
    "screening": "none", "initial_points": 2,
    "batch_size": 1, "min_iterations": 1, "max_iterations": 1, "seed": 1
  }
})";
  };
  // A rate the recordings do not hold: named, and nothing is submitted.
  const fs::path wrong = dir_ / "calibration-wrong-rate.json";
  write(wrong, "[100, 150]");
  e = tetragel("r", {"submit", wrong.string()});
  EXPECT_EQ(e.code, 2) << e.out << e.err;
  EXPECT_NE(e.err.find("/calibration/target"), std::string::npos) << e.err;
  EXPECT_NE(e.err.find("no analysed monotonic replicate at 150"), std::string::npos) << e.err;
  EXPECT_EQ(count_in(db("r"), "SELECT count(*) FROM campaigns"), 0);

  const fs::path file = dir_ / "calibration-two-rates.json";
  write(file, "[200, 100]");
  e = tetragel("r", {"run", file.string(), "--workers", "1", "--quiet"});
  ASSERT_EQ(e.code, 0) << e.out << e.err;
  // Three points, each at both rates.
  EXPECT_EQ(count_in(db("r"), "SELECT count(*) FROM jobs WHERE rate_mm_s = 100"), 3);
  EXPECT_EQ(count_in(db("r"), "SELECT count(*) FROM jobs WHERE rate_mm_s = 200"), 3);
  e = tetragel("r", {"query", "calibration", "--campaign", "calib-two-rates", "--format", "json"});
  ASSERT_EQ(e.code, 0) << e.err;
  const Json q = Json::parse(e.out);
  EXPECT_EQ(q.at("rates_mm_s"), Json::parse("[100, 200]"));
  ASSERT_EQ(q.at("points").size(), 3u) << q.dump();
  for (const Json& p : q.at("points")) {
    EXPECT_EQ(p.at("status"), "evaluated") << p.dump();
    EXPECT_EQ(p.at("done"), 2) << p.dump();  // one realisation per rate
  }
  ASSERT_EQ(q.at("target_curves").size(), 2u);
  EXPECT_EQ(q.at("target_curves").at(0).at("rate_mm_s"), 100);
  EXPECT_EQ(q.at("target_curves").at(1).at("rate_mm_s"), 200);
  ASSERT_FALSE(q.at("best").is_null());
  const Json& curves = q.at("best_curves");
  ASSERT_EQ(curves.size(), 2u) << q.dump();
  const double a = curves.at(0).at("rmsle").get<double>();
  const double b = curves.at(1).at("rmsle").get<double>();
  EXPECT_NE(a, b);  // two solver runs, two comparisons
  EXPECT_NEAR(q.at("best").at("objective").get<double>(), std::sqrt(0.5 * (a * a + b * b)), 1e-12);
  e = tetragel("r", {"query", "calibration", "--campaign", "calib-two-rates"});
  ASSERT_EQ(e.code, 0) << e.err;
  EXPECT_NE(e.out.find("best per rate (RMSLE, log1p): 100 mm/s"), std::string::npos) << e.out;
  // The validation table of the calibration: a row per point and rate, each naming its point.
  e = tetragel("r", {"query", "validation", "--campaign", "calib-two-rates", "--recordings", "two",
                     "--format", "json"});
  ASSERT_EQ(e.code, 0) << e.err;
  const Json rows = Json::parse(e.out).at("rows");
  ASSERT_EQ(rows.size(), 6u) << rows.dump();
  std::set<std::string> row_sets, point_sets;
  for (const Json& r : rows) row_sets.insert(r.at("param_set_id").get<std::string>());
  for (const Json& p : q.at("points")) point_sets.insert(p.at("param_set_id").get<std::string>());
  EXPECT_EQ(row_sets, point_sets);
  EXPECT_EQ(row_sets.size(), 3u);
}

TEST_F(CalibrationCampaign, ValidationReportsRmslePerRateOfItsRecordingSet) {
  import_recordings("v");
  const fs::path file = dir_ / "validation.json";
  // The truth's own parameters and seed: the simulated mean is the truth curve, so the RMSLE
  // measures only what the instrument simulator and the analysis add (noise, quantisation, the
  // contact point the analysis finds: for this small bead's ragged first contacts the Hertz onset
  // lands ~0.01 strain after the simulation's first force, which is 10-25 % of force on the steep
  // part near 0.45).
  std::ofstream(file) << R"({
  "name": "valid", "kind": "validation",
  "run": {"preset": "small", "lambda": 2, "diameter_ratio": 0.6,
          "overrides": {"cohesion": {"h11": 233, "s_max": 2.10}},
          "protocol": {"kind": "monotonic", "max_strain": 0.5}},
  "seeds": {"count": 1},
  "validation": {"recordings": "truth"}
})";
  Exit e = tetragel("v", {"run", file.string(), "--quiet"});
  ASSERT_EQ(e.code, 0) << e.out << e.err;
  e = tetragel("v", {"query", "validation", "--campaign", "valid", "--format", "json"});
  ASSERT_EQ(e.code, 0) << e.err;
  const Json rows = Json::parse(e.out).at("rows");
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_DOUBLE_EQ(rows.at(0).at("rate_mm_s").get<double>(), 100.0);
  EXPECT_LT(rows.at(0).at("rmsle_relative").get<double>(), 0.15) << rows.dump();
  EXPECT_LT(rows.at(0).at("rmsle_log1p").get<double>(), 0.015) << rows.dump();
  // The row names its parameter set: the whole id in JSON, its first 12 characters in the table.
  const std::string set_id = rows.at(0).at("param_set_id").get<std::string>();
  ASSERT_EQ(set_id.size(), 64u);
  EXPECT_EQ(count_in(db("v"), "SELECT count(*) FROM jobs WHERE param_set_id = '" + set_id + "'"),
            1);
  e = tetragel("v", {"query", "validation", "--campaign", "valid"});
  ASSERT_EQ(e.code, 0) << e.err;
  const std::string short_id(set_id, 0, 12);
  EXPECT_NE(e.out.find(short_id), std::string::npos) << e.out;
  EXPECT_EQ(e.out.find(set_id), std::string::npos) << e.out;

  // A validation against a set that is not there: exit 2, nothing submitted.
  std::string text = read_text(file);
  const std::string from = "\"recordings\": \"truth\"";
  text.replace(text.find(from), from.size(), "\"recordings\": \"nope\"");
  std::ofstream(dir_ / "bad.json") << text;
  e = tetragel("v", {"submit", (dir_ / "bad.json").string()});
  EXPECT_EQ(e.code, 2) << e.out << e.err;
  EXPECT_NE(e.err.find("/validation/recordings"), std::string::npos) << e.err;

  // A named rate the set has no recordings at: exit 2, named, and the campaign is not changed.
  text = read_text(file);
  const std::string name = "\"name\": \"valid\"";
  text.replace(text.find(name), name.size(), "\"name\": \"valid\", \"rates_mm_s\": [100, 30]");
  std::ofstream(dir_ / "bad-rate.json") << text;
  const std::int64_t jobs = count_in(db("v"), "SELECT count(*) FROM campaign_jobs");
  e = tetragel("v", {"submit", (dir_ / "bad-rate.json").string()});
  EXPECT_EQ(e.code, 2) << e.out << e.err;
  EXPECT_NE(e.err.find("/rates_mm_s/1: recording set \"truth\" has no monotonic recordings at "
                       "30 mm/s (its rates: 100)"),
            std::string::npos)
      << e.err;
  EXPECT_EQ(count_in(db("v"), "SELECT count(*) FROM campaign_jobs"), jobs);
}

}  // namespace
}  // namespace tetragel
