// tetragel synth's --stiffness-factor: a set written with every force of the truth times f is
// the same set as without it, each force times f (instrument noise, offset and ringing off, so
// that nothing but the factor differs), and the factor is recorded in the manifest.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <string>

#include "orchestrator/recordings/import.h"
#include "orchestrator/recordings/issues.h"
#include "orchestrator/recordings/synth/synthesizer.h"
#include "orchestrator/recordings/synth/truth.h"

namespace tetragel::recordings {
namespace {

namespace fs = std::filesystem;

TEST(RecordingsSynthFactor, EveryForceIsTheTruthsTimesTheFactor) {
  const fs::path root =
      fs::temp_directory_path() / ("tetragel_factor_" + std::to_string(::getpid()));
  fs::remove_all(root);
  SynthOptions o;
  o.rates_mm_s = {1.0};
  o.replicates = 2;
  o.command = "test";
  o.instrument.force_noise_n = 0.0;
  o.instrument.force_offset_sd_n = 0.0;
  o.instrument.ringing_amplitude_n = 0.0;
  // A step this fine is printed with 9 digits (it was printed as whole newtons once).
  o.instrument.force_resolution_n = 1e-9;
  const auto truth = make_paper_truth();
  write_synthetic_set(*truth, o, root / "plain");
  o.stiffness_factor = 1.5;
  write_synthetic_set(*truth, o, root / "stiff");
  const RecordingSet plain = read_recording_set(root / "plain", "plain");
  const RecordingSet stiff = read_recording_set(root / "stiff", "stiff");
  ASSERT_EQ(plain.recordings.size(), 2u);
  ASSERT_EQ(stiff.recordings.size(), 2u);
  std::size_t compared = 0;
  for (std::size_t r = 0; r < 2; ++r) {
    const Samples& a = plain.recordings[r].samples;
    const Samples& b = stiff.recordings[r].samples;
    ASSERT_EQ(a.size(), b.size());
    for (std::size_t i = 0; i < a.size(); ++i) {
      ASSERT_EQ(a.displacement_mm[i], b.displacement_mm[i]) << i;
      if (a.force_n[i] < 1e-3) continue;
      EXPECT_NEAR(b.force_n[i] / a.force_n[i], 1.5, 1e-5) << i;
      ++compared;
    }
  }
  EXPECT_GT(compared, 100u);
  EXPECT_EQ(stiff.manifest.at("provenance").at("stiffness_factor"), 1.5);
  o.stiffness_factor = 0.0;
  EXPECT_THROW(write_synthetic_set(*truth, o, root / "zero"), InvalidInput);
  EXPECT_FALSE(fs::exists(root / "zero" / "manifest.json"));
  fs::remove_all(root);
}

}  // namespace
}  // namespace tetragel::recordings
