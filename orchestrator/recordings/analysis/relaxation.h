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
  // The plateau is the samples whose travel is within this of the maximum travel (twice the
  // instrument's 1 um displacement resolution). The hold starts where the loading, a line
  // through the samples of the 10 tolerances below that band, reaches the plateau's median
  // travel (without such a line: at the first sample within the band).
  double hold_tolerance_mm = 0.002;
  // Running-average length [samples] for the drop times and F(t_c).
  std::size_t window = 11;
  // F(t0) is the mean force over this fraction of the hold from its start, at least one sample
  // (0.01 %: 0.5 ms of a 5 s hold, 13 ms of the paper's 130 s; a stretched exponential with
  // beta = 0.6 and tau = 15 s falls 0.5 % over 6 ms, so a longer window lowers F(t0)).
  double t0_fraction = 1e-4;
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
