#pragma once
// Apparent reduced Young's modulus from the Hertz law for a sphere between two rigid plates,
// the paper's Eq. (4)-(5):
//
//   F = (4/3) sqrt(R) Y*_app (H/2)^{3/2},   Y*_app = Y_app / (1 - nu_app^2),   R = d/2,
//
// H the total compression (each plate contact takes H/2). This simplifies to
// F = (Y*/3) sqrt(d) H^{3/2}. Y* carries only the bead's Poisson ratio because the plates are
// rigid.
//
// Fit (after Chan et al., as the paper does it): F is linear in H^{3/2}; the fitting window is
// expanded sequentially from min_window_strain to max_window_strain and the window with the
// lowest RMSE is kept. Unlike the paper, the contact onset H = 0 is a fitted parameter of each
// window by default (free_onset), together with a constant force offset: the trigger point
// lies a few percent of strain after the first touch, and fixing H = 0 there would bias both
// the strain axis and Y*.
#include <cstddef>
#include <functional>
#include <optional>
#include <span>

namespace tetragel::recordings {

// F [N] for Y* [Pa], diameter d [m] and compression H [m]; 0 for H <= 0.
double hertz_force(double reduced_modulus_pa, double diameter_m, double compression_m);

// Y* = Y_app / (1 - nu^2) and back.
double reduced_modulus(double youngs_modulus_pa, double poisson_ratio);
double youngs_modulus(double reduced_modulus_pa, double poisson_ratio);

struct HertzOptions {
  // Candidate window ends, as strain beyond the (preliminary) onset. The search starts at 5%,
  // the lower end of the range where the paper finds Hertz valid ("usually up to about
  // 5-10%"): below it the RMSE of short windows is pure noise and its minimum would pick the
  // shortest, least informative window.
  double min_window_strain = 0.05;
  double max_window_strain = 0.15;
  double window_step_strain = 0.0025;
  // How far before the trigger point the onset may lie, as strain.
  double onset_search_strain = 0.15;
  // Window of the preliminary onset fit that anchors the candidate windows, as strain past
  // the trigger point.
  double preliminary_window_strain = 0.03;
  bool free_onset = true;
};

struct HertzFit {
  double onset_travel_mm = 0.0;     // travel at H = 0 (the contact point)
  double diameter_mm = 0.0;         // diameter at that onset
  double reduced_modulus_pa = 0.0;  // Y*_app
  double window_end_strain = 0.0;   // the chosen window, as strain from the onset
  double rmse_n = 0.0;              // of the in-contact samples of the chosen window
  std::size_t samples = 0;          // in-contact samples of the chosen window
  // The free-onset fit also fits a constant offset of the force (F = c + k H^{3/2}): the
  // baseline taken from the first samples carries the start-of-motion ringing and the 1 mN
  // quantisation, and at slow rates a 0.3 mN error there moves the onset by ~20 um. The
  // analysis subtracts it from the force like the baseline.
  double baseline_offset_n = 0.0;
};

// `travel_mm` must grow with compression over the loading branch (smoothed; see analysis.cpp),
// `force_n` is baseline-subtracted, `trigger_index` from find_trigger. `diameter_at_onset`
// maps an onset travel to the bead diameter (start height minus onset, or a measured value).
// nullopt when the loading branch does not reach min_window_strain past the onset.
std::optional<HertzFit> fit_hertz(std::span<const double> travel_mm,
                                  std::span<const double> force_n, std::size_t trigger_index,
                                  const std::function<double(double)>& diameter_at_onset,
                                  const HertzOptions& options = {});

}  // namespace tetragel::recordings
