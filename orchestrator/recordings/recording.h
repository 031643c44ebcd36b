#pragma once
// A laboratory (or synthetic) compression recording as tetragel holds it after import: the
// samples in fixed units (s, mm, N) and the test's metadata. The on-disk format is described in
// docs/recordings.md and schemas/recording-manifest.schema.json.
#include <cstddef>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace tetragel::recordings {

// One column per quantity, equal lengths, time strictly increasing. Displacement is the probe's
// travel from its start position (positive downwards, i.e. compressing) or its height above the
// lower plate, as RecordingMetadata::displacement says.
struct Samples {
  std::vector<double> time_s;
  std::vector<double> displacement_mm;
  std::vector<double> force_n;

  std::size_t size() const { return time_s.size(); }
  bool empty() const { return time_s.empty(); }
  void reserve(std::size_t n);
  void push_back(double time, double displacement, double force);
};

enum class ProtocolKind { kMonotonic, kCyclic, kRelaxation };

std::string_view to_string(ProtocolKind kind);
// Throws std::invalid_argument for anything but "monotonic", "cyclic", "relaxation".
ProtocolKind protocol_kind_from_string(std::string_view text);

struct Protocol {
  ProtocolKind kind = ProtocolKind::kMonotonic;
  // Cyclic: the strain at which loading turns into unloading (required).
  // Relaxation: the strain at which the probe stops and holds (informative; the hold is found
  // in the data).
  std::optional<double> target_strain;
  // Relaxation: how long the probe holds its position (required).
  std::optional<double> hold_time_s;
};

enum class DisplacementKind {
  kTravel,  // probe travel from its start position, growing as the bead is compressed
  kHeight,  // probe height above the lower plate, shrinking as the bead is compressed
};

std::string_view to_string(DisplacementKind kind);
DisplacementKind displacement_kind_from_string(std::string_view text);

struct RecordingMetadata {
  std::string replicate;   // unique within the set for one rate and protocol, e.g. "r03"
  double rate_mm_s = 0.0;  // test (compression) speed
  Protocol protocol;
  std::optional<double> precompression_speed_mm_s;  // the paper: 0.20 mm/s in all tests
  std::optional<std::string> batch;
  std::optional<double> age_days;
  // Diameter measured independently (calliper, image); used for strain when the contact point
  // cannot give one (no start height).
  std::optional<double> measured_diameter_mm;
  // Height of the probe above the lower plate at the first sample (the instrument's fixed start
  // position). With travel displacements it turns the contact point into a diameter.
  std::optional<double> start_height_mm;
  DisplacementKind displacement = DisplacementKind::kTravel;
  // Apparent Poisson ratio for Y_app = Y*_app (1 - nu^2); the paper: 0.103 +- 0.031.
  std::optional<double> apparent_poisson_ratio;
};

struct Recording {
  std::string file_name;  // relative to the set's folder
  std::string file_sha256;
  std::optional<std::string> metadata_file;  // the sidecar JSON, when the set has no manifest
  std::optional<std::string> metadata_sha256;
  RecordingMetadata metadata;
  // The recording's metadata as resolved at import (manifest defaults applied, CSV dialect and
  // any "truth" block of a synthetic set included), kept verbatim in the database.
  nlohmann::json metadata_json;
  Samples samples;
};

struct RecordingSet {
  std::string name;
  bool synthetic = false;
  std::optional<std::string> description;
  std::filesystem::path source_dir;
  std::optional<std::string> manifest_file;
  std::optional<std::string> manifest_sha256;
  nlohmann::json manifest;  // null when the set came with sidecar files
  std::vector<Recording> recordings;
};

// The label every output of a synthetic set carries, so that nobody mistakes it for laboratory
// data.
inline constexpr std::string_view kSyntheticLabel =
    "SYNTHETIC (instrument simulator output, not laboratory data)";

}  // namespace tetragel::recordings
