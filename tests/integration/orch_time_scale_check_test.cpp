// The solver's time-scale check (solver/protocol/bead_run.h, docs/mechanisms.md §3) through a real
// campaign: a rate sweep whose one job runs 100 x faster than its real rate (simulated_rate_mm_s)
// with a Maxwell element of tau = 1 ms, whose half-time at that scale (tau ln 2 / 100 = 7 us) is a
// fraction of the small bead's wave time (~0.1 ms). The run must finish, count the job in its
// summary, name it in the campaign log, and store the check's margin as a result scalar.
#include <gtest/gtest.h>
#include <sqlite3.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "tests/support/process.h"

namespace tetragel {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;

double scalar(const fs::path& db, const std::string& name) {
  sqlite3* handle = nullptr;
  double value = -1.0;
  if (sqlite3_open_v2(db.c_str(), &handle, SQLITE_OPEN_READONLY, nullptr) == SQLITE_OK) {
    sqlite3_stmt* q = nullptr;
    const std::string sql = "SELECT value FROM result_scalars WHERE name = ?";
    if (sqlite3_prepare_v2(handle, sql.c_str(), -1, &q, nullptr) == SQLITE_OK) {
      sqlite3_bind_text(q, 1, name.c_str(), -1, SQLITE_TRANSIENT);
      if (sqlite3_step(q) == SQLITE_ROW) value = sqlite3_column_double(q, 0);
    }
    sqlite3_finalize(q);
  }
  sqlite3_close(handle);
  return value;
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
  if (!::testing::Test::HasFailure()) fs::remove_all(dir);
}

}  // namespace
}  // namespace tetragel
