// Solver results as the instrument simulator's truth, end to end with real processes: a small
// bead run by tetragel-solver, `tetragel synth --truth solver` (and `--truth campaign` on a
// campaign run by `tetragel run`), `tetragel recordings import` and `show`. Checks that the
// analysed recordings give back the solver's curve and bead size, and that the manifest names
// the truth's files and their checksums.
//
// Why the comparison is against a smoothed solver curve: the analysis resamples each
// recording to the strain grid by a local straight line through the samples within one grid
// step on either side (strain_grid.h). Sampled densely, the solver's curve is piecewise linear
// between its grid points (step 0.005), and a least-squares line over [e - h, e + h] through
// uniform samples of such a curve takes at e the mean of the curve over the window, which is
// (F(e - h) + 2 F(e) + F(e + h)) / 4. At this bead size the solver's curve is rough (a few
// hundred spheres at 100 mm/s: force drops of 30% within one step), so the unsmoothed value
// differs by up to ~15%, the smoothed one by ~1%.
//
// Tolerance 2.5% at the chosen strains: what is left is the strain origin (the trigger finds
// the contact within a sample or two: 2-4 um of 1260 um, times a local d ln F / d eps of up to
// ~10 at the chosen strains, < 1%), the instrument's quantisation and noise (1e-5 N on >= 6 mN,
// < 0.2%) and the running average of the displacement (11 samples over 20 um). A wrong
// compression scale (strain not times the initial height in mm, a diameter off by a few
// percent) moves the steep part by far more than that.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "tests/support/process.h"

namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;

const fs::path kBin = fs::path(TETRAGEL_BINARY_DIR) / "bin";

// The bead of the orchestrator's campaign tests: a few hundred spheres, ~15 s.
const char* kRun = R"({"preset": "small", "lambda": 2, "diameter_ratio": 0.6,
  "protocol": {"kind": "monotonic", "rate_mm_s": 100, "max_strain": 0.5}})";

// Instrument settings for a 100 mm/s test of a ~1.3 mm bead with mN forces: 50 kHz (2 um per
// sample), 10 uN resolution and small noise, a start height just above the bead.
const std::vector<std::string> kInstrument = {
    "--sample-rate", "50000",    "--start-height",    "1.4",     "--force-resolution", "0.00001",
    "--force-noise", "0.000003", "--force-offset-sd", "0.00002", "--ringing",          "0.000005"};
// Contact at the trigger point with a trigger of 0.1 mN over a 3-sample average: the solver's
// curve is not Hertzian near contact (it flattens from 5 to 20% strain), so the fitted Hertz
// onset (the default) would misplace the strain origin; the solver's own origin is the first
// non-zero force (0.2 mN here), which this trigger finds within a sample or two.
const std::vector<std::string> kAnalysis = {"--contact", "trigger",  "--trigger",
                                            "0.0001",    "--window", "3"};

using tetragel::test::Exit;
using tetragel::test::read_text;

struct Curve {
  std::vector<double> strain, force;
  double initial_height_mm = 0.0;
  double at(double e) const {
    const auto it = std::lower_bound(strain.begin(), strain.end(), e - 1e-12);
    const std::size_t i = static_cast<std::size_t>(std::max<std::ptrdiff_t>(
        1, std::min<std::ptrdiff_t>(it - strain.begin(),
                                    static_cast<std::ptrdiff_t>(strain.size()) - 1)));
    const double w = (e - strain[i - 1]) / (strain[i] - strain[i - 1]);
    return force[i - 1] + w * (force[i] - force[i - 1]);
  }
  // What the analysis's local line over +-h makes of this piecewise-linear curve (see above).
  double smoothed(double e, double h) const { return (at(e - h) + 2.0 * at(e) + at(e + h)) / 4.0; }
};

class SynthSolverTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(fs::exists(kBin / "tetragel-solver") && fs::exists(kBin / "tetragel"))
        << "build the tetragel and tetragel-solver targets first (" << kBin << ")";
    dir_ = fs::temp_directory_path() /
           ("tetragel_synth_solver_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override {
    if (!HasFailure()) fs::remove_all(dir_);
  }

  Exit run(std::vector<std::string> argv) { return tetragel::test::run_in(dir_, std::move(argv)); }
  Exit tetragel(std::vector<std::string> args, const std::vector<std::string>& more = {}) {
    args.insert(args.begin(), (kBin / "tetragel").string());
    args.insert(args.end(), more.begin(), more.end());
    return run(args);
  }
  // Output of a helper process (python, sha256sum), which must succeed.
  std::string capture(const std::vector<std::string>& argv) {
    const Exit e = run(argv);
    EXPECT_EQ(e.code, 0) << argv[0] << ": " << e.err;
    return e.out;
  }

  // The curve and initial height of a result file, read independently with h5py.
  Curve read_curve(const fs::path& h5) {
    const Json j =
        Json::parse(capture({"/usr/bin/python3", "-c",
                             "import h5py, json, sys\n"
                             "f = h5py.File(sys.argv[1], 'r')\n"
                             "print(json.dumps({'strain': f['/curve/strain'][:].tolist(),\n"
                             "  'force': f['/curve/force'][:].tolist(),\n"
                             "  'h0': json.loads(f.attrs['derived'])['initial_height']}))\n",
                             h5.string()}));
    return {j["strain"].get<std::vector<double>>(), j["force"].get<std::vector<double>>(),
            j["h0"].get<double>() * 1e3};
  }
  std::string sha256sum(const fs::path& file) {
    return capture({"/usr/bin/sha256sum", file.string()}).substr(0, 64);
  }
  // `recordings show --format json` of an imported set.
  Json show(const fs::path& db, const std::string& what) {
    std::vector<std::string> args = {"recordings", "show", "set",      "--db", db.string(),
                                     "--what",     what,   "--format", "json"};
    args.insert(args.end(), kAnalysis.begin(), kAnalysis.end());
    const Exit e = tetragel(args);
    EXPECT_EQ(e.code, 0) << e.err;
    return Json::parse(e.out);
  }
  void import_set(const fs::path& set, const fs::path& db) {
    const Exit e =
        tetragel({"recordings", "import", set.string(), "--name", "set", "--db", db.string()});
    ASSERT_EQ(e.code, 0) << e.err << e.out;
  }

  fs::path dir_;
};

// The rows of a command's JSON output (an array, or an object with "rows").
const Json& rows_of(const Json& j) {
  if (j.is_object() && j.contains("rows")) return j.at("rows");
  EXPECT_TRUE(j.is_array()) << "no rows in " << j.dump().substr(0, 300);
  return j;
}

TEST_F(SynthSolverTest, ResultFileTruthIsRecoveredByTheAnalysis) {
  std::ofstream(dir_ / "RUN.json") << kRun;
  const Exit solver =
      run({(kBin / "tetragel-solver").string(), "run", "--config", (dir_ / "RUN.json").string(),
           "--seed", "1", "--out", (dir_ / "R.h5").string()});
  ASSERT_EQ(solver.code, 0) << solver.err;
  const Curve truth = read_curve(dir_ / "R.h5");
  ASSERT_GT(truth.initial_height_mm, 0.5);
  ASSERT_GE(truth.strain.back(), 0.499);

  std::vector<std::string> synth = {
      "synth",  "--out",        (dir_ / "set").string(),  "--truth",
      "solver", "--truth-file", (dir_ / "R.h5").string(), "--replicates",
      "4"};
  synth.insert(synth.end(), kInstrument.begin(), kInstrument.end());
  const Exit made = tetragel(synth);
  ASSERT_EQ(made.code, 0) << made.err;

  // Provenance: the manifest names the truth file and its checksum, and is labelled synthetic.
  const Json manifest = Json::parse(read_text(dir_ / "set" / "manifest.json"));
  EXPECT_TRUE(manifest.at("synthetic").get<bool>());
  const Json& t = manifest.at("provenance").at("truth");
  EXPECT_EQ(t.at("law"), "solver");
  const std::string sha = sha256sum(dir_ / "R.h5");
  EXPECT_EQ(t.at("source").at("file"), fs::canonical(dir_ / "R.h5").string());
  EXPECT_EQ(t.at("source").at("sha256"), sha);
  ASSERT_EQ(t.at("realisations").size(), 1u);
  EXPECT_EQ(t.at("realisations")[0].at("sha256"), sha);
  EXPECT_NE(manifest.at("description").get<std::string>().find(sha), std::string::npos);
  // The run's rate and the result's bead: the defaults a solver truth brings.
  for (const Json& r : manifest.at("recordings")) {
    EXPECT_DOUBLE_EQ(r.at("rate_mm_s").get<double>(), 100.0);
    EXPECT_NEAR(r.at("truth").at("diameter_mm").get<double>(), truth.initial_height_mm, 1e-9);
  }

  const fs::path db = dir_ / "r.db";
  import_set(dir_ / "set", db);

  // Each replicate's diameter is the result's initial height, within one sample (2 um).
  const Json recordings = show(db, "recordings");
  ASSERT_EQ(rows_of(recordings).size(), 4u);
  for (const Json& r : rows_of(recordings)) {
    EXPECT_NEAR(r.at("diameter_mm").get<double>(), truth.initial_height_mm, 0.002) << r.dump();
  }

  // The replicate mean on the grid against the solver's curve.
  const Json envelope = show(db, "envelope");
  int checked = 0;
  for (const Json& p : rows_of(envelope)) {
    const double e = p.at("strain").get<double>();
    for (double target : {0.10, 0.20, 0.30, 0.40, 0.45}) {
      if (std::abs(e - target) > 1e-9) continue;
      ASSERT_EQ(p.at("n").get<int>(), 4) << p.dump();
      const double mean = p.at("mean_n").get<double>();
      const double expected = truth.smoothed(e, 0.005);
      EXPECT_NEAR(mean / expected, 1.0, 0.025)
          << "strain " << e << ": analysed mean " << mean << " N, solver (smoothed) " << expected
          << " N, solver at the grid point " << truth.at(e) << " N";
      ++checked;
    }
  }
  EXPECT_EQ(checked, 5) << envelope.dump().substr(0, 500);
}

// A campaign's done realisations: replicates cycle through them, each at its own bead size, and
// the manifest lists every realisation's file and the checksum the store recorded.
TEST_F(SynthSolverTest, CampaignRealisationsCycleThroughTheReplicates) {
  const fs::path db = dir_ / "results" / "tetragel.db";
  std::ofstream(dir_ / "small.json") << R"({"name": "small", "kind": "ensemble", "run": )" << kRun
                                     << R"(, "seeds": {"count": 2}})";
  const Exit ran = tetragel(
      {"run", (dir_ / "small.json").string(), "--workers", "2", "--quiet", "--db", db.string()});
  ASSERT_EQ(ran.code, 0) << ran.err;
  const Exit jobs =
      tetragel({"query", "jobs", "--campaign", "small", "--format", "json", "--db", db.string()});
  ASSERT_EQ(jobs.code, 0) << jobs.err;
  std::vector<fs::path> files;
  const Json job_rows = Json::parse(jobs.out);
  for (const Json& j : rows_of(job_rows)) {
    ASSERT_EQ(j.at("state"), "done") << j.dump();
    files.push_back(j.at("result_path").get<std::string>());
  }
  ASSERT_EQ(files.size(), 2u);
  const Curve first = read_curve(files[0]), second = read_curve(files[1]);

  std::vector<std::string> synth = {
      "synth", "--out",     (dir_ / "set").string(), "--truth", "campaign", "--campaign", "small",
      "--db",  db.string(), "--replicates",          "4"};
  synth.insert(synth.end(), kInstrument.begin(), kInstrument.end());
  Exit made = tetragel(synth);
  ASSERT_EQ(made.code, 0) << made.err;

  const Json manifest = Json::parse(read_text(dir_ / "set" / "manifest.json"));
  const Json& t = manifest.at("provenance").at("truth");
  EXPECT_EQ(t.at("source").at("kind"), "campaign");
  EXPECT_EQ(t.at("source").at("campaign"), "small");
  EXPECT_EQ(t.at("source").at("done_realisations_used"), 2);
  ASSERT_EQ(t.at("realisations").size(), 2u);
  for (std::size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(t.at("realisations")[i].at("file"), fs::canonical(files[i]).string());
    EXPECT_EQ(t.at("realisations")[i].at("sha256"), sha256sum(files[i]));
  }
  // Replicates 1 and 3 are the first realisation's bead, 2 and 4 the second's.
  const std::vector<double> heights = {first.initial_height_mm, second.initial_height_mm,
                                       first.initial_height_mm, second.initial_height_mm};
  ASSERT_EQ(manifest.at("recordings").size(), 4u);
  for (std::size_t k = 0; k < 4; ++k) {
    EXPECT_NEAR(manifest.at("recordings")[k].at("truth").at("diameter_mm").get<double>(),
                heights[k], 1e-9);
  }
  import_set(dir_ / "set", db);
  const Json recordings = show(db, "recordings");
  ASSERT_EQ(rows_of(recordings).size(), 4u);
  for (std::size_t k = 0; k < 4; ++k) {
    EXPECT_NEAR(rows_of(recordings)[k].at("diameter_mm").get<double>(), heights[k], 0.002);
  }

  // A result file changed after the store recorded it is refused, naming the file.
  { std::ofstream(files[1], std::ios::app | std::ios::binary) << "changed"; }
  synth.push_back("--overwrite");
  made = tetragel(synth);
  EXPECT_EQ(made.code, 2) << made.out;
  EXPECT_NE(made.err.find(files[1].filename().string()), std::string::npos) << made.err;
  EXPECT_NE(made.err.find("SHA-256"), std::string::npos) << made.err;

  // A campaign that does not exist is an input error, not a crash.
  made = tetragel({"synth", "--out", (dir_ / "none").string(), "--truth", "campaign", "--campaign",
                   "nope", "--db", db.string()});
  EXPECT_EQ(made.code, 2) << made.err;
  EXPECT_NE(made.err.find("nope"), std::string::npos) << made.err;
}

}  // namespace
