// tetragel diagnose end to end, with a real solver process, a real campaign database and
// recordings synthesised (tetragel synth --truth csv) from that campaign's own result:
//   (a) recordings of the same curve -> "mechanism": "none", nothing located;
//   (b) recordings of the curve with every force x 1.3 -> located over the strain range,
//       pattern "uniform factor", F_sim / F_rec ~ 1/1.3, report.json and report.md written; not
//       named, since one rate leaves nothing to hold out (leave-one-rate-out);
//   (c) the same with --holdout none: named in sample, every candidate in the evidence table,
//       RMSLE before and after for the one rate, "after_source": "surrogate";
//   (d) two model bead sizes (a second campaign, diameter ratio 0.55) and recordings of both:
//       each recording meets the model of its own size (F_sim / F_rec ~ 1 at both); with one
//       model, that model meets them all;
//   (e) both sizes recorded stiffer at faster rates: a rate mechanism is named, and diagnose
//       writes one verification campaign per named solver mechanism and bead size, the Maxwell
//       element on the pairs that carry the model's load; tetragel verify runs the solver fit
//       and those campaigns, and records the solver's RMSLE after and the new parameter set.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <tuple>
#include <vector>

#include "tests/support/process.h"
#include "tests/support/truth_curve.h"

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
    const fs::path result = run_campaign("sim", 0.6);
    ASSERT_FALSE(result.empty());
    // The truth curves: the realisation's loading curve as compression [mm] and force [N],
    // once as it is and once with every force x 1.3.
    Exit e = truth_curve(result, "scaled.csv", 1.3);
    ASSERT_EQ(e.code, 0) << e.err;
    e = truth_curve(result, "same.csv", 1.0);
    ASSERT_EQ(e.code, 0) << e.err;
    height_ = e.out.substr(0, e.out.find('\n'));
    const std::string& height = height_;
    // "rates": the same curve recorded at three rates (a rate-independent truth), for
    // --quasi-static.
    for (const std::string set : {"same", "scaled", "rates"}) {
      e = synth(set, set == "rates" ? "same" : set, height,
                set == "rates" ? std::vector<std::string>{"25", "50", "100"}
                               : std::vector<std::string>{"100"});
      ASSERT_EQ(e.code, 0) << e.out << e.err;
      e = tetragel({"recordings", "import", (dir_ / set).string(), "--name", set});
      ASSERT_EQ(e.code, 0) << e.out << e.err;
    }
  }
  static void TearDownTestSuite() {
    if (!::testing::UnitTest::GetInstance()->Failed()) fs::remove_all(dir_);
  }

  // One realisation of the small preset at 100 mm/s; the path of its result file.
  static fs::path run_campaign(const std::string& name, double diameter_ratio) {
    std::ofstream(dir_ / (name + ".json")) << R"({"name": ")" << name << R"(", "kind": "ensemble",
  "run": {"preset": "small", "lambda": 2, "diameter_ratio": )"
                                           << diameter_ratio << R"(,
          "protocol": {"kind": "monotonic", "rate_mm_s": 100, "max_strain": 0.5}},
  "seeds": {"count": 1, "first": 1}})";
    const Exit e =
        tetragel({"run", (dir_ / (name + ".json")).string(), "--workers", "1", "--quiet"});
    EXPECT_EQ(e.code, 0) << e.out << e.err;
    for (const auto& f : fs::recursive_directory_iterator(dir_ / name)) {
      if (f.path().extension() == ".h5") return f.path();
    }
    return {};
  }

  // A result's loading curve as compression [mm] and force [N] x scale in `csv`; prints the
  // bead's height [mm].
  static Exit truth_curve(const fs::path& result, const std::string& csv, double scale) {
    return test::write_truth_curve(dir_, result, dir_ / csv, scale);
  }

  // Recordings of the curve in `truth`.csv at `rates` (5 replicates) in the folder `set`;
  // `extra` holds option-value pairs, which replace the defaults below where they name one.
  static Exit synth(const std::string& set, const std::string& truth, const std::string& height,
                    const std::vector<std::string>& rates,
                    const std::vector<std::string>& extra = {}) {
    std::vector<std::pair<std::string, std::string>> options =
        test::small_bead_synth_options(dir_ / (truth + ".csv"), height);
    options.insert(options.begin(), {"--out", (dir_ / set).string()});
    options.insert(options.end(), {{"--replicates", "5"}, {"--cv", "0.05"}});
    for (std::size_t i = 0; i + 1 < extra.size(); i += 2) {
      const auto given = std::find_if(options.begin(), options.end(),
                                      [&](const auto& o) { return o.first == extra[i]; });
      if (given != options.end()) {
        given->second = extra[i + 1];
      } else {
        options.emplace_back(extra[i], extra[i + 1]);
      }
    }
    std::vector<std::string> argv = {(kBin / "tetragel").string(), "synth", "--rates"};
    argv.insert(argv.end(), rates.begin(), rates.end());
    for (const auto& [option, value] : options) argv.insert(argv.end(), {option, value});
    return run(argv);
  }

  // "sizes": the "rates" recordings and the same three rates of a smaller bead (diameter ratio
  // 0.55, campaign "sim-small"; 0.5 is the smallest the small preset allows at lambda = 2), in one
  // folder with one manifest. Only the test that needs it pays for the second bead.
  static void make_sizes() {
    const fs::path small = run_campaign("sim-small", 0.55);
    ASSERT_FALSE(small.empty());
    Exit e = truth_curve(small, "small.csv", 1.0);
    ASSERT_EQ(e.code, 0) << e.err;
    small_height_ = e.out.substr(0, e.out.find('\n'));
    e = synth("sizes-small", "small", small_height_, {"25", "50", "100"});
    ASSERT_EQ(e.code, 0) << e.out << e.err;
    merge("sizes", {"rates", "sizes-small"});
  }

  // The synthesised folders `parts` as one recording set `name` (one manifest), imported.
  static void merge(const std::string& name, const std::vector<std::string>& parts) {
    std::vector<std::string> argv = {"/usr/bin/python3", "-c", R"PY(
import json, os, shutil, sys
d, name, parts = sys.argv[1], sys.argv[2], sys.argv[3:]
out = os.path.join(d, name)
os.makedirs(out)
merged = None
for part in parts:
    manifest = json.load(open(os.path.join(d, part, "manifest.json")))
    # Each part's defaults (batch, age) go into its own entries: the merged manifest's would be
    # the first part's for all.
    defaults = manifest.pop("defaults", {})
    for entry in manifest["recordings"]:
        for key, value in defaults.items():
            entry.setdefault(key, value)
        new = part + "_" + entry["file"]
        shutil.copy(os.path.join(d, part, entry["file"]), os.path.join(out, new))
        entry["file"] = new
        entry["replicate"] = part + entry["replicate"]
    if merged is None:
        merged = manifest
    else:
        merged["recordings"] += manifest["recordings"]
json.dump(merged, open(os.path.join(out, "manifest.json"), "w"), indent=1)
)PY",
                                     dir_.string(), name};
    argv.insert(argv.end(), parts.begin(), parts.end());
    Exit e = run(argv);
    ASSERT_EQ(e.code, 0) << e.err;
    e = tetragel({"recordings", "import", (dir_ / name).string(), "--name", name});
    ASSERT_EQ(e.code, 0) << e.out << e.err;
  }

  // Needs make_sizes().
  static void rate_stiffening_of_two_sizes();

  static Exit run(std::vector<std::string> argv) { return test::run_in(dir_, std::move(argv)); }
  static Exit tetragel(std::vector<std::string> args) {
    args.insert(args.begin(), (kBin / "tetragel").string());
    args.insert(args.end(), {"--db", (dir_ / "tetragel.db").string()});
    return run(args);
  }

  static fs::path dir_;
  static std::string height_, small_height_;  // the two beads' heights [mm]
};

fs::path DiagnoseCli::dir_;
std::string DiagnoseCli::height_, DiagnoseCli::small_height_;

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
  // Nothing was named, so verify has nothing to run: a usage error that names the report's
  // member, and the report is left as it was.
  e = tetragel({"verify", report.string()});
  EXPECT_EQ(e.code, 2) << e.out << e.err;
  EXPECT_NE(e.err.find("report.json: /verification"), std::string::npos) << e.err;
  EXPECT_EQ(Json::parse(read_text(report / "report.json")), j);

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
  // What the fit leaves: in sample the fit takes the uniform factor up (RMSLE after ~0.017
  // against a floor of ~0.027), so nothing is left above 3 x the floor.
  ASSERT_TRUE(j.contains("left_by_fit"));
  EXPECT_TRUE(j.at("left_by_fit").is_null()) << j.at("left_by_fit") << j.at("rmsle_after");
  ASSERT_TRUE(j.at("rmsle_after").at(0).contains("left"));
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

TEST_F(DiagnoseCli, EachRecordingMeetsTheModelOfItsBeadSize) {
  make_sizes();
  if (HasFatalFailure()) return;
  Exit e = tetragel({"diagnose", "--campaign", "sim", "--campaign", "sim-small", "--recordings",
                     "sizes", "--format", "json", "--quasi-static"});
  ASSERT_EQ(e.code, 0) << e.out << e.err;
  Json j = Json::parse(e.out);
  ASSERT_EQ(j.at("groups").size(), 6u) << j.at("not_compared").dump();
  std::vector<double> sizes;
  for (const Json& g : j.at("groups")) {
    sizes.push_back(g.at("model_bead_size_mm").get<double>());
    EXPECT_EQ(g.at("n_rec"), 5) << g.dump();
    EXPECT_LT(std::abs(g.at("mean_log_ratio").get<double>()), 0.06) << g.dump();
  }
  std::sort(sizes.begin(), sizes.end());
  EXPECT_LT(sizes.front() * 1.1, sizes.back());  // two sizes (~1.11, 1.26 mm), three groups each
  EXPECT_DOUBLE_EQ(sizes[0], sizes[2]);
  EXPECT_DOUBLE_EQ(sizes[3], sizes[5]);
  // One model alone meets every recording of both sizes (as before models of several sizes).
  e = tetragel({"diagnose", "--campaign", "sim", "--recordings", "sizes", "--format", "json",
                "--quasi-static"});
  ASSERT_EQ(e.code, 0) << e.out << e.err;
  j = Json::parse(e.out);
  ASSERT_EQ(j.at("groups").size(), 3u);
  for (const Json& g : j.at("groups")) EXPECT_EQ(g.at("n_rec"), 10) << g.dump();
  // Recordings of one size and models of two: the other size's model has nothing to meet.
  e = tetragel({"diagnose", "--campaign", "sim", "--campaign", "sim-small", "--recordings", "rates",
                "--format", "json", "--quasi-static"});
  ASSERT_EQ(e.code, 0) << e.out << e.err;
  j = Json::parse(e.out);
  ASSERT_EQ(j.at("groups").size(), 3u);
  ASSERT_EQ(j.at("not_compared").size(), 1u) << j.at("not_compared").dump();
  EXPECT_NE(j.at("not_compared")[0].dump().find("nearest this model's bead"), std::string::npos)
      << j.at("not_compared").dump();

  // (e), on the same two beads (the second bead's run is this test's cost).
  rate_stiffening_of_two_sizes();
}

// (e): both beads recorded 1.0, 1.2 and 1.3 x stiffer at 25, 50 and 100 mm/s: a stiffening with
// rate that only drainage or viscoelastic bonds explain (tied: 1.11 and 1.26 mm are one size for
// Name's rule).
void DiagnoseCli::rate_stiffening_of_two_sizes() {
  const std::vector<std::pair<std::string, std::string>> factors = {
      {"25", "1.0"}, {"50", "1.2"}, {"100", "1.3"}};
  std::vector<std::string> parts;
  for (const auto& [truth, height] :
       {std::pair{std::string("same"), height_}, std::pair{std::string("small"), small_height_}}) {
    for (const auto& [rate, factor] : factors) {
      parts.push_back("stiffening-" + truth + "-" + rate);
      const Exit e = synth(parts.back(), truth, height, {rate}, {"--stiffness-factor", factor});
      ASSERT_EQ(e.code, 0) << e.out << e.err;
    }
  }
  merge("stiffening", parts);
  if (HasFatalFailure()) return;
  const fs::path report = dir_ / "stiffening-report";
  const Exit e =
      tetragel({"diagnose", "--campaign", "sim", "--campaign", "sim-small", "--recordings",
                "stiffening", "--quasi-static", "--format", "json", "--report", report.string()});
  ASSERT_EQ(e.code, 0) << e.out << e.err;
  const Json j = Json::parse(e.out);
  ASSERT_TRUE(j.at("mechanism").is_string()) << j.at("naming");
  const std::string named = j.at("mechanism").get<std::string>();
  EXPECT_TRUE(named.find("viscoelastic") != std::string::npos ||
              named.find("drainage") != std::string::npos)
      << j.at("verdict");
  // One verification campaign per named solver mechanism and model campaign (bead size): the
  // model's own run, its diameter ratio, the mechanism switched on.
  std::size_t solver_settings = 0;
  for (const Json& m : j.at("model").at("settings")) {
    if (m.at("run_fragment").is_null()) continue;
    ++solver_settings;
    const std::string mechanism = m.at("mechanism").get<std::string>();
    const std::string key = mechanism == "viscoelastic" ? "maxwell" : "drainage";
    for (const auto& [file, ratio] : {std::pair{"verify-" + mechanism + ".json", 0.6},
                                      std::pair{"verify-" + mechanism + "-sim-small.json", 0.55}}) {
      SCOPED_TRACE(file);
      ASSERT_TRUE(fs::exists(report / file));
      const Json v = Json::parse(read_text(report / file));
      EXPECT_EQ(v.at("kind"), "validation");
      EXPECT_DOUBLE_EQ(v.at("run").at("diameter_ratio").get<double>(), ratio);
      EXPECT_TRUE(v.at("run").at("mechanisms").contains(key)) << v.dump();
      EXPECT_EQ(v.at("simulated_rate_mm_s"), 100);
      if (mechanism == "viscoelastic") {
        // On the load path: the small preset's water meso-spheres carry most of the contact
        // force (the model's stored contact_share_* at 30 % strain).
        const Json& pairs = v.at("run").at("mechanisms").at("maxwell").at("pairs");
        EXPECT_EQ(pairs.at(0), "water-water") << pairs.dump();
      }
    }
    // The solver fit: a calibration of the mechanism's parameter on the first model's run, at
    // the lower middle of the recorded rates (25, 50, 100: 50) and for drainage at the lowest
    // too, against the recordings of that model's size only (1.26 mm, not the 1.11 mm beads),
    // its time scaled to the model's rate.
    SCOPED_TRACE("calibrate-" + mechanism + ".json");
    ASSERT_TRUE(fs::exists(report / ("calibrate-" + mechanism + ".json")));
    const Json c = Json::parse(read_text(report / ("calibrate-" + mechanism + ".json")));
    EXPECT_EQ(c.at("kind"), "calibration");
    EXPECT_TRUE(c.at("calibration")
                    .at("parameters")
                    .contains(mechanism == "viscoelastic" ? "maxwell.stiffness_ratio"
                                                          : "drainage.permeability_m2"))
        << c.dump();
    if (mechanism == "drainage") {
      // The permeability over 2.5 decades, 100 x below the surrogate's to 3 x above, in log10.
      const Json& k = c.at("calibration").at("parameters").at("drainage.permeability_m2");
      EXPECT_NEAR(k.at(1).get<double>() / k.at(0).get<double>(), 300.0, 1e-9) << k.dump();
      EXPECT_EQ(c.at("calibration").at("log_scale"),
                Json::parse(R"(["drainage.permeability_m2"])"));
      // Two rates: k sets where the stiffening saturates, which one rate cannot tell.
      EXPECT_EQ(c.at("calibration").at("target").at("rates_mm_s"), Json::parse("[25, 50]"));
      EXPECT_FALSE(c.at("calibration").at("target").contains("rate_mm_s"));
      // The Biot fluid's step limit at the slow rate's time scale: unstable jobs run again at a
      // smaller step.
      EXPECT_GE(c.at("failure_policy").at("unstable_step_halvings").get<int>(), 2) << c.dump();
    } else {
      EXPECT_FALSE(c.at("calibration").contains("log_scale")) << c.dump();
      EXPECT_EQ(c.at("calibration").at("target").at("rate_mm_s"), 50);
    }
    EXPECT_DOUBLE_EQ(c.at("run").at("protocol").at("rate_mm_s").get<double>(), 50.0);
    EXPECT_DOUBLE_EQ(c.at("run").at("diameter_ratio").get<double>(), 0.6);
    EXPECT_EQ(c.at("simulated_rate_mm_s"), 100);
    const Json& d = c.at("calibration").at("target").at("diameter_mm");
    const double big = std::stod(height_), small = std::stod(small_height_);
    EXPECT_LT(d.at(0).get<double>(), big);
    EXPECT_GT(d.at(1).get<double>(), big);
    EXPECT_GT(d.at(0).get<double>(), small) << d.dump();
    EXPECT_LE(c.at("seeds").at("list").size(), 8u);
  }
  ASSERT_GT(solver_settings, 0u) << j.at("model").dump();
  const Json& verification = j.at("verification");
  EXPECT_EQ(verification.at("campaigns").size(), 2 * solver_settings) << verification.dump();
  EXPECT_EQ(verification.at("calibrations").size(), solver_settings) << verification.dump();
  // The commands: the calibration first, then run each campaign, then diagnose the recordings
  // against both sizes' runs.
  const std::string first = verification.at("commands").front().get<std::string>();
  EXPECT_NE(first.find("/calibrate-"), std::string::npos) << first;
  const std::string last = verification.at("commands").back().get<std::string>();
  EXPECT_EQ(last.rfind("tetragel diagnose --campaign sim-verify-", 0), 0u) << last;
  EXPECT_NE(last.find("--campaign sim-small-verify-"), std::string::npos) << last;
  EXPECT_NE(last.find("--recordings stiffening"), std::string::npos) << last;

  // The overlays: one panel per held-out cell, drawn from overlays.json into a real PNG by the
  // shipped script; report.json and report.md point at it.
  {
    const std::string png = read_text(report / "overlays.png");
    ASSERT_GT(png.size(), 1000u);
    EXPECT_EQ(png.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
    const Json o = Json::parse(read_text(report / "overlays.json"));
    EXPECT_EQ(o.at("cells").size(), j.at("rmsle_after").size());
    EXPECT_EQ(j.at("overlays"),
              Json::parse(R"({"figure": "overlays.png", "data": "overlays.json"})"));
    EXPECT_NE(read_text(report / "report.md").find("](overlays.png)"), std::string::npos);
    for (const auto& f : fs::directory_iterator(report))
      EXPECT_EQ(f.path().filename().string().find(".tmp"), std::string::npos) << f.path();
  }
  // A figure that cannot be drawn fails the command, naming why, after report.json and
  // report.md are written; --no-plot writes the report without it.
  {
    const fs::path unplotted = dir_ / "unplotted-report";
    const Exit bad = tetragel({"diagnose", "--campaign", "sim", "--campaign", "sim-small",
                               "--recordings", "stiffening", "--quasi-static", "--report",
                               unplotted.string(), "--python", "/nonexistent/python3"});
    EXPECT_EQ(bad.code, 1) << bad.out << bad.err;
    EXPECT_NE(bad.err.find("overlays.png was not drawn: /nonexistent/python3"), std::string::npos)
        << bad.err;
    EXPECT_NE(bad.err.find("give --python or --no-plot"), std::string::npos) << bad.err;
    EXPECT_NE(bad.out.find("held-out RMSLE"), std::string::npos) << bad.out;
    EXPECT_TRUE(fs::exists(unplotted / "report.json"));
    EXPECT_TRUE(fs::exists(unplotted / "report.md"));
    EXPECT_TRUE(fs::exists(unplotted / "overlays.json"));
    EXPECT_FALSE(fs::exists(unplotted / "overlays.png"));
    EXPECT_TRUE(Json::parse(read_text(unplotted / "report.json")).at("overlays").is_null());
    for (const auto& f : fs::directory_iterator(unplotted))
      EXPECT_EQ(f.path().filename().string().find(".tmp"), std::string::npos) << f.path();
    const Exit quiet =
        tetragel({"diagnose", "--campaign", "sim", "--campaign", "sim-small", "--recordings",
                  "stiffening", "--quasi-static", "--report", unplotted.string(), "--no-plot"});
    EXPECT_EQ(quiet.code, 0) << quiet.err;
    EXPECT_FALSE(fs::exists(unplotted / "overlays.json"));
    EXPECT_FALSE(fs::exists(unplotted / "overlays.png"));
  }

  // tetragel verify: the fit on the solver, its best value in the validation campaigns of both
  // sizes, those run at every recorded rate and the recordings diagnosed against them. A tie is
  // verified one mechanism at a time (--mechanism), viscoelastic here: drainage's solver fit on
  // this coarse bead runs at drag step numbers 3-25 (k ~ 1e-13 m^2 at time scale 2), which the
  // implicit drag handles; it would add a second fit and validation to the suite's longest test
  // (it failed at the accuracy limit 2 before the drag became implicit).
  const bool drainage_named = named.find("drainage") != std::string::npos;
  const bool viscoelastic_named = named.find("viscoelastic") != std::string::npos;
  const std::string pick = viscoelastic_named ? "viscoelastic" : "drainage";
  // The fit's training rates: the lower middle, and the lowest too for drainage.
  const std::vector<double> trained =
      pick == "viscoelastic" ? std::vector<double>{50.0} : std::vector<double>{25.0, 50.0};
  const Exit unknown = tetragel({"verify", report.string(), "--mechanism", "aging"});
  EXPECT_EQ(unknown.code, 2) << unknown.err;
  EXPECT_NE(unknown.err.find("/verification: no verification of 'aging' was prepared"),
            std::string::npos)
      << unknown.err;
  const Exit v = tetragel(
      {"verify", report.string(), "--mechanism", pick, "--workers", "2", "--format", "json"});
  const Json out = Json::parse(v.out);
  EXPECT_EQ(Json::parse(read_text(report / "verification.json")), out);
  EXPECT_EQ(v.code, 0) << v.err;
  EXPECT_TRUE(out.at("failed").empty()) << out.dump();
  const std::size_t picked_settings = drainage_named && viscoelastic_named ? 1 : solver_settings;
  EXPECT_EQ(out.at("fitted").size(), picked_settings) << out.dump();
  EXPECT_EQ(out.at("skipped").size(), solver_settings - picked_settings) << out.dump();
  if (drainage_named && viscoelastic_named) {
    EXPECT_EQ(out.at("skipped").at(0), "drainage") << out.dump();
    EXPECT_NE(read_text(report / "verification.md").find("(`--mechanism`): `drainage`"),
              std::string::npos);
  }
  EXPECT_TRUE(out.at("failed_runs").empty()) << out.dump();
  ASSERT_GE(out.at("fitted").size(), 1u) << out.dump();
  for (const Json& f : out.at("fitted")) {
    EXPECT_EQ(f.at("mechanism"), pick);
    EXPECT_DOUBLE_EQ(f.at("rate_mm_s").get<double>(), trained.front());
    EXPECT_EQ(f.at("rates_mm_s").get<std::vector<double>>(), trained) << f.dump();
    EXPECT_EQ(f.at("parameters").size(), 1u) << f.dump();
    EXPECT_TRUE(f.at("objective").is_number()) << f.dump();
  }
  const std::size_t verified_settings = out.at("fitted").size();
  ASSERT_EQ(out.at("verified").size(), verified_settings) << out.dump();
  for (const Json& verified : out.at("verified")) {
    ASSERT_TRUE(fs::exists(verified.at("report").get<std::string>()));
    // Three rates of two sizes: the fit's own cells (its rates, the larger bead), the others
    // held out, each with the model's before and the solver's after.
    ASSERT_EQ(verified.at("rows").size(), 6u) << verified.dump();
    // The solver's time-scale check over the runs with the mechanism on (every one carries it).
    const Json& ts = verified.at("time_scale");
    EXPECT_GT(ts.at("checked").get<int>(), 0) << ts.dump();
    EXPECT_LE(ts.at("unresolved").get<int>(), ts.at("checked").get<int>()) << ts.dump();
    EXPECT_TRUE(ts.at("min_wave_times").is_number()) << ts.dump();
    std::size_t training = 0;
    std::set<std::pair<double, double>> cells;  // (rate, bead size): the sizes are not mixed
    for (const Json& r : verified.at("rows")) {
      SCOPED_TRACE(r.dump());
      cells.insert({r.at("rate").get<double>(), r.at("diameter_mm").get<double>()});
      EXPECT_TRUE(r.at("before").at("relative").is_number());
      EXPECT_TRUE(r.at("solver_after").at("relative").is_number());
      if (r.at("training").get<bool>()) {
        ++training;
        EXPECT_NE(std::find(trained.begin(), trained.end(), r.at("rate").get<double>()),
                  trained.end());
        EXPECT_GT(r.at("diameter_mm").get<double>(), std::stod(small_height_) * 1.05);
      }
    }
    EXPECT_EQ(training, trained.size());
    EXPECT_EQ(cells.size(), 6u);
    EXPECT_TRUE(verified.at("mean_held_out").at("solver_after").is_number());
  }
  // report.json records it: the solver's after per cell and the new parameter sets, which the
  // database holds (the fitted campaigns' done jobs).
  const Json after = Json::parse(read_text(report / "report.json"));
  ASSERT_EQ(after.at("rmsle_after_solver").size(), 6 * verified_settings);
  std::size_t in_sample = 0;
  for (const Json& r : after.at("rmsle_after_solver")) in_sample += !r.at("held_out").get<bool>();
  EXPECT_EQ(in_sample, verified_settings * trained.size());  // the fitted cells
  EXPECT_TRUE(after.at("model").at("stored_in_database").get<bool>());
  const std::string md = read_text(report / "report.md");
  EXPECT_NE(md.find("\n## Solver verification (tetragel verify)\n"), std::string::npos) << md;
  EXPECT_NE(md.find("| 50 (fit) |"), std::string::npos) << md;
  ASSERT_EQ(after.at("model").at("parameter_sets").size(), 2 * verified_settings);
  for (const Json& p : after.at("model").at("parameter_sets")) {
    const std::string name = p.at("campaign").get<std::string>();
    EXPECT_EQ(name.substr(name.size() - 11), "-calibrated");
    const Exit s = tetragel({"status", "--campaign", name, "--format", "json"});
    ASSERT_EQ(s.code, 0) << s.err;
    EXPECT_NE(s.out.find(p.at("param_set_id").get<std::string>()), std::string::npos) << s.out;
  }
}

// Two batches of the first bead's curve, 30 and 320 days old, recorded x 0.8 and x 1.25 at three
// rates: aging is named, and its verification is one run per batch age with the solver's aging
// (run.mechanisms.aging at that age, the fitted beta) at the model's rate; tetragel verify runs
// both and compares each batch with the run of its age.
TEST_F(DiagnoseCli, AgingIsVerifiedByARunAtEachBatchAge) {
  std::vector<std::string> parts;
  for (const auto& [batch, age, factor] :
       {std::tuple{"young", "30", "0.8"}, std::tuple{"old", "320", "1.25"}}) {
    parts.push_back(std::string("aged-") + batch);
    const Exit e = synth(parts.back(), "same", height_, {"25", "50", "100"},
                         {"--stiffness-factor", factor, "--age-days", age, "--batch", batch,
                          "--seed", batch == std::string("old") ? "21" : "22"});
    ASSERT_EQ(e.code, 0) << e.out << e.err;
  }
  merge("aged", parts);
  if (HasFatalFailure()) return;
  const fs::path report = dir_ / "aged-report";
  Exit e = tetragel({"diagnose", "--campaign", "sim", "--recordings", "aged", "--quasi-static",
                     "--format", "json", "--report", report.string(), "--no-plot"});
  ASSERT_EQ(e.code, 0) << e.out << e.err;
  const Json j = Json::parse(e.out);
  ASSERT_EQ(j.at("mechanism"), "aging") << j.at("verdict") << j.at("evidence").dump();
  double beta = 0.0;
  for (const Json& p : j.at("parameters"))
    if (p.at("name") == "beta") beta = p.at("value").get<double>();
  // ln(1.25 / 0.8) over 290 days.
  EXPECT_NEAR(beta, std::log(1.25 / 0.8) / 290.0, 2e-4) << j.at("parameters").dump();
  // Nothing to fit on the solver; one ensemble per batch age at the model's own rate.
  const Json& verification = j.at("verification");
  EXPECT_TRUE(verification.at("calibrations").empty()) << verification.dump();
  ASSERT_EQ(verification.at("campaigns").size(), 2u) << verification.dump();
  std::set<double> ages;
  for (const Json& c : verification.at("campaigns")) {
    ASSERT_TRUE(c.contains("file")) << c.dump();
    EXPECT_TRUE(c.at("quasi_static").get<bool>());
    const Json v = Json::parse(read_text(c.at("file").get<std::string>()));
    EXPECT_EQ(v.at("kind"), "ensemble");
    EXPECT_EQ(v.at("run").at("protocol").at("rate_mm_s"), 100);
    const Json& aging = v.at("run").at("mechanisms").at("aging");
    EXPECT_NEAR(aging.at("stiffening_per_day").get<double>(), beta, 1e-12) << aging.dump();
    EXPECT_NEAR(aging.at("reference_age_days").get<double>(), 175.0, 1e-9) << aging.dump();
    ages.insert(aging.at("age_days").get<double>());
  }
  EXPECT_EQ(ages, (std::set<double>{30.0, 320.0}));
  EXPECT_TRUE(fs::exists(report / "verify-aging-30d.json"));
  EXPECT_TRUE(fs::exists(report / "verify-aging-320d.json"));

  const Exit verified = tetragel({"verify", report.string(), "--workers", "2", "--format", "json"});
  ASSERT_EQ(verified.code, 0) << verified.out << verified.err;
  const Json out = Json::parse(verified.out);
  EXPECT_TRUE(out.at("failed_runs").empty()) << out.dump();
  ASSERT_EQ(out.at("verified").size(), 1u) << out.dump();
  const Json& run = out.at("verified").at(0);
  EXPECT_EQ(run.at("mechanism"), "aging");
  // Each batch at each rate met the run of its own age: 2 x 3 cells, each with the solver's
  // after beside the before.
  ASSERT_EQ(run.at("rows").size(), 6u) << run.dump();
  std::set<std::string> batches;
  for (const Json& r : run.at("rows")) {
    SCOPED_TRACE(r.dump());
    batches.insert(r.at("batch").get<std::string>());
    EXPECT_GT(r.at("before").at("relative").get<double>(), 0.15);
    EXPECT_TRUE(r.at("solver_after").at("relative").is_number());
  }
  EXPECT_EQ(batches, (std::set<std::string>{"young", "old"}));
  // Two campaigns of one size and rate, each meeting its batch: one diagnosis (not "both compare
  // the recordings of one bead size").
  const Json again = Json::parse(read_text(report / "verified-aging" / "report.json"));
  ASSERT_EQ(again.at("groups").size(), 6u) << again.at("not_compared").dump();
  // The level: each aged run against its batch, F_sim / F_rec within half the batch's factor
  // (ln 1.25 = 0.22) of 1, as a mean over the three rates (measured: 3 % and 8 %). Not the cells'
  // RMSLE: with one seed the aged run's trajectory parts from the unaged one past ~12 % strain as
  // two seeds of one bead do (MechanismSignature.AgingScalesTheForceAtEveryStrain), and the
  // recordings are that one unaged curve times the factor.
  std::map<std::string, std::vector<double>> ratios;
  for (const Json& g : again.at("groups")) {
    EXPECT_EQ(g.at("n_rec"), 5) << g.dump();
    ratios[g.at("param_set_id").get<std::string>()].push_back(g.at("mean_log_ratio").get<double>());
  }
  ASSERT_EQ(ratios.size(), 2u);
  for (const auto& [id, r] : ratios) {
    const double mean = (r[0] + r[1] + r[2]) / 3.0;
    EXPECT_LT(std::abs(mean), 0.5 * std::log(1.25)) << id;
  }
}

TEST_F(DiagnoseCli, SizeScatterIsVerifiedByAnEnsembleOverTheRecordedDiameters) {
  // A model of two beads (the scatter test needs n_sim >= 2), and recordings of the first
  // bead's curve at three rates on beads whose diameters scatter by 0.2 mm (F ~ d^2, the
  // instrument simulator's similarity).
  // To 35 % strain: the beads' size shows at every strain, and the verification's six runs cost
  // less.
  std::ofstream(dir_ / "pair.json") << R"({"name": "sim-pair", "kind": "ensemble",
  "run": {"preset": "small", "lambda": 2, "diameter_ratio": 0.6,
          "protocol": {"kind": "monotonic", "rate_mm_s": 100, "max_strain": 0.35}},
  "seeds": {"count": 2, "first": 1}})";
  Exit e = tetragel({"run", (dir_ / "pair.json").string(), "--workers", "2", "--quiet"});
  ASSERT_EQ(e.code, 0) << e.out << e.err;
  e = synth("scattered", "same", height_, {"25", "50", "100"},
            {"--diameter-sd", "0.2", "--cv", "0.4", "--start-height", "2.4", "--replicates", "8",
             "--seed", "11"});
  ASSERT_EQ(e.code, 0) << e.out << e.err;
  e = tetragel({"recordings", "import", (dir_ / "scattered").string(), "--name", "scattered"});
  ASSERT_EQ(e.code, 0) << e.out << e.err;
  const fs::path report = dir_ / "scattered-report";
  e = tetragel({"diagnose", "--campaign", "sim-pair", "--recordings", "scattered", "--quasi-static",
                "--format", "json", "--report", report.string()});
  ASSERT_EQ(e.code, 0) << e.out << e.err;
  const Json j = Json::parse(e.out);
  ASSERT_EQ(j.at("mechanism"), "size_scatter") << j.at("verdict") << j.at("evidence").dump();
  // The verification: no solver fit (nothing to fit), one ensemble whose beads are drawn from
  // the recordings' diameters, mapped onto the model's diameter_ratio by the model bead's size,
  // at the quasi-static model's own rate (size has no time constant: that rate stands for every
  // recorded rate, as in the diagnosis).
  EXPECT_FALSE(fs::exists(report / "calibrate-size_scatter.json"));
  const Json& verification = j.at("verification");
  EXPECT_TRUE(verification.at("calibrations").empty()) << verification.dump();
  ASSERT_EQ(verification.at("campaigns").size(), 1u) << verification.dump();
  ASSERT_TRUE(verification.at("campaigns").at(0).contains("file")) << verification.dump();
  EXPECT_TRUE(verification.at("campaigns").at(0).at("quasi_static").get<bool>());
  const Json v = Json::parse(read_text(report / "verify-size_scatter.json"));
  EXPECT_EQ(v.at("kind"), "ensemble");
  EXPECT_EQ(v.at("run").at("protocol").at("rate_mm_s"), 100);
  EXPECT_FALSE(v.at("run").contains("diameter_ratio")) << v.dump();
  const Json& sizes = v.at("diameter_ratio_distribution");
  double mean_mm = 0.0, sd_mm = 0.0;
  for (const Json& s : j.at("model").at("settings")) {
    if (s.at("mechanism") != "size_scatter") continue;
    mean_mm = s.at("settings").at("diameter_mean_mm").get<double>();
    sd_mm = s.at("settings").at("diameter_sd_mm").get<double>();
  }
  ASSERT_GT(sd_mm, 0.1);
  // The model bead is 0.6 of the preset's size at its measured height; the recordings were
  // drawn around that height: a mean ratio near 0.6 and an sd of 0.6 x sd / height.
  const double height = std::stod(height_);
  EXPECT_NEAR(sizes.at("mean").get<double>(), 0.6 * mean_mm / height, 1e-3) << sizes.dump();
  EXPECT_NEAR(sizes.at("sd").get<double>(), 0.6 * sd_mm / height, 1e-3) << sizes.dump();
  EXPECT_GE(sizes.at("min").get<double>(), 0.51);  // the preset's limit at lambda = 2
  EXPECT_LE(sizes.at("max").get<double>(), 1.0);
  // It is a valid campaign: submitted, every job a bead of its own drawn size.
  e = tetragel({"submit", (report / "verify-size_scatter.json").string(), "--format", "json"});
  ASSERT_EQ(e.code, 0) << e.out << e.err;
  const std::string commands = verification.at("commands").dump();
  EXPECT_NE(commands.find("verify-size_scatter.json"), std::string::npos) << commands;
  EXPECT_NE(commands.find("verified-size_scatter"), std::string::npos) << commands;
  EXPECT_NE(commands.find("--quasi-static"), std::string::npos) << commands;
  // tetragel verify runs it (nothing to fit) and diagnoses the recordings against it. The
  // ensemble widens the model's scatter; each recording still differs by its own diameter from
  // the ensemble's mean curve, so size scatter is what is still found, and the cell means'
  // RMSLE is no measure of it (two beads of random sizes per rate: a noisier mean).
  const Exit verified = tetragel({"verify", report.string(), "--workers", "2", "--format", "json"});
  ASSERT_EQ(verified.code, 0) << verified.out << verified.err;
  const Json out = Json::parse(verified.out);
  EXPECT_TRUE(out.at("failed").empty()) << out.dump();
  EXPECT_TRUE(out.at("failed_runs").empty()) << out.dump();
  ASSERT_EQ(out.at("verified").size(), 1u) << out.dump();
  const Json& run = out.at("verified").at(0);
  EXPECT_EQ(run.at("mechanism"), "size_scatter");
  EXPECT_FALSE(run.at("calibrated").get<bool>());
  EXPECT_EQ(run.at("rows").size(), 3u);
  EXPECT_EQ(run.at("mechanism_left"), "size_scatter") << run.dump();
  // Its beads: every realisation at the size its seed drew, within the distribution's bounds.
  e = tetragel(
      {"query", "jobs", "--campaign", v.at("name").get<std::string>(), "--format", "json"});
  ASSERT_EQ(e.code, 0) << e.err;
  const Json jobs = Json::parse(e.out);
  std::vector<std::string> argv = {"/usr/bin/python3", "-c",
                                   "import h5py, json, sys\n"
                                   "print(json.dumps([json.loads(h5py.File(p, 'r').attrs['config'])"
                                   "['diameter_ratio'] for p in sys.argv[1:]]))"};
  for (const Json& job : jobs.at("rows")) argv.push_back(job.at("result_path").get<std::string>());
  const Exit ratios = DiagnoseCli::run(argv);
  ASSERT_EQ(ratios.code, 0) << ratios.err;
  const std::vector<double> drawn = Json::parse(ratios.out).get<std::vector<double>>();
  ASSERT_EQ(drawn.size(), 2u);  // 2 seeds at the model's rate
  for (const double r : drawn) {
    EXPECT_GE(r, sizes.at("min").get<double>());
    EXPECT_LE(r, sizes.at("max").get<double>());
  }
  EXPECT_LT(*std::min_element(drawn.begin(), drawn.end()),
            *std::max_element(drawn.begin(), drawn.end()));
}

TEST_F(DiagnoseCli, UnknownRecordingSetIsAUsageError) {
  const Exit e = tetragel({"diagnose", "--campaign", "sim", "--recordings", "nosuchset"});
  EXPECT_EQ(e.code, 2) << e.out << e.err;
  EXPECT_NE(e.err.find("nosuchset"), std::string::npos) << e.err;
}

}  // namespace
}  // namespace tetragel
