// The CSV side of the recording format: what is read, what is converted, and that every
// malformed input names its line and column.
#include <gtest/gtest.h>

#include "orchestrator/recordings/csv.h"

namespace tetragel::recordings {
namespace {

std::string rows(int n, double dt = 0.002) {
  std::string out;
  for (int i = 0; i < n; ++i) {
    out += std::to_string(i * dt) + "," + std::to_string(0.001 * i) + "," +
           std::to_string(0.0005 * i) + "\n";
  }
  return out;
}

Issue only_issue(const CsvResult& r) {
  EXPECT_EQ(r.issues.size(), 1u) << format_issues(r.issues);
  return r.issues.empty() ? Issue{} : r.issues.front();
}

TEST(RecordingsCsv, ReadsTheImportFormatInBaseUnits) {
  const std::string text = "time (s),displacement (mm),force (N)\n" + rows(20);
  const CsvResult r = parse_recording_csv(text, "a.csv");
  ASSERT_TRUE(r.issues.empty()) << format_issues(r.issues);
  ASSERT_EQ(r.samples.size(), 20u);
  EXPECT_DOUBLE_EQ(r.samples.time_s[3], 0.006);
  EXPECT_DOUBLE_EQ(r.samples.displacement_mm[3], 0.003);
  EXPECT_DOUBLE_EQ(r.samples.force_n[3], 0.0015);
  EXPECT_EQ(r.force.column, 3);
  EXPECT_EQ(r.force.unit, "N");
}

TEST(RecordingsCsv, ConvertsTextureAnalyserUnitsAndNames) {
  // Exponent-style export: gram-force, seconds as "sec", a preamble and a semicolon dialect
  // with decimal commas.
  const std::string text =
      "# exported by the texture analyser\n"
      "\n"
      "\"Force (g)\";\"Distance (um)\";\"Time (ms)\"\n"
      "10,0;500;0\n"
      "20,0;1500;2\n"
      "30,0;2500;4\n";
  CsvDialect dialect;
  dialect.delimiter = ';';
  dialect.decimal_separator = ',';
  const CsvResult r = parse_recording_csv(text, "b.csv", dialect, 3);
  ASSERT_TRUE(r.issues.empty()) << format_issues(r.issues);
  ASSERT_EQ(r.samples.size(), 3u);
  EXPECT_DOUBLE_EQ(r.samples.force_n[1], 20.0 * 9.80665e-3);  // 1 g-force = 9.80665 mN
  EXPECT_DOUBLE_EQ(r.samples.displacement_mm[1], 1.5);
  EXPECT_DOUBLE_EQ(r.samples.time_s[2], 0.004);
  EXPECT_EQ(r.time.column, 3);
}

TEST(RecordingsCsv, ConfiguredNamesAndUnitsLine) {
  const std::string text =
      "Zeit,Weg,Kraft\n"
      "s,mm,mN\n"
      "0,0,1\n0.1,0.01,2\n0.2,0.02,3\n";
  CsvDialect dialect;
  dialect.time_column = "Zeit";
  dialect.displacement_column = "weg";
  dialect.force_column = "KRAFT";
  dialect.units_line = 2;
  const CsvResult r = parse_recording_csv(text, "c.csv", dialect, 3);
  ASSERT_TRUE(r.issues.empty()) << format_issues(r.issues);
  EXPECT_DOUBLE_EQ(r.samples.force_n[2], 0.003);
}

TEST(RecordingsCsv, NonNumericValueNamesLineAndColumn) {
  std::string text = "time (s),displacement (mm),force (N)\n" + rows(12);
  text += "0.100,0.2,abc\n";
  const Issue issue = only_issue(parse_recording_csv(text, "d.csv"));
  EXPECT_EQ(issue.file, "d.csv");
  EXPECT_EQ(issue.line, 14);
  EXPECT_EQ(issue.column, 3);
  EXPECT_NE(issue.message.find("non-numeric value 'abc'"), std::string::npos) << issue.message;
  EXPECT_EQ(format_issue(issue).substr(0, 11), "d.csv:14:3:");
}

TEST(RecordingsCsv, NanAndInfinityAreRejected) {
  std::string text = "time (s),displacement (mm),force (N)\n" + rows(12);
  text += "0.100,nan,0.1\n0.102,0.2,inf\n0.104,0.2,1e999\n";
  const CsvResult r = parse_recording_csv(text, "e.csv");
  ASSERT_EQ(r.issues.size(), 3u) << format_issues(r.issues);
  EXPECT_EQ(r.issues[0].line, 14);
  EXPECT_EQ(r.issues[0].column, 2);
  EXPECT_NE(r.issues[0].message.find("NaN"), std::string::npos);
  EXPECT_NE(r.issues[1].message.find("infinite"), std::string::npos);
  EXPECT_NE(r.issues[2].message.find("infinite"), std::string::npos);
}

TEST(RecordingsCsv, NonMonotonicTime) {
  std::string text = "time (s),displacement (mm),force (N)\n" + rows(12);
  text += "0.010,0.3,0.1\n";  // earlier than the previous row's 0.022
  const Issue issue = only_issue(parse_recording_csv(text, "f.csv"));
  EXPECT_EQ(issue.line, 14);
  EXPECT_EQ(issue.column, 1);
  EXPECT_NE(issue.message.find("non-monotonic time"), std::string::npos);
  EXPECT_NE(issue.message.find("line 13"), std::string::npos) << issue.message;
}

TEST(RecordingsCsv, RepeatedTimeIsNonMonotonicToo) {
  std::string text = "time (s),displacement (mm),force (N)\n0,0,0\n0,0.1,0.1\n";
  const CsvResult r = parse_recording_csv(text, "g.csv", {}, 1);
  ASSERT_EQ(r.issues.size(), 1u);
  EXPECT_EQ(r.issues[0].line, 3);
}

TEST(RecordingsCsv, MissingColumnNamesWhatWasLookedFor) {
  const std::string text = "time (s),force (N)\n0,0\n";
  const Issue issue = only_issue(parse_recording_csv(text, "h.csv", {}, 1));
  EXPECT_EQ(issue.line, 1);
  EXPECT_NE(issue.message.find("missing displacement column"), std::string::npos);
  EXPECT_NE(issue.message.find("'distance'"), std::string::npos);
}

TEST(RecordingsCsv, WrongUnitHint) {
  const std::string text = "time (s),displacement (mm),force (mm)\n0,0,0\n";
  const Issue issue = only_issue(parse_recording_csv(text, "i.csv", {}, 1));
  EXPECT_EQ(issue.line, 1);
  EXPECT_EQ(issue.column, 3);
  EXPECT_NE(issue.message.find("wrong unit hint 'mm'"), std::string::npos) << issue.message;
}

TEST(RecordingsCsv, UnitHintContradictingTheManifest) {
  const std::string text = "time (s),displacement (mm),force (g)\n0,0,0\n";
  CsvDialect dialect;
  dialect.force_unit = "N";
  const Issue issue = only_issue(parse_recording_csv(text, "j.csv", dialect, 1));
  EXPECT_EQ(issue.column, 3);
  EXPECT_NE(issue.message.find("the manifest declares 'N'"), std::string::npos);
  // The same unit spelled differently is not a contradiction.
  dialect.force_unit = "gf";
  EXPECT_TRUE(parse_recording_csv(text, "j.csv", dialect, 1).issues.empty());
}

TEST(RecordingsCsv, ShortRowAndEmptyValue) {
  std::string text = "time (s),displacement (mm),force (N)\n" + rows(12);
  text += "0.100,0.2\n0.102,,0.3\n";
  const CsvResult r = parse_recording_csv(text, "k.csv");
  ASSERT_EQ(r.issues.size(), 2u) << format_issues(r.issues);
  EXPECT_EQ(r.issues[0].line, 14);
  EXPECT_EQ(r.issues[0].column, 3);
  EXPECT_NE(r.issues[0].message.find("2 fields"), std::string::npos);
  EXPECT_EQ(r.issues[1].line, 15);
  EXPECT_EQ(r.issues[1].column, 2);
  EXPECT_NE(r.issues[1].message.find("empty value"), std::string::npos);
}

TEST(RecordingsCsv, EmptyFileAndTooFewRows) {
  EXPECT_NE(only_issue(parse_recording_csv("", "l.csv")).message.find("no header"),
            std::string::npos);
  const std::string text = "time (s),displacement (mm),force (N)\n" + rows(3);
  EXPECT_NE(only_issue(parse_recording_csv(text, "m.csv", {}, 10)).message.find("only 3 data rows"),
            std::string::npos);
}

TEST(RecordingsCsv, IssueListIsCappedWithACount) {
  std::string text = "time (s),displacement (mm),force (N)\n";
  for (int i = 0; i < 50; ++i) text += std::to_string(i) + ",x,0\n";
  const CsvResult r = parse_recording_csv(text, "n.csv", {}, 1, 5);
  ASSERT_EQ(r.issues.size(), 6u);
  EXPECT_NE(r.issues.back().message.find("45 more"), std::string::npos);
}

TEST(RecordingsCsv, WriterRoundTripsAtTheRequestedResolution) {
  Samples s;
  s.push_back(0.0, 0.0, -0.0001);  // prints as 0.000, not -0.000
  s.push_back(0.002, 0.0123, 0.4567);
  const std::string text = write_recording_csv(s, 3, 3, 3);
  EXPECT_EQ(text, "time (s),displacement (mm),force (N)\n0.000,0.000,0.000\n0.002,0.012,0.457\n");
  const CsvResult r = parse_recording_csv(text, "o.csv", {}, 2);
  ASSERT_TRUE(r.issues.empty());
  EXPECT_DOUBLE_EQ(r.samples.force_n[1], 0.457);
}

TEST(RecordingsCsv, CurveTable) {
  const CurveResult ok =
      parse_curve_csv("compression (mm),force (N)\n0,0\n0.1,0.01\n0.2,0.05\n", "t.csv");
  ASSERT_TRUE(ok.issues.empty()) << format_issues(ok.issues);
  EXPECT_DOUBLE_EQ(ok.force_n[2], 0.05);
  const CurveResult bad = parse_curve_csv("compression (um),force (N)\n0,0\n0,0.01\n", "u.csv");
  ASSERT_EQ(bad.issues.size(), 1u);
  EXPECT_EQ(bad.issues[0].line, 3);
}

TEST(RecordingsCsv, UnitFactors) {
  EXPECT_EQ(unit_factor(Quantity::kForce, "N"), 1.0);
  EXPECT_EQ(unit_factor(Quantity::kForce, "mN"), 1e-3);
  EXPECT_EQ(unit_factor(Quantity::kDisplacement, "\xc2\xb5m"), 1e-3);
  EXPECT_EQ(unit_factor(Quantity::kDisplacement, "m"), 1e3);
  EXPECT_EQ(unit_factor(Quantity::kTime, "sec"), 1.0);
  EXPECT_FALSE(unit_factor(Quantity::kTime, "mm").has_value());
  EXPECT_FALSE(unit_factor(Quantity::kForce, "s").has_value());
}

}  // namespace
}  // namespace tetragel::recordings
