#pragma once
// tetragel synth: a set of synthetic recordings in the import format (manifest.json plus one
// CSV per test), every file marked synthetic and carrying the command that made it.
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "orchestrator/recordings/recording.h"
#include "orchestrator/recordings/synth/instrument.h"
#include "orchestrator/recordings/synth/scatter.h"
#include "orchestrator/recordings/synth/truth.h"

namespace tetragel::recordings {

struct SynthOptions {
  std::vector<double> rates_mm_s{0.10, 0.15, 0.30, 0.50, 1.00, 3.00};
  int replicates = 10;
  Protocol protocol;
  double max_strain = 0.6;
  std::uint64_t seed = 1;
  // Bead diameters: normal around the paper's 2.22 mm; the sd is assumed (the paper reports
  // the mean and the analysed particle count, not the spread).
  double diameter_mean_mm = 2.22;
  double diameter_sd_mm = 0.04;
  // Use the diameter of the bead behind each replicate's truth (Truth::replicate_diameter_mm:
  // a solver result's initial height) instead of drawing one; the truth must have them.
  bool diameters_from_truth = false;
  // (strain, CV) targets of the replicate force scatter; empty: no stiffness scatter.
  std::vector<std::pair<double, double>> cv_targets;
  // Every force of the truth times this (e.g. beads stiffened by storage, exp(beta (age -
  // ref)), for a batch of another age); 1: the truth as it is.
  double stiffness_factor = 1.0;
  InstrumentModel instrument;
  UnloadingModel unloading;
  RelaxationModel relaxation;
  std::string batch = "synthetic";
  std::optional<double> age_days;
  std::optional<double> apparent_poisson_ratio;
  std::string description;  // what the set reconstructs; the synthetic label is added
  std::string command;      // the generating command line, recorded verbatim
  bool overwrite = false;   // replace CSVs and manifest already in the folder
  // Per rate, make the replicates' diameters and stiffness draws match their stated mean,
  // sd and covariance exactly (see draw_stiffness_matched) rather than be one random sample.
  bool match_moments = false;
};

struct SynthSummary {
  std::size_t recordings = 0;
  std::size_t samples = 0;
  std::uintmax_t bytes = 0;
  StiffnessScatter scatter;
};

// Throws InvalidInput for impossible options (a folder with files and no overwrite, CV targets
// that cannot be met, a protocol beyond the truth's range).
SynthSummary write_synthetic_set(const Truth& truth, const SynthOptions& options,
                                 const std::filesystem::path& dir);

// The file name of one recording, e.g. "monotonic_v3.00_r01.csv".
std::string synthetic_file_name(ProtocolKind kind, double rate_mm_s, int replicate);

}  // namespace tetragel::recordings
