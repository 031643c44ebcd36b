// The tetragel binary as a user runs it: synth -> import -> show, exit codes, the synthetic
// label, and the shipped dataset analysed by the tool itself against the paper's figures.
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

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const std::string kBinary = std::string(TETRAGEL_BINARY_DIR) + "/bin/tetragel";
const fs::path kShipped = fs::path(TETRAGEL_SOURCE_DIR) / "campaigns/data/paper-synthetic";

struct Outcome {
  int code = -1;
  std::string out, err;
};

std::string slurp(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

class CliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("tetragel_cli_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  Outcome run(const std::string& args) {
    const fs::path out = dir_ / "stdout", err = dir_ / "stderr";
    const std::string command = "cd '" + dir_.string() + "' && '" + kBinary + "' " + args + " >'" +
                                out.string() + "' 2>'" + err.string() + "'";
    const int status = std::system(command.c_str());
    return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, slurp(out), slurp(err)};
  }

  fs::path dir_;
};

TEST_F(CliTest, HelpAndUsageErrors) {
  EXPECT_EQ(run("--help").code, 0);
  const Outcome help = run("recordings show --help");
  EXPECT_EQ(help.code, 0);
  EXPECT_NE(help.out.find("--format"), std::string::npos);
  EXPECT_EQ(run("synth --help").code, 0);
  EXPECT_EQ(run("frobnicate").code, 2);
  EXPECT_EQ(run("recordings import").code, 2);  // DIR and --name missing
  EXPECT_EQ(run("recordings show nothing --db none.db").code, 2);
  EXPECT_EQ(run("synth --out x --cv 0.2:abc").code, 2);
}

TEST_F(CliTest, SynthImportShow) {
  ASSERT_EQ(
      run("synth --out set --rates 0.5,3 --replicates 3 --cv 0.1 --decimate --max-strain 0.62")
          .code,
      0);
  const Outcome imported = run("recordings import set --name small --db r.db");
  ASSERT_EQ(imported.code, 0) << imported.err;
  EXPECT_NE(imported.out.find("SYNTHETIC"), std::string::npos);

  const Outcome table = run("recordings show small --db r.db");
  ASSERT_EQ(table.code, 0) << table.err;
  EXPECT_EQ(table.out.rfind("set 'small': SYNTHETIC", 0), 0u) << table.out;

  const Outcome shown = run("recordings show small --db r.db --format json");
  ASSERT_EQ(shown.code, 0) << shown.err;
  const json doc = json::parse(shown.out);
  EXPECT_TRUE(doc.at("synthetic").get<bool>());
  EXPECT_NE(doc.at("notice").get<std::string>().find("SYNTHETIC"), std::string::npos);
  ASSERT_EQ(doc.at("rows").size(), 2u);
  EXPECT_EQ(doc["rows"][1]["rate_mm_s"], 3.0);
  EXPECT_EQ(doc["rows"][1]["n"], 3);
  EXPECT_GT(doc["rows"][1]["ystar_mean_kpa"].get<double>(), 400.0);

  const Outcome csv = run("recordings show small --db r.db --format csv --what recordings");
  ASSERT_EQ(csv.code, 0);
  EXPECT_EQ(csv.out.rfind("file,protocol,rate_mm_s,replicate,", 0), 0u) << csv.out;
  EXPECT_NE(csv.err.find("SYNTHETIC"), std::string::npos);  // stdout stays plain CSV
  EXPECT_EQ(std::count(csv.out.begin(), csv.out.end(), '\n'), 1 + 6);

  const Outcome envelope = run("recordings show small --db r.db --format json --what envelope");
  ASSERT_EQ(envelope.code, 0);
  EXPECT_EQ(json::parse(envelope.out).at("rows").size(), 2u * 121u);

  const Outcome list = run("recordings list --db r.db --format json");
  ASSERT_EQ(list.code, 0);
  EXPECT_EQ(json::parse(list.out).at("rows").at(0).at("synthetic"), true);
}

TEST_F(CliTest, InvalidFolderImportsNothingAndExitsTwo) {
  ASSERT_EQ(run("synth --out set --rates 1 --replicates 2").code, 0);
  ASSERT_EQ(run("recordings import set --name good --db r.db").code, 0);
  // Break the second file only: the first is fine, yet nothing of the set may be stored.
  const fs::path csv = dir_ / "set/monotonic_v1.00_r02.csv";
  std::string text = slurp(csv);
  text.replace(text.find("\n0.100,"), 7, "\n0.100,x");
  std::ofstream(csv, std::ios::binary | std::ios::trunc) << text;
  const Outcome failed = run("recordings import set --name broken --db r.db");
  EXPECT_EQ(failed.code, 2);
  EXPECT_NE(failed.err.find("monotonic_v1.00_r02.csv:"), std::string::npos) << failed.err;
  EXPECT_NE(failed.err.find(":2: non-numeric value"), std::string::npos) << failed.err;
  const json sets = json::parse(run("recordings list --db r.db --format json").out);
  ASSERT_EQ(sets.at("rows").size(), 1u);
  EXPECT_EQ(sets["rows"][0]["name"], "good");
  // An existing name is refused, not silently replaced.
  EXPECT_EQ(run("recordings import set --name good --db r.db").code, 2);
}

TEST_F(CliTest, ShippedDatasetReproducesThePapersFits) {
  ASSERT_TRUE(fs::exists(kShipped / "manifest.json")) << kShipped;
  ASSERT_EQ(run("recordings import '" + kShipped.string() + "' --name paper --db r.db").code, 0);
  const Outcome shown = run("recordings show paper --db r.db --format json");
  ASSERT_EQ(shown.code, 0) << shown.err;
  const json doc = json::parse(shown.out);
  EXPECT_TRUE(doc.at("synthetic").get<bool>());
  std::map<double, json> rows;
  for (const json& row : doc.at("rows")) rows[row.at("rate_mm_s").get<double>()] = row;
  ASSERT_EQ(rows.size(), 6u);
  for (const auto& [rate, row] : rows) EXPECT_EQ(row.at("n"), 10) << rate;

  // Eq. (9) at 3 mm/s: a = 0.023 N, b = 6.551. The reconstruction blends Hertz into Eq. (9)
  // between 7.5% and 15% strain, which moves the 0.10-0.50 fit of the noise-free truth to
  // a = 0.0227, b = 6.576 (-1.3%, +0.4%); 2% covers that and the remaining replicate scatter.
  const json& fast = rows.at(3.0);
  EXPECT_NEAR(fast.at("a_n").get<double>() / 0.023, 1.0, 0.02);
  EXPECT_NEAR(fast.at("b").get<double>() / 6.551, 1.0, 0.02);
  EXPECT_GT(fast.at("r2").get<double>(), 0.997);

  // Y*_app: ~190 kPa at 0.10 mm/s rising to ~562 kPa with a plateau above 0.5 mm/s, within
  // two standard errors of the replicate mean (the replicate CV of Y* is ~19%).
  const auto within_scatter = [&](double rate, double expected) {
    const json& row = rows.at(rate);
    const double se = row.at("ystar_s_kpa").get<double>() / std::sqrt(10.0);
    EXPECT_NEAR(row.at("ystar_mean_kpa").get<double>(), expected, 2.0 * se) << rate;
  };
  within_scatter(0.10, 190.0);
  within_scatter(0.50, 545.0);
  within_scatter(3.00, 562.0);
  EXPECT_LT(rows.at(0.10).at("ystar_mean_kpa"), rows.at(0.30).at("ystar_mean_kpa"));

  // Replicate CV near Table 4's experiment (0.141, 0.0703, 0.0634 at eps 0.2, 0.4, 0.5):
  // the set matches the stated moments per rate, so only noise and the analysis move it.
  for (const auto& [rate, row] : rows) {
    EXPECT_NEAR(row.at("cv0.2").get<double>(), 0.141, 0.2 * 0.141) << rate;
    EXPECT_NEAR(row.at("cv0.4").get<double>(), 0.0703, 0.2 * 0.0703) << rate;
    EXPECT_NEAR(row.at("cv0.5").get<double>(), 0.0634, 0.2 * 0.0634) << rate;
  }
}

TEST_F(CliTest, ShippedDatasetIsWhatItsCommandMakes) {
  // The manifest records the generating command; running it again (into a scratch folder)
  // must give the same files. Compared line by line with a 0.5% allowance, since optimised
  // floating point may round a value on a quantisation edge differently on another machine.
  const json manifest = json::parse(slurp(kShipped / "manifest.json"));
  std::string command = manifest.at("provenance").at("command").get<std::string>();
  const std::string prefix = "tetragel ";
  ASSERT_EQ(command.rfind(prefix, 0), 0u) << command;
  command = command.substr(prefix.size());
  const std::string out = "--out campaigns/data/paper-synthetic";
  const auto at = command.find(out);
  ASSERT_NE(at, std::string::npos) << command;
  command.replace(at, out.size(), "--out regenerated");
  ASSERT_EQ(run(command).code, 0) << command;
  std::size_t lines = 0, different = 0;
  for (const json& entry : manifest.at("recordings")) {
    const std::string file = entry.at("file").get<std::string>();
    std::istringstream a(slurp(kShipped / file)), b(slurp(dir_ / "regenerated" / file));
    std::string la, lb;
    while (std::getline(a, la)) {
      ASSERT_TRUE(static_cast<bool>(std::getline(b, lb))) << file << " is shorter";
      ++lines;
      different += la != lb;
    }
  }
  EXPECT_GT(lines, 10000u);
  EXPECT_LE(static_cast<double>(different), 0.005 * static_cast<double>(lines));
}

}  // namespace
