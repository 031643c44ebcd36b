#include "orchestrator/recordings/synth/instrument.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

namespace tetragel::recordings {
namespace {

enum class Phase { kApproach, kDown, kUnload, kHold, kDone };

double quantise(double value, double resolution) {
  return resolution > 0.0 ? std::round(value / resolution) * resolution : value;
}

}  // namespace

nlohmann::json InstrumentModel::to_json() const {
  return {{"sample_rate_hz", sample_rate_hz},
          {"force_resolution_n", force_resolution_n},
          {"displacement_resolution_mm", displacement_resolution_mm},
          {"force_noise_n", force_noise_n},
          {"displacement_noise_mm", displacement_noise_mm},
          {"force_offset_sd_n", force_offset_sd_n},
          {"ringing_amplitude_n", ringing_amplitude_n},
          {"ringing_frequency_hz", ringing_frequency_hz},
          {"ringing_decay_s", ringing_decay_s},
          {"stop_force_n", stop_force_n},
          {"precompression_speed_mm_s", precompression_speed_mm_s},
          {"precompression_travel_mm", precompression_travel_mm},
          {"start_height_mm", start_height_mm},
          {"decimate", decimate},
          {"frame_stiffness_n_per_m", frame_stiffness_n_per_m}};
}

nlohmann::json UnloadingModel::to_json() const {
  return {{"law",
           "F_peak ((eps - eps_r)/(eps_max - eps_r))^exponent, eps_r = residual_fraction eps_max"},
          {"residual_fraction", residual_fraction},
          {"exponent", exponent}};
}

nlohmann::json RelaxationModel::to_json() const {
  return {{"law", "F0 (c + (1 - c) exp(-(t/tau)^beta))"},
          {"remaining_fraction", remaining_fraction},
          {"tau_s", tau_s},
          {"beta", beta}};
}

nlohmann::json SynthTruth::to_json() const {
  return {{"diameter_mm", diameter_mm},         {"contact_travel_mm", contact_travel_mm},
          {"contact_time_s", contact_time_s},   {"force_offset_n", force_offset_n},
          {"stiffness_alpha", stiffness.alpha}, {"stiffness_beta", stiffness.beta}};
}

SynthRecording simulate_recording(const BeadLaw& law, double d, const TestPlan& plan,
                                  const InstrumentModel& im, const StiffnessScatter& scatter,
                                  const StiffnessDraw& draw, const UnloadingModel& unloading,
                                  const RelaxationModel& relaxation, std::mt19937_64& rng) {
  SynthRecording out;
  SynthTruth& truth = out.truth;
  truth.diameter_mm = d;
  truth.contact_travel_mm = im.start_height_mm - d;
  truth.stiffness = draw;
  std::normal_distribution<double> normal;
  truth.force_offset_n = im.force_offset_sd_n * normal(rng);

  const double gap = truth.contact_travel_mm;
  const double v = plan.rate_mm_s;
  const ProtocolKind kind = plan.protocol.kind;
  const double turn_strain = kind == ProtocolKind::kMonotonic
                                 ? plan.max_strain
                                 : plan.protocol.target_strain.value_or(0.3);
  const double turn_travel = gap + std::min(turn_strain * d, law.max_compression_mm);
  // The truth's own unloading branch ends where its force returned to zero.
  const double residual_strain = law.unloading_force_n ? law.unloading_zero_compression_mm / d
                                                       : unloading.residual_fraction * turn_strain;
  const double dt = 1.0 / im.sample_rate_hz;
  // A solver truth's own branches are recorded with their own shape from the loading's force at
  // the turn (below): their values at the turn, once.
  const double unloading_at_turn =
      law.unloading_force_n ? law.unloading_force_n(turn_travel - gap) : 0.0;
  const double hold_at_turn = law.hold_force_n ? law.hold_force_n(0.0) : 0.0;

  const auto loading_force = [&](double travel) {
    const double h = travel - gap;
    if (h <= 0.0) return 0.0;
    return law.force_n(h) * draw.factor(scatter, h / d);
  };

  Phase phase = im.precompression_travel_mm > 0.0 ? Phase::kApproach : Phase::kDown;
  double travel = 0.0;
  double t = 0.0;
  std::vector<double> events{0.0};  // speed changes, each starting a ringing
  bool contact_seen = false;
  double peak_force = 0.0;
  double turn_time = 0.0;
  double unload_end_travel = 0.0;

  const auto note_contact = [&](double travel_before, double travel_after, double t_before,
                                double duration) {
    if (!contact_seen && travel_before <= gap && travel_after > gap) {
      contact_seen = true;
      truth.contact_time_s =
          t_before + duration * (gap - travel_before) / (travel_after - travel_before);
    }
  };

  std::size_t i = 0;
  while (true) {
    // Advance the probe from the previous sample to this one, switching phases exactly where
    // they change.
    if (i > 0) {
      double remaining = dt;
      double clock = t;
      while (remaining > 0.0 && phase != Phase::kDone) {
        if (phase == Phase::kApproach) {
          const double distance = im.precompression_travel_mm - travel;
          const double needed = distance / im.precompression_speed_mm_s;
          const double used = std::min(needed, remaining);
          const double before = travel;
          travel += im.precompression_speed_mm_s * used;
          note_contact(before, travel, clock, used);
          clock += used;
          remaining -= used;
          if (needed <= used) {
            phase = Phase::kDown;
            events.push_back(clock);
          }
        } else if (phase == Phase::kDown) {
          const double needed = (turn_travel - travel) / v;
          const double used = std::min(std::max(needed, 0.0), remaining);
          const double before = travel;
          travel += v * used;
          note_contact(before, travel, clock, used);
          clock += used;
          remaining -= used;
          if (needed <= used) {
            peak_force = loading_force(turn_travel);
            turn_time = clock;
            events.push_back(clock);
            if (kind == ProtocolKind::kMonotonic) {
              phase = Phase::kDone;
            } else if (kind == ProtocolKind::kCyclic) {
              phase = Phase::kUnload;
              unload_end_travel = gap + residual_strain * d - v * plan.after_unloading_s;
            } else {
              phase = Phase::kHold;
            }
          }
        } else if (phase == Phase::kUnload) {
          const double needed = (travel - unload_end_travel) / v;
          const double used = std::min(std::max(needed, 0.0), remaining);
          travel -= v * used;
          clock += used;
          remaining -= used;
          if (needed <= used) phase = Phase::kDone;
        } else if (phase == Phase::kHold) {
          const double needed = plan.protocol.hold_time_s.value_or(0.0) - (clock - turn_time);
          const double used = std::min(std::max(needed, 0.0), remaining);
          clock += used;
          remaining -= used;
          if (needed <= used) phase = Phase::kDone;
        }
      }
      if (phase == Phase::kDone) break;
      t = static_cast<double>(i) * dt;
    }

    double force = 0.0;
    const double strain = (travel - gap) / d;
    if (phase == Phase::kApproach || phase == Phase::kDown) {
      force = loading_force(travel);
    } else if (phase == Phase::kUnload && law.unloading_force_n) {
      // The truth's own branch, scaled to start at the recorded force of the turn: a solver run's
      // loading curve is its strain grid's reading and its branches its series', which differ at
      // the turn by a fluctuation (up to ~30 % on the small beads); unscaled, that step would be
      // recorded as an unloading (or, below, a relaxation) the truth does not have.
      force = unloading_at_turn > 0.0
                  ? peak_force * law.unloading_force_n(travel - gap) / unloading_at_turn
                  : 0.0;
    } else if (phase == Phase::kUnload) {
      const double x = (strain - residual_strain) / (turn_strain - residual_strain);
      force = x > 0.0 ? peak_force * std::pow(std::min(x, 1.0), unloading.exponent) : 0.0;
    } else if (phase == Phase::kHold && law.hold_force_n) {
      // The truth's own relaxation F(t)/F(0), from the recorded force of the turn.
      force = hold_at_turn > 0.0
                  ? peak_force * law.hold_force_n(std::max(0.0, t - turn_time)) / hold_at_turn
                  : 0.0;
    } else if (phase == Phase::kHold) {
      const double th = std::max(0.0, t - turn_time);
      force = peak_force * (relaxation.remaining_fraction +
                            (1.0 - relaxation.remaining_fraction) *
                                std::exp(-std::pow(th / relaxation.tau_s, relaxation.beta)));
    }
    const bool stop = force >= im.stop_force_n;
    double ringing = 0.0;
    for (double e : events) {
      if (t >= e) {
        const double age = t - e;
        ringing += im.ringing_amplitude_n * std::exp(-age / im.ringing_decay_s) *
                   std::sin(2.0 * std::numbers::pi * im.ringing_frequency_hz * age);
      }
    }
    const double measured_force =
        quantise(force + ringing + truth.force_offset_n + im.force_noise_n * normal(rng),
                 im.force_resolution_n);
    const double deflection_mm =
        im.frame_stiffness_n_per_m > 0.0 ? 1e3 * force / im.frame_stiffness_n_per_m : 0.0;
    const double measured_travel =
        quantise(travel + deflection_mm + im.displacement_noise_mm * normal(rng),
                 im.displacement_resolution_mm);
    out.samples.push_back(t, measured_travel, measured_force);
    if (stop) break;
    ++i;
  }

  if (im.decimate && v > 0.0) {
    const auto keep = static_cast<std::size_t>(
        std::max(1.0, std::floor(im.sample_rate_hz * im.displacement_resolution_mm / v + 1e-9)));
    if (keep > 1) {
      Samples thinned;
      for (std::size_t j = 0; j < out.samples.size(); j += keep) {
        thinned.push_back(out.samples.time_s[j], out.samples.displacement_mm[j],
                          out.samples.force_n[j]);
      }
      out.samples = std::move(thinned);
    }
  }
  return out;
}

}  // namespace tetragel::recordings
