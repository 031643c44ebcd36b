#pragma once
// Stress relaxation at constant compression: the probe stops at the target strain and holds;
// the force decays. Metrics: F(t)/F(t0) from the start of the hold, the times to 50% and 80%
// of the total drop over the hold, and two fitted laws,
//   two-term exponential:  F/F0 = c + a1 exp(-t/tau1) + a2 exp(-t/tau2)   (tau1 <= tau2)
//   stretched exponential: F/F0 = c + (1 - c) exp(-(t/tau)^beta)          (0 < beta <= 1)
// The paper's experiments relax over ~130 s; its DEM model far faster.
#include <cstddef>
#include <optional>
#include <span>
#include <vector>

namespace tetragel::recordings {

struct TwoTermExponential {
  double c = 0.0, a1 = 0.0, tau1_s = 0.0, a2 = 0.0, tau2_s = 0.0;
  double rmse = 0.0;  // of F/F0
};

struct StretchedExponential {
  double c = 0.0, tau_s = 0.0, beta = 0.0;
  double rmse = 0.0;  // of F/F0
};

struct RelaxationOptions {
  // The hold starts at the first sample whose travel is within this of the maximum travel:
  // twice the instrument's 1 um displacement resolution.
  double hold_tolerance_mm = 0.002;
  // Running-average length [samples] for F(t0) and the drop times.
  std::size_t window = 11;
};

struct RelaxationMetrics {
  std::size_t hold_start_index = 0;
  double hold_start_time_s = 0.0;
  double hold_duration_s = 0.0;
  double peak_force_n = 0.0;    // F(t0), smoothed
  double final_ratio = 0.0;     // F(end)/F(t0), smoothed
  std::optional<double> t50_s;  // time from t0 to 50% of the total drop F(t0) - F(end)
  std::optional<double> t80_s;
  std::optional<TwoTermExponential> two_term;
  std::optional<StretchedExponential> stretched;
};

// Times since the start of the hold at which a decaying force first falls to
// F0 - fraction (F0 - F_end), linearly interpolated; `force` is smoothed by the caller.
std::optional<double> drop_time(std::span<const double> time_s, std::span<const double> force,
                                double fraction);

std::optional<TwoTermExponential> fit_two_term_exponential(std::span<const double> time_s,
                                                           std::span<const double> ratio);
std::optional<StretchedExponential> fit_stretched_exponential(std::span<const double> time_s,
                                                              std::span<const double> ratio);

// `travel_mm` grows with compression, `force_n` is baseline-subtracted. nullopt when the
// recording has no hold (the travel never stays at its maximum).
std::optional<RelaxationMetrics> analyse_relaxation(std::span<const double> time_s,
                                                    std::span<const double> travel_mm,
                                                    std::span<const double> force_n,
                                                    const RelaxationOptions& options = {});

}  // namespace tetragel::recordings
