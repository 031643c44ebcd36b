// The solver's time-scale check (solver/protocol/bead_run.h, docs/mechanisms.md §3) through a real
// campaign: a rate sweep whose one job runs 100 x faster than its real rate (simulated_rate_mm_s)
// with a Maxwell element of tau = 1 ms, whose half-time at that scale (tau ln 2 / 100 = 7 us) is a
// fraction of the small bead's wave time (~0.1 ms). The run must finish, count the job in its
// summary, name it in the campaign log, store the check's margin as a result scalar, and
// `tetragel status` must count it.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "tests/support/process.h"
#include "tests/support/sqlite_query.h"

namespace tetragel {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;

double scalar(const fs::path& db, const std::string& name) {
  return test::query_number(db, "SELECT value FROM result_scalars WHERE name = ?1", name)
      .value_or(-1.0);
}

TEST(TimeScaleCheckRun, AnUnresolvedMechanismTimeIsCountedLoggedAndStored) {
  const fs::path dir =
      fs::temp_directory_path() / ("tetragel_time_scale_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  std::ofstream(dir / "c.json") << R"({
  "name": "fast-maxwell", "kind": "rate_sweep",
  "run": {"preset": "small", "lambda": 2, "diameter_ratio": 0.55,
          "protocol": {"kind": "monotonic", "max_strain": 0.3},
          "mechanisms": {"maxwell": {"stiffness_ratio": 1, "relaxation_time_s": 0.001}}},
  "rates_mm_s": [1], "simulated_rate_mm_s": 100, "seeds": {"count": 1}
})";
  const fs::path db = dir / "tetragel.db";
  const std::string bin = std::string(TETRAGEL_BINARY_DIR) + "/bin/tetragel";
  const test::Exit e = test::run_in(
      dir, {bin, "run", (dir / "c.json").string(), "--db", db.string(), "--format", "json"});
  ASSERT_EQ(e.code, 0) << e.out << e.err;
  const Json out = Json::parse(e.out);
  EXPECT_EQ(out.at("done"), 1) << out.dump();
  EXPECT_EQ(out.at("time_scale_unresolved"), 1) << out.dump();
  const std::string log = test::read_text(dir / "fast-maxwell" / "campaign.log");
  EXPECT_NE(log.find("time scale 100: half-times in wave times of the bead (maxwell 0."),
            std::string::npos)
      << log;
  const double margin = scalar(db, "time_scale_wave_times");
  EXPECT_GT(margin, 0.0);
  EXPECT_LT(margin, 1.0);  // 7 us against ~0.1 ms
  EXPECT_EQ(scalar(db, "time_scale_unresolved"), 1.0);
  // tetragel status carries the campaign's count.
  const test::Exit status = test::run_in(
      dir, {bin, "status", "--campaign", "fast-maxwell", "--format", "json", "--db", db.string()});
  ASSERT_EQ(status.code, 0) << status.err;
  const Json ts = Json::parse(status.out).at("time_scale");
  EXPECT_EQ(ts.at("checked"), 1) << ts.dump();
  EXPECT_EQ(ts.at("unresolved"), 1) << ts.dump();
  EXPECT_DOUBLE_EQ(ts.at("min_wave_times").get<double>(), margin);
  if (!::testing::Test::HasFailure()) fs::remove_all(dir);
}

}  // namespace
}  // namespace tetragel
