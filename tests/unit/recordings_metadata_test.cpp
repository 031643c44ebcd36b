// The JSON side of the recording format: manifests and sidecars against the schema, with
// every problem located by file, line and column.
#include <gtest/gtest.h>

#include "orchestrator/recordings/metadata.h"

namespace tetragel::recordings {
namespace {

json::Document doc(const std::string& text) { return json::parse_document(text, "manifest.json"); }

const char* kManifest = R"({
  "format": "tetragel-recordings",
  "version": 1,
  "description": "beads of batch 7",
  "csv": {"units": {"force": "g"}},
  "defaults": {"protocol": {"kind": "monotonic"}, "start_height_mm": 2.4,
               "precompression_speed_mm_s": 0.2, "batch": "B7",
               "csv": {"delimiter": ";"}},
  "recordings": [
    {"file": "a.csv", "replicate": "r01", "rate_mm_s": 0.5},
    {"file": "b.csv", "replicate": "r01", "rate_mm_s": 0.5,
     "protocol": {"kind": "relaxation", "target_strain": 0.3, "hold_time_s": 130},
     "csv": {"units": {"force": "N"}}, "batch": "B8"}
  ]
})";

TEST(RecordingsMetadata, ManifestEntriesTakeDefaultsAndOverrideThem) {
  std::vector<Issue> issues;
  const ParsedMetadata parsed = parse_manifest(doc(kManifest), issues);
  ASSERT_TRUE(issues.empty()) << format_issues(issues);
  EXPECT_FALSE(parsed.synthetic);
  ASSERT_EQ(parsed.recordings.size(), 2u);
  const ResolvedMetadata& a = parsed.recordings[0];
  EXPECT_EQ(a.metadata.rate_mm_s, 0.5);
  EXPECT_EQ(a.metadata.protocol.kind, ProtocolKind::kMonotonic);
  EXPECT_EQ(a.metadata.batch, "B7");
  EXPECT_EQ(a.metadata.start_height_mm, 2.4);
  EXPECT_EQ(a.dialect.delimiter, ';');
  EXPECT_EQ(a.dialect.force_unit, "g");
  const ResolvedMetadata& b = parsed.recordings[1];
  EXPECT_EQ(b.metadata.protocol.kind, ProtocolKind::kRelaxation);
  EXPECT_EQ(b.metadata.protocol.hold_time_s, 130.0);
  EXPECT_EQ(b.metadata.batch, "B8");
  EXPECT_EQ(b.dialect.force_unit, "N");  // the entry's csv block merges over the set's
  EXPECT_EQ(b.dialect.delimiter, ';');
  EXPECT_EQ(b.json.at("file"), "b.csv");
}

TEST(RecordingsMetadata, SchemaErrorsNameLineColumnAndPointer) {
  std::string text = kManifest;
  text.replace(text.find("\"rate_mm_s\": 0.5}"), 17, "\"rate_mm_s\": -1}");
  std::vector<Issue> issues;
  parse_manifest(doc(text), issues);
  ASSERT_EQ(issues.size(), 1u) << format_issues(issues);
  EXPECT_EQ(issues[0].file, "manifest.json");
  EXPECT_EQ(issues[0].line, 10);  // the first entry's line
  EXPECT_NE(issues[0].message.find("/recordings/0/rate_mm_s"), std::string::npos);
  EXPECT_NE(issues[0].message.find("exclusiveMinimum"), std::string::npos);
}

TEST(RecordingsMetadata, RequiredFieldsAreCheckedAfterTheDefaults) {
  // Without a default protocol the first entry lacks one; the second brings its own.
  std::string text = kManifest;
  text.replace(text.find("\"protocol\": {\"kind\": \"monotonic\"}, "), 35, "");
  std::vector<Issue> issues;
  const auto parsed = parse_manifest(doc(text), issues);
  ASSERT_EQ(issues.size(), 1u) << format_issues(issues);
  EXPECT_NE(issues[0].message.find("/recordings/0"), std::string::npos);
  EXPECT_NE(issues[0].message.find("protocol"), std::string::npos);
  EXPECT_EQ(parsed.recordings.size(), 1u);
}

TEST(RecordingsMetadata, ProtocolRules) {
  const auto check = [](const std::string& protocol) {
    const std::string text = R"({"format": "tetragel-recording", "version": 1, "replicate": "r1",
        "rate_mm_s": 1, "start_height_mm": 2.4, "protocol": )" +
                             protocol + "}";
    std::vector<Issue> issues;
    bool synthetic = false;
    parse_sidecar(json::parse_document(text, "x.json"), "x.csv", issues, synthetic);
    return issues;
  };
  EXPECT_TRUE(check(R"({"kind": "monotonic"})").empty());
  EXPECT_TRUE(check(R"({"kind": "cyclic", "target_strain": 0.3})").empty());
  EXPECT_FALSE(check(R"({"kind": "cyclic"})").empty());
  EXPECT_FALSE(check(R"({"kind": "relaxation", "target_strain": 0.3})").empty());
  EXPECT_FALSE(check(R"({"kind": "monotonic", "hold_time_s": 3})").empty());
  EXPECT_FALSE(check(R"({"kind": "twisting"})").empty());
  EXPECT_FALSE(check(R"({"kind": "cyclic", "target_strain": 1.2})").empty());
}

TEST(RecordingsMetadata, SyntheticSetsMustSayHowTheyWereMade) {
  std::string text = kManifest;
  text.replace(text.find("\"version\": 1,"), 13, "\"version\": 1, \"synthetic\": true,");
  std::vector<Issue> issues;
  parse_manifest(doc(text), issues);
  ASSERT_FALSE(issues.empty());
  EXPECT_NE(format_issues(issues).find("provenance"), std::string::npos);
}

TEST(RecordingsMetadata, DiameterMustBeDeterminable) {
  const std::string text = R"({"format": "tetragel-recording", "version": 1, "replicate": "r1",
      "rate_mm_s": 1, "protocol": {"kind": "monotonic"}})";
  std::vector<Issue> issues;
  bool synthetic = false;
  EXPECT_FALSE(parse_sidecar(json::parse_document(text, "y.json"), "y.csv", issues, synthetic));
  ASSERT_EQ(issues.size(), 1u);
  EXPECT_NE(issues[0].message.find("start_height_mm"), std::string::npos);
  // Height displacements measure the diameter themselves.
  const std::string height = R"({"format": "tetragel-recording", "version": 1, "replicate": "r1",
      "rate_mm_s": 1, "protocol": {"kind": "monotonic"}, "displacement": "height"})";
  issues.clear();
  EXPECT_TRUE(parse_sidecar(json::parse_document(height, "z.json"), "z.csv", issues, synthetic));
}

TEST(RecordingsMetadata, UnknownPropertiesAndDuplicateFilesAreErrors) {
  std::string text = kManifest;
  text.replace(text.find("\"batch\": \"B8\""), 13, "\"bacth\": \"B8\"");
  std::vector<Issue> issues;
  parse_manifest(doc(text), issues);
  ASSERT_FALSE(issues.empty());
  EXPECT_NE(format_issues(issues).find("bacth"), std::string::npos);

  std::string twice = kManifest;
  twice.replace(twice.find("\"file\": \"b.csv\""), 15, "\"file\": \"a.csv\"");
  issues.clear();
  parse_manifest(doc(twice), issues);
  ASSERT_EQ(issues.size(), 1u) << format_issues(issues);
  EXPECT_NE(issues[0].message.find("listed twice"), std::string::npos);
  EXPECT_EQ(issues[0].line, 11);  // the second entry, where the repeated name stands
}

TEST(RecordingsMetadata, FilesMustStayInsideTheFolder) {
  std::string text = kManifest;
  text.replace(text.find("\"file\": \"a.csv\""), 15, "\"file\": \"../a.csv\"");
  std::vector<Issue> issues;
  parse_manifest(doc(text), issues);
  ASSERT_EQ(issues.size(), 1u) << format_issues(issues);
  EXPECT_NE(issues[0].message.find("pattern"), std::string::npos);
}

TEST(RecordingsMetadata, MetadataRoundTripsThroughJson) {
  RecordingMetadata m;
  m.replicate = "r07";
  m.rate_mm_s = 0.15;
  m.protocol = {ProtocolKind::kCyclic, 0.3, std::nullopt};
  m.precompression_speed_mm_s = 0.2;
  m.age_days = 351;
  m.measured_diameter_mm = 2.44;
  m.apparent_poisson_ratio = 0.103;
  const RecordingMetadata back = metadata_from_json(to_json(m));
  EXPECT_EQ(back.replicate, "r07");
  EXPECT_EQ(back.protocol.kind, ProtocolKind::kCyclic);
  EXPECT_EQ(back.protocol.target_strain, 0.3);
  EXPECT_EQ(back.age_days, 351.0);
  EXPECT_EQ(back.measured_diameter_mm, 2.44);
  EXPECT_EQ(back.apparent_poisson_ratio, 0.103);
  EXPECT_FALSE(back.batch.has_value());
}

}  // namespace
}  // namespace tetragel::recordings
