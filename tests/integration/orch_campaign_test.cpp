// The `tetragel` command line on campaign files: schema errors name pointer and rule and leave
// the database untouched; the same campaign spelt differently submits nothing new; a small bead
// ensemble run by real solver processes aggregates to the statistics that numpy computes from
// the HDF5 files (an independent reader and an independent arithmetic); status, queries and the
// plot answer from the database; a second run has nothing to do.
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
#include <sstream>

#include "solver/json/sha256.h"
#include "tests/support/process.h"

namespace tetragel {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;

const fs::path kBin = fs::path(TETRAGEL_BINARY_DIR) / "bin";

using test::Exit;
using test::read_text;

class CampaignCli : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(fs::exists(kBin / "tetragel-solver") && fs::exists(kBin / "tetragel"))
        << "build the tetragel and tetragel-solver targets first (" << kBin << ")";
    dir_ = fs::temp_directory_path() /
           ("tetragel_orch_cli_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    db_ = dir_ / "results" / "tetragel.db";
  }
  void TearDown() override {
    if (!HasFailure()) fs::remove_all(dir_);
  }

  Exit run(std::vector<std::string> argv) { return test::run_in(dir_, std::move(argv)); }
  Exit tetragel(std::vector<std::string> args) {
    args.insert(args.begin(), (kBin / "tetragel").string());
    args.push_back("--db");
    args.push_back(db_.string());
    return run(args);
  }
  fs::path write(const std::string& name, const std::string& text) {
    std::ofstream(dir_ / name) << text;
    return dir_ / name;
  }
  // The database's bytes (main file and WAL): equal means untouched.
  std::string database_digest() {
    std::string all;
    for (const char* suffix : {"", "-wal"}) {
      const fs::path p = db_.string() + suffix;
      all += fs::exists(p) ? json::sha256_file_hex(p.string()) : "-";
    }
    return all;
  }

  fs::path dir_, db_;
};

// A small bead (a few hundred spheres; ~20 s per realisation on one core).
const char* kSmallEnsemble = R"({
  "name": "small", "kind": "ensemble",
  "run": {"preset": "small", "lambda": 2, "diameter_ratio": 0.6,
          "protocol": {"kind": "monotonic", "rate_mm_s": 100, "max_strain": 0.5}},
  "seeds": {"count": 2}
})";

// The same campaign spelt differently: key order, 2.0 for 2, 100.0 for 100, and the schema's
// defaults written out.
const char* kSmallEnsembleRespelt = R"({
  "seeds": {"first": 1, "count": 2},
  "kind": "ensemble", "format_version": 1,
  "run": {"protocol": {"max_strain": 0.50, "rate_mm_s": 100.0, "kind": "monotonic"},
          "diameter_ratio": 0.6, "overrides": {}, "lambda": 2.0, "preset": "small"},
  "failure_policy": {"retries": 2, "on_failure": "keep_going"},
  "name": "small"
})";

TEST_F(CampaignCli, SchemaErrorsNamePointerAndRuleAndLeaveTheDatabaseUntouched) {
  const fs::path bad = write("bad.json", R"({
  "name": "no spaces allowed", "kind": "ensemble",
  "run": {"preset": "small", "lambda": 2,
          "overrides": {"cohesion": {"h99": 1}},
          "protocol": {"kind": "monotonic", "rate_mm_s": 100}},
  "seeds": {"count": 0}
})");
  Exit e = tetragel({"run", bad.string(), "--quiet"});
  EXPECT_EQ(e.code, 2);
  EXPECT_NE(e.err.find("/name"), std::string::npos) << e.err;
  EXPECT_NE(e.err.find("[pattern]"), std::string::npos) << e.err;
  EXPECT_NE(e.err.find("/seeds/count"), std::string::npos) << e.err;
  EXPECT_NE(e.err.find("[minimum]"), std::string::npos) << e.err;
  EXPECT_NE(e.err.find("bad.json:2:"), std::string::npos) << e.err;  // file:line of /name
  EXPECT_FALSE(fs::exists(db_)) << "an invalid campaign created the database";

  // Against the solver's run schema: the campaign is fine, the override is not.
  const fs::path misspelt = write("misspelt.json", R"({
  "name": "misspelt", "kind": "ensemble",
  "run": {"preset": "small", "lambda": 2, "overrides": {"cohesion": {"h99": 1}},
          "protocol": {"kind": "monotonic", "rate_mm_s": 100}}
})");
  ASSERT_EQ(tetragel({"submit", write("good.json", kSmallEnsemble).string()}).code, 0);
  const std::string before = database_digest();
  e = tetragel({"submit", misspelt.string()});
  EXPECT_EQ(e.code, 2);
  EXPECT_NE(e.err.find("/run/overrides/cohesion"), std::string::npos) << e.err;
  EXPECT_NE(e.err.find("additionalProperties"), std::string::npos) << e.err;
  e = tetragel({"run", bad.string(), "--quiet"});
  EXPECT_EQ(e.code, 2);
  EXPECT_EQ(database_digest(), before);
}

TEST_F(CampaignCli, TheSameCampaignSpeltDifferentlySubmitsNothingNew) {
  const fs::path a = write("a.json", kSmallEnsemble);
  const fs::path b = write("b.json", kSmallEnsembleRespelt);
  Exit e = tetragel({"submit", a.string(), "--format", "json"});
  ASSERT_EQ(e.code, 0) << e.err;
  EXPECT_EQ(Json::parse(e.out).at("added"), 2);
  e = tetragel({"submit", b.string(), "--format", "json"});
  ASSERT_EQ(e.code, 0) << e.err;
  const Json again = Json::parse(e.out);
  EXPECT_EQ(again.at("added"), 0);
  EXPECT_EQ(again.at("already_known"), 2);
  EXPECT_EQ(again.at("definition_changed"), false);
  // One more seed: one more job, the others kept.
  Json three = Json::parse(kSmallEnsemble);
  three["seeds"]["count"] = 3;
  e = tetragel({"submit", write("c.json", three.dump()).string(), "--format", "json"});
  ASSERT_EQ(e.code, 0) << e.err;
  EXPECT_EQ(Json::parse(e.out).at("added"), 1);
  EXPECT_EQ(Json::parse(e.out).at("already_known"), 2);
}

// numpy's statistics of the result files (h5py reads them): per file the curve and the derived
// scalars, then the envelope on 0..0.6 step 0.005 and the Table-4 means and s.
const char* kNumpyStatistics = R"PY(
import json, sys
import h5py, numpy as np
grid = np.arange(121) * 0.005
curves, scalars = [], {}
for path in sys.argv[1:]:
    with h5py.File(path, "r") as f:
        x = f["curve/strain"][:]
        y = f["curve/force"][:]
        derived = json.loads(f.attrs["derived"])
        packing = json.loads(f.attrs["packing_stats"])
    on_grid = np.interp(grid, x, y)
    on_grid[grid > x.max() + 1e-9] = np.nan
    curves.append(on_grid)
    d = derived["initial_height"]
    window = (x > 0) & (x <= 0.075 + 1e-12)
    h = (x[window] * d) ** 1.5
    values = {"n_water": packing["n_water"],
              "alginate_mass_fraction": packing["alginate_mass_fraction"],
              "reduced_modulus_apparent_pa": 3 * np.sum(y[window] * h) / np.sum(h * h) / np.sqrt(d)}
    for key in ("force_at_0.2", "force_at_0.4", "force_at_0.5", "tar30", "poisson_apparent_7_5"):
        if derived.get(key) is not None:
            values[key] = derived[key]
    for k, v in values.items():
        scalars.setdefault(k, []).append(float(v))
c = np.array(curves)
n = np.sum(~np.isnan(c), axis=0)
with np.errstate(invalid="ignore"):
    mean = np.nanmean(c, axis=0)
    s = np.nanstd(c, axis=0, ddof=1)
out = {"envelope": [{"strain": float(e), "n": int(k), "mean": float(m), "s": float(sd),
                     "min": float(np.nanmin(c[:, i])), "max": float(np.nanmax(c[:, i]))}
                    for i, (e, k, m, sd) in enumerate(zip(grid, n, mean, s)) if k >= 2],
       "table4": {k: {"n": len(v), "mean": float(np.mean(v)), "s": float(np.std(v, ddof=1))}
                  for k, v in scalars.items()}}
print(json.dumps(out))
)PY";

TEST_F(CampaignCli, ABeadEnsembleAggregatesToTheStatisticsOfItsFiles) {
  const fs::path campaign = write("small.json", kSmallEnsemble);
  Exit e = tetragel({"run", campaign.string(), "--workers", "2", "--quiet"});
  ASSERT_EQ(e.code, 0) << e.out << e.err;

  e = tetragel({"query", "jobs", "--campaign", "small", "--format", "json"});
  ASSERT_EQ(e.code, 0) << e.err;
  const Json jobs = Json::parse(e.out).at("rows");
  ASSERT_EQ(jobs.size(), 2u);
  std::vector<std::string> argv = {"/usr/bin/python3", "-c", kNumpyStatistics};
  for (const Json& j : jobs) {
    EXPECT_EQ(j.at("state"), "done");
    EXPECT_EQ(fs::path(j.at("result_path").get<std::string>()).parent_path(),
              dir_ / "results" / "small");
    argv.push_back(j.at("result_path").get<std::string>());
  }
  const Exit py = run(argv);
  ASSERT_EQ(py.code, 0) << py.err;
  const Json expected = Json::parse(py.out);

  // Relative tolerance 1e-9: the same doubles, summed in another order by another library;
  // interpolation at a node the solver's grid misses by a few ulps differs by ~1e-14.
  auto close = [](double a, double b) {
    return std::abs(a - b) <= 1e-9 * std::max(1.0, std::abs(b)) + 1e-15;
  };
  e = tetragel({"query", "envelope", "--campaign", "small", "--format", "json"});
  ASSERT_EQ(e.code, 0) << e.err;
  const Json envelope = Json::parse(e.out);
  EXPECT_EQ(envelope.at("groups").at(0).at("partial"), false);
  std::map<long, Json> by_point;
  for (const Json& row : envelope.at("rows")) {
    by_point[std::lround(row.at("strain").get<double>() / 0.005)] = row;
  }
  ASSERT_EQ(by_point.size(), 121u);
  ASSERT_GE(expected.at("envelope").size(), 90u);  // both reach 0.5: points 0 .. 100
  for (const Json& want : expected.at("envelope")) {
    const Json& got = by_point.at(std::lround(want.at("strain").get<double>() / 0.005));
    EXPECT_EQ(got.at("n"), want.at("n"));
    for (const char* k : {"mean", "s", "min", "max"}) {
      EXPECT_TRUE(close(got.at(k).get<double>(), want.at(k).get<double>()))
          << k << " at strain " << want.at("strain") << ": " << got.at(k) << " vs " << want.at(k);
    }
  }
  e = tetragel({"query", "table4", "--campaign", "small", "--format", "json"});
  ASSERT_EQ(e.code, 0) << e.err;
  std::map<std::string, Json> table4;
  const Json table4_json = Json::parse(e.out);  // named: the loop below refers into it
  for (const Json& row : table4_json.at("rows")) table4[row.at("quantity")] = row;
  for (const auto& [name, want] : expected.at("table4").items()) {
    ASSERT_TRUE(table4.count(name)) << name;
    EXPECT_EQ(table4[name].at("n"), want.at("n")) << name;
    EXPECT_TRUE(close(table4[name].at("mean").get<double>(), want.at("mean").get<double>()))
        << name << ": " << table4[name].at("mean") << " vs " << want.at("mean");
    EXPECT_TRUE(close(table4[name].at("s").get<double>(), want.at("s").get<double>())) << name;
  }

  // Statistics at a strain between grid points, and the rate sweep's force at 0.3.
  e = tetragel({"query", "stats", "--campaign", "small", "--strains", "0.3", "--format", "csv"});
  ASSERT_EQ(e.code, 0) << e.err;
  EXPECT_EQ(e.out.rfind("rate_mm_s,protocol,strain,n,mean,s,cv,min,max\n100,monotonic,0.3,2,", 0),
            0u)
      << e.out;
  e = tetragel({"query", "rate-sweep", "--campaign", "small", "--format", "json"});
  ASSERT_EQ(e.code, 0) << e.err;
  const Json sweep = Json::parse(e.out).at("rows").at(0);
  EXPECT_TRUE(close(sweep.at("mean").get<double>(),
                    by_point.at(60).at("mean").get<double>()));  // strain 0.3 is grid point 60

  e = tetragel({"status", "--json"});
  ASSERT_EQ(e.code, 0) << e.err;
  const Json status = Json::parse(e.out).at("rows").at(0);
  EXPECT_EQ(status.at("campaign"), "small");
  EXPECT_EQ(status.at("done"), 2);
  EXPECT_EQ(status.at("aggregates"), "complete");

  e = tetragel({"plot", "--campaign", "small"});
  ASSERT_EQ(e.code, 0) << e.out << e.err;
  const std::string png = read_text(dir_ / "results" / "small" / "envelope.png");
  EXPECT_EQ(png.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));

  // Resubmitting the same file runs nothing.
  e = tetragel({"run", campaign.string(), "--workers", "2"});
  EXPECT_EQ(e.code, 0) << e.err;
  EXPECT_NE(e.out.find("all 2 jobs are done; nothing to run"), std::string::npos) << e.out;
}

// An ensemble over bead sizes (diameter_ratio_distribution): real solver processes, each bead
// prepared at its seed's diameter, and one parameter set aggregating them all.
TEST_F(CampaignCli, ADiameterDistributionRunsEveryBeadAtItsOwnSize) {
  const fs::path campaign = write("sizes.json", R"({
    "name": "sizes", "kind": "ensemble",
    "run": {"preset": "small", "lambda": 2,
            "protocol": {"kind": "monotonic", "rate_mm_s": 200, "max_strain": 0.12}},
    "diameter_ratio_distribution": {"mean": 0.66, "sd": 0.06, "min": 0.56, "max": 0.76},
    "seeds": {"count": 3}})");
  Exit e = tetragel({"run", campaign.string(), "--workers", "2", "--quiet"});
  ASSERT_EQ(e.code, 0) << e.out << e.err;
  e = tetragel({"query", "jobs", "--campaign", "sizes", "--format", "json"});
  ASSERT_EQ(e.code, 0) << e.err;
  const Json jobs = Json::parse(e.out).at("rows");
  ASSERT_EQ(jobs.size(), 3u);
  // Each result's own config and its bead: the ratio the campaign drew for its seed, and an
  // initial height that follows it.
  std::vector<std::string> argv = {"/usr/bin/python3", "-c", R"(
import h5py, json, sys
out = []
for path in sys.argv[1:]:
    with h5py.File(path, "r") as f:
        out.append({"seed": int(f.attrs["seed"]),
                    "ratio": json.loads(f.attrs["config"])["diameter_ratio"],
                    "height_m": json.loads(f.attrs["derived"])["initial_height"]})
print(json.dumps(out))
)"};
  for (const Json& j : jobs) {
    ASSERT_EQ(j.at("state"), "done") << j.dump();
    argv.push_back(j.at("result_path").get<std::string>());
  }
  const Exit py = run(argv);
  ASSERT_EQ(py.code, 0) << py.err;
  const Json beads = Json::parse(py.out);
  std::vector<std::pair<double, double>> by_ratio;
  for (const Json& b : beads) {
    const double ratio = b.at("ratio").get<double>();
    EXPECT_GE(ratio, 0.56);
    EXPECT_LE(ratio, 0.76);
    // The bead between the plates is the preset's 2.22 mm times the ratio, within the packing's
    // few per cent (its surface is spheres).
    EXPECT_NEAR(b.at("height_m").get<double>() / (2.22e-3 * ratio), 1.0, 0.08) << b.dump();
    by_ratio.emplace_back(ratio, b.at("height_m").get<double>());
  }
  std::sort(by_ratio.begin(), by_ratio.end());
  EXPECT_LT(by_ratio.front().first, by_ratio.back().first) << py.out;
  EXPECT_LT(by_ratio.front().second, by_ratio.back().second) << py.out;
  // One parameter set: one group, of all three beads.
  e = tetragel({"query", "table4", "--campaign", "sizes", "--format", "json"});
  ASSERT_EQ(e.code, 0) << e.err;
  bool height = false;
  const Json table4 = Json::parse(e.out);  // named: the loop refers into it
  for (const Json& row : table4.at("rows")) {
    if (row.at("quantity") != "initial_height_m") continue;
    height = true;
    EXPECT_EQ(row.at("n"), 3) << row.dump();
  }
  EXPECT_TRUE(height) << e.out;
}

}  // namespace
}  // namespace tetragel
