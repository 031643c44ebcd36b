#pragma once
// The paper's analysis pipeline (section 2.1), one recording at a time and then per rate:
//   baseline and trigger (contact.h) -> contact onset and Y*_app (hertz.h) -> diameter and
//   strain -> loading curve on the strain grid (strain_grid.h) -> exponential fit ->
//   relaxation (relaxation.h) or cycle (cyclic.h) metrics -> replicate statistics per rate.
// Each step is a small function of its own; this file only wires them together.
#include <optional>
#include <string>
#include <vector>

#include "orchestrator/recordings/analysis/contact.h"
#include "orchestrator/recordings/analysis/cyclic.h"
#include "orchestrator/recordings/analysis/hertz.h"
#include "orchestrator/recordings/analysis/relaxation.h"
#include "orchestrator/recordings/analysis/strain_grid.h"
#include "orchestrator/recordings/recording.h"

namespace tetragel::recordings {

enum class ContactMethod {
  kHertzOnset,  // the onset of the fitted Hertz law (default; matches the simulation's strain
                // origin, the first sample with non-zero wall force)
  kTrigger,     // the paper's rule taken literally: the trigger point is strain zero
};

struct AnalysisOptions {
  ContactOptions contact;
  ContactMethod contact_method = ContactMethod::kHertzOnset;
  HertzOptions hertz;  // free_onset is set from contact_method
  StrainGrid grid;
  // The exponential fit's window: the paper's comparison window (RMSLE over 0.10-0.50), where
  // Eq. (9) is used.
  StrainWindow exponential_window{0.10, 0.50};
  // Overrides the recordings' apparent_poisson_ratio for Y_app = Y*_app (1 - nu^2).
  std::optional<double> poisson_ratio;
  RelaxationOptions relaxation;
  CyclicOptions cyclic;
  // Strains at which per-rate force statistics (mean, CV) are reported.
  std::vector<double> report_strains{0.2, 0.4, 0.5};
};

enum class DiameterSource {
  kContact,   // start height (or height at contact) minus the contact point
  kMeasured,  // the metadata's measured_diameter_mm (no start height given)
};

struct RecordingAnalysis {
  std::string file;
  RecordingMetadata metadata;
  // Set when the analysis could not finish (no trigger, too short, ...); the fields below are
  // then meaningful only up to the failed step.
  std::optional<std::string> failure;
  std::optional<TriggerPoint> trigger;
  double contact_travel_mm = 0.0;  // in travel coordinates (height recordings: minus height)
  double contact_time_s = 0.0;
  double diameter_mm = 0.0;
  DiameterSource diameter_source = DiameterSource::kContact;
  std::optional<HertzFit> hertz;
  std::optional<double> youngs_modulus_pa;
  std::size_t loading_end_index = 0;
  double max_strain = 0.0;
  std::vector<std::optional<double>> loading_curve;  // force on the grid
  std::optional<ExponentialFit> exponential;
  std::optional<RelaxationMetrics> relaxation;
  std::optional<CyclicMetrics> cyclic;
};

RecordingAnalysis analyse_recording(const Recording& recording, const AnalysisOptions& options);

// Statistics of the replicates of one protocol at one rate.
struct RateGroup {
  ProtocolKind protocol = ProtocolKind::kMonotonic;
  double rate_mm_s = 0.0;
  std::vector<std::size_t> members;  // indices into SetAnalysis::recordings, analysed fine
  std::size_t failed = 0;
  Stats diameter_mm;
  Stats reduced_modulus_pa;
  Stats youngs_modulus_pa;  // n = 0 without a Poisson ratio
  Stats hertz_window_strain;
  std::vector<Stats> envelope;  // per grid point
  // Fit of the replicate mean curve over the grid points every replicate reaches.
  std::optional<ExponentialFit> mean_curve_fit;
  Stats replicate_a_n, replicate_b;  // per-replicate fits
  Stats max_strain;
  // Relaxation
  Stats t50_s, t80_s, final_ratio, stretched_tau_s, stretched_beta;
  // Cyclic
  Stats hysteresis_mj, loss_ratio, residual_strain;
};

struct SetAnalysis {
  std::string name;
  bool synthetic = false;
  AnalysisOptions options;
  std::vector<RecordingAnalysis> recordings;
  std::vector<RateGroup> groups;  // by protocol, then rate
};

SetAnalysis analyse_set(const RecordingSet& set, const AnalysisOptions& options);

// Fills every statistic of `group` from its members (indices into `recordings`): what
// analyse_set does per group, for a subset of a group's replicates too.
void summarise_group(RateGroup& group, const std::vector<RecordingAnalysis>& recordings,
                     const AnalysisOptions& options);

// The envelope statistics at `strain` (nearest grid point), or nullopt off the grid.
std::optional<Stats> envelope_at(const RateGroup& group, const StrainGrid& grid, double strain);

}  // namespace tetragel::recordings
