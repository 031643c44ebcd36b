#pragma once
// The texture analyser as the instrument simulator sees it: sampling, resolution, noise, the
// approach at the pre-compression speed, the switch to the test speed, the stop conditions and
// the start-of-motion ringing the paper mentions ("inherent noise and oscillations at the
// beginning of each compression measurement"). Values the paper states are the defaults;
// the ones it does not state are marked as assumptions.
#include <nlohmann/json.hpp>
#include <optional>
#include <random>

#include "orchestrator/recordings/recording.h"
#include "orchestrator/recordings/synth/scatter.h"
#include "orchestrator/recordings/synth/truth.h"

namespace tetragel::recordings {

struct InstrumentModel {
  double sample_rate_hz = 500.0;              // the paper: up to 500 points per second
  double force_resolution_n = 0.001;          // the paper: ~1 mN
  double displacement_resolution_mm = 0.001;  // the paper: ~1 um
  // Assumed: noise before quantisation, load-cell offset scatter (the analysis subtracts the
  // baseline), the ringing after each speed change.
  double force_noise_n = 0.0003;
  double displacement_noise_mm = 0.0002;
  double force_offset_sd_n = 0.002;
  double ringing_amplitude_n = 0.0005;
  double ringing_frequency_hz = 20.0;
  double ringing_decay_s = 0.03;
  double stop_force_n = 100.0;              // the paper's stop condition
  double precompression_speed_mm_s = 0.20;  // the paper: pre-compression at 0.20 mm/s
  // Assumed: the probe covers this travel at the pre-compression speed before switching to
  // the test speed (before contact with the default start height).
  double precompression_travel_mm = 0.05;
  // The fixed start position above the lower plate; beads of different size therefore start
  // at different, unknown gaps.
  double start_height_mm = 2.40;
  // Keep only every k-th sample with k = floor(rate_hz * resolution / speed): at slow test
  // speeds the 1 um resolution repeats the same displacement over several samples. Used to
  // keep shipped data small; off by default.
  bool decimate = false;
  // Frame compliance: the recorded travel includes the frame's deflection F / k_c on top of the
  // bead's compression (the probe's program is the bead's; a fraction of a percent off for the
  // crosshead's speed). 0: a rigid frame (the default; the paper does not state it).
  double frame_stiffness_n_per_m = 0.0;

  nlohmann::json to_json() const;
};

// What a cyclic test does after the turning point: the unloading force falls from the peak to
// zero at a residual strain eps_r = residual_fraction * eps_max along
// F_u = F_peak ((eps - eps_r) / (eps_max - eps_r))^exponent.
struct UnloadingModel {
  double residual_fraction = 0.3;
  double exponent = 2.0;
  nlohmann::json to_json() const;
};

// What a relaxation test does during the hold: F(t) = F0 (c + (1 - c) exp(-(t/tau)^beta)).
// Assumed defaults (the paper shows the experiment relaxing over ~130 s without a fitted law).
struct RelaxationModel {
  double remaining_fraction = 0.45;
  double tau_s = 15.0;
  double beta = 0.6;
  nlohmann::json to_json() const;
};

struct TestPlan {
  double rate_mm_s = 3.0;
  Protocol protocol;
  // Monotonic tests stop here at the latest (or at the stop force, or where the truth ends).
  double max_strain = 0.6;
  // Cyclic: how long the recording continues after the force is back to zero.
  double after_unloading_s = 0.2;
};

// The bead and the truth actually used for one synthetic recording.
struct SynthTruth {
  double diameter_mm = 0.0;
  double contact_travel_mm = 0.0;  // start height - diameter
  double contact_time_s = 0.0;
  double force_offset_n = 0.0;
  StiffnessDraw stiffness;
  nlohmann::json to_json() const;
};

struct SynthRecording {
  Samples samples;
  SynthTruth truth;
};

SynthRecording simulate_recording(const BeadLaw& law, double diameter_mm, const TestPlan& plan,
                                  const InstrumentModel& instrument,
                                  const StiffnessScatter& scatter, const StiffnessDraw& draw,
                                  const UnloadingModel& unloading,
                                  const RelaxationModel& relaxation, std::mt19937_64& rng);

}  // namespace tetragel::recordings
