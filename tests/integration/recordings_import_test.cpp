// Import against real files and a real SQLite database: a folder is validated as a whole,
// stored in one transaction, and read back exactly; every malformed input is reported with its
// file (and line and column) and nothing of the set is kept.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "orchestrator/recordings/import.h"
#include "orchestrator/recordings/issues.h"
#include "orchestrator/recordings/repository.h"
#include "orchestrator/recordings/synth/synthesizer.h"
#include "orchestrator/store/migrations.h"
#include "solver/json/sha256.h"

namespace tetragel::recordings {
namespace {

namespace fs = std::filesystem;

std::string read(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

void write(const fs::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
}

// Replaces the first occurrence of `from` in a file.
void edit(const fs::path& path, const std::string& from, const std::string& to) {
  std::string text = read(path);
  const auto at = text.find(from);
  ASSERT_NE(at, std::string::npos) << from << " not in " << path;
  text.replace(at, from.size(), to);
  write(path, text);
}

// Replaces line `n` (1-based) of a file.
void replace_line(const fs::path& path, int n, const std::string& line) {
  std::istringstream in(read(path));
  std::string out, current;
  for (int i = 1; std::getline(in, current); ++i) out += (i == n ? line : current) + "\n";
  write(path, out);
}

class ImportTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = fs::temp_directory_path() /
            ("tetragel_import_" + std::to_string(::getpid()) + "_" +
             ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(root_);
    fs::create_directories(root_);
    SynthOptions options;
    options.rates_mm_s = {0.5, 3.0};
    options.replicates = 2;
    options.command = "test";
    options.instrument.decimate = true;
    const auto truth = make_paper_truth();
    write_synthetic_set(*truth, options, set_dir());
  }
  void TearDown() override { fs::remove_all(root_); }
  fs::path set_dir() const { return root_ / "set"; }
  fs::path db_path() const { return root_ / "results.db"; }

  // The issues of a failing import, as one text.
  std::string import_issues(const fs::path& dir) {
    try {
      read_recording_set(dir, "broken");
    } catch (const InvalidInput& error) {
      return format_issues(error.issues());
    }
    ADD_FAILURE() << "import of " << dir << " did not fail";
    return {};
  }

  fs::path root_;
};

TEST_F(ImportTest, StoresAndReadsBackExactlyWithProvenance) {
  const RecordingSet set = read_recording_set(set_dir(), "paper");
  ASSERT_EQ(set.recordings.size(), 4u);
  EXPECT_TRUE(set.synthetic);
  ASSERT_TRUE(set.description.has_value());
  EXPECT_NE(set.description->find("SYNTHETIC"), std::string::npos);
  const Recording& first = set.recordings.front();
  EXPECT_EQ(first.file_sha256, json::sha256_file_hex((set_dir() / first.file_name).string()));
  EXPECT_EQ(set.manifest_sha256, json::sha256_file_hex((set_dir() / "manifest.json").string()));

  store::Database db = store::open_results_database(db_path());
  const std::int64_t id = save_recording_set(db, set, false);
  EXPECT_GT(id, 0);
  const RecordingSet back = load_recording_set(db, "paper");
  ASSERT_EQ(back.recordings.size(), set.recordings.size());
  for (std::size_t i = 0; i < set.recordings.size(); ++i) {
    const Recording& a = set.recordings[i];
    const auto match = std::find_if(back.recordings.begin(), back.recordings.end(),
                                    [&](const Recording& r) { return r.file_name == a.file_name; });
    ASSERT_NE(match, back.recordings.end());
    // REAL columns hold doubles exactly.
    EXPECT_EQ(match->samples.time_s, a.samples.time_s);
    EXPECT_EQ(match->samples.displacement_mm, a.samples.displacement_mm);
    EXPECT_EQ(match->samples.force_n, a.samples.force_n);
    EXPECT_EQ(match->metadata.rate_mm_s, a.metadata.rate_mm_s);
    EXPECT_EQ(match->metadata.start_height_mm, a.metadata.start_height_mm);
    EXPECT_EQ(match->file_sha256, a.file_sha256);
    EXPECT_TRUE(match->metadata_json.contains("truth"));
  }
  EXPECT_TRUE(back.synthetic);
  EXPECT_EQ(back.manifest.at("provenance").at("command"), "test");

  const auto sets = list_recording_sets(db);
  ASSERT_EQ(sets.size(), 1u);
  EXPECT_EQ(sets[0].recordings, 4);
  EXPECT_EQ(sets[0].rates_mm_s, (std::vector<double>{0.5, 3.0}));
  EXPECT_EQ(sets[0].imported_at.size(), std::string("2025-01-01T00:00:00.000Z").size());
}

TEST_F(ImportTest, SameNameNeedsReplace) {
  const RecordingSet set = read_recording_set(set_dir(), "paper");
  store::Database db = store::open_results_database(db_path());
  save_recording_set(db, set, false);
  EXPECT_THROW(save_recording_set(db, set, false), InvalidInput);
  save_recording_set(db, set, true);
  ASSERT_EQ(list_recording_sets(db).size(), 1u);
  // The replaced set's samples went with it (ON DELETE CASCADE).
  std::size_t expected = 0;
  for (const auto& r : set.recordings) expected += r.samples.size();
  store::Statement count = db.prepare("SELECT count(*) FROM recording_samples");
  ASSERT_TRUE(count.step());
  EXPECT_EQ(static_cast<std::size_t>(count.column_int64(0)), expected);
  EXPECT_TRUE(delete_recording_set(db, "paper"));
  count.reset();
  ASSERT_TRUE(count.step());
  EXPECT_EQ(count.column_int64(0), 0);
}

TEST_F(ImportTest, FailedSaveLeavesNothing) {
  RecordingSet set = read_recording_set(set_dir(), "paper");
  set.recordings.push_back(set.recordings.front());  // same file twice: UNIQUE (set_id, file_name)
  store::Database db = store::open_results_database(db_path());
  EXPECT_THROW(save_recording_set(db, set, false), store::Error);
  EXPECT_TRUE(list_recording_sets(db).empty());
  store::Statement count = db.prepare("SELECT count(*) FROM recording_samples");
  ASSERT_TRUE(count.step());
  EXPECT_EQ(count.column_int64(0), 0);
}

TEST_F(ImportTest, EveryMalformedFileIsReportedWithItsPlace) {
  const fs::path csv_a = set_dir() / "monotonic_v0.50_r01.csv";
  const fs::path csv_b = set_dir() / "monotonic_v3.00_r02.csv";
  replace_line(csv_a, 20, "0.500,abc,0.001");
  replace_line(csv_b, 30, "0.001,0.100,0.001");
  const std::string issues = import_issues(set_dir());
  // Both files, each with line and column: validation does not stop at the first problem.
  EXPECT_NE(issues.find(csv_a.string() + ":20:2: non-numeric value 'abc'"), std::string::npos)
      << issues;
  EXPECT_NE(issues.find(csv_b.string() + ":30:1: non-monotonic time"), std::string::npos) << issues;
}

TEST_F(ImportTest, NanMissingColumnAndWrongUnit) {
  const fs::path csv = set_dir() / "monotonic_v0.50_r02.csv";
  replace_line(csv, 12, "0.100,0.020,NaN");
  EXPECT_NE(import_issues(set_dir()).find(csv.string() + ":12:3: NaN"), std::string::npos);
  replace_line(csv, 12, "0.100,0.020,0.000");
  // Synthetic CSVs open with three '#' lines (the synthetic label, the command, the bead), so
  // the header is line 4.
  replace_line(csv, 4, "time (s),displacement (mm),force (mm)");
  EXPECT_NE(import_issues(set_dir()).find(csv.string() + ":4:3: wrong unit hint 'mm'"),
            std::string::npos);
  replace_line(csv, 4, "time (s),force (N)");
  EXPECT_NE(import_issues(set_dir()).find(csv.string() + ":4: missing displacement column"),
            std::string::npos);
}

TEST_F(ImportTest, ManifestProblems) {
  const fs::path manifest = set_dir() / "manifest.json";
  const std::string original = read(manifest);
  edit(manifest, "\"rate_mm_s\": 0.5", "\"rate_mm_s\": \"fast\"");
  std::string issues = import_issues(set_dir());
  EXPECT_NE(issues.find(manifest.string() + ":"), std::string::npos) << issues;
  EXPECT_NE(issues.find("/recordings/0/rate_mm_s"), std::string::npos) << issues;

  write(manifest, original.substr(0, original.size() / 2));  // truncated: a syntax error
  issues = import_issues(set_dir());
  EXPECT_NE(issues.find(manifest.string() + ":"), std::string::npos) << issues;

  write(manifest, original);
  write(set_dir() / "extra.csv", "time (s),displacement (mm),force (N)\n");
  issues = import_issues(set_dir());
  EXPECT_NE(issues.find("extra.csv: not listed in"), std::string::npos) << issues;

  fs::remove(set_dir() / "extra.csv");
  fs::remove(set_dir() / "monotonic_v3.00_r01.csv");
  issues = import_issues(set_dir());
  EXPECT_NE(issues.find("monotonic_v3.00_r01.csv: file does not exist"), std::string::npos)
      << issues;
}

TEST_F(ImportTest, SidecarFolder) {
  const fs::path dir = root_ / "sidecars";
  fs::create_directories(dir);
  fs::copy_file(set_dir() / "monotonic_v0.50_r01.csv", dir / "bead1.csv");
  fs::copy_file(set_dir() / "monotonic_v0.50_r02.csv", dir / "bead2.csv");
  const std::string sidecar = R"({"format": "tetragel-recording", "version": 1,
      "replicate": "REPLICATE", "rate_mm_s": 0.5, "protocol": {"kind": "monotonic"},
      "start_height_mm": 2.4, "age_days": 3})";
  std::string one = sidecar;
  one.replace(one.find("REPLICATE"), 9, "b1");
  write(dir / "bead1.json", one);
  // The second CSV has no sidecar yet.
  std::string issues = import_issues(dir);
  EXPECT_NE(issues.find("bead2.csv: no metadata"), std::string::npos) << issues;

  std::string two = sidecar;
  two.replace(two.find("REPLICATE"), 9, "b2");
  write(dir / "bead2.json", two);
  const RecordingSet set = read_recording_set(dir, "sidecars");
  ASSERT_EQ(set.recordings.size(), 2u);
  EXPECT_FALSE(set.synthetic);
  EXPECT_EQ(set.recordings[1].metadata.replicate, "b2");
  EXPECT_EQ(set.recordings[1].metadata.age_days, 3.0);
  EXPECT_EQ(set.recordings[1].metadata_file, "bead2.json");

  // Two files claiming the same replicate at the same rate.
  write(dir / "bead2.json", one);
  issues = import_issues(dir);
  EXPECT_NE(issues.find("is also the replicate of bead1.csv"), std::string::npos) << issues;
}

TEST_F(ImportTest, SetNamesAreChecked) {
  EXPECT_THROW(read_recording_set(set_dir(), "has space"), InvalidInput);
  EXPECT_THROW(read_recording_set(set_dir(), ""), InvalidInput);
  EXPECT_THROW(read_recording_set(root_ / "missing", "ok"), InvalidInput);
}

}  // namespace
}  // namespace tetragel::recordings
