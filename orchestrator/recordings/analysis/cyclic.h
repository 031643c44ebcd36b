#pragma once
// One load-unload cycle: the probe compresses to a target strain and returns at the same
// speed until the force is back to zero. Metrics:
//   loading work W_l = integral of F ds while the probe advances (contact to turning point),
//   unloading work W_u = integral of F |ds| on the way back (to zero force),
//   hysteresis = W_l - W_u (energy dissipated in the cycle), loss ratio = hysteresis / W_l,
//   residual strain = strain where the unloading force returns to zero (plastic set): the
//   zero of a power law F = k (s - s_r)^m fitted to the unloading foot, since the force
//   crosses any detectable threshold before it reaches zero.
// Works are in N mm = mJ. The loop's shape, for the diagnosis's overlays: both branches'
// smoothed force over the loading's peak force, F / F_peak, averaged over strain bins of
// kCycleBinStrain from 0 (bin k holds strains [k w, (k + 1) w)).
#include <cstddef>
#include <optional>
#include <span>
#include <vector>

namespace tetragel::recordings {

struct CyclicOptions {
  // "Zero force" on the unloading branch [N]: 1 mN, the instrument's resolution and ~8 sigma
  // of the averaged noise.
  double zero_force_n = 0.001;
  std::size_t window = 11;  // running average of the force [samples]
  // The unloading foot: the samples below this fraction of the peak force.
  double tail_fraction = 0.25;
};

struct CyclicMetrics {
  std::size_t turn_index = 0;
  double max_strain = 0.0;
  double loading_work_mj = 0.0;
  double unloading_work_mj = 0.0;
  double hysteresis_mj = 0.0;
  double loss_ratio = 0.0;
  // nullopt when the record ends before the force is back to zero.
  std::optional<double> residual_strain;
  // Where the smoothed unloading force crosses zero_force_n.
  std::optional<double> threshold_residual_strain;
  // F / F_peak per strain bin (kCycleBins of kCycleBinStrain), loading (contact to the turn)
  // and unloading (the turn to zero force); nullopt where a branch has no sample in a bin.
  std::vector<std::optional<double>> loading_ratio, unloading_ratio;
};

constexpr std::size_t kCycleBins = 60;
constexpr double kCycleBinStrain = 0.01;

// `travel_mm` grows with compression, `force_n` is baseline-subtracted; the strain is
// (travel - contact_travel_mm) / diameter_mm. nullopt when there is no turning point (the
// travel never decreases after its maximum) or the contact lies beyond it.
std::optional<CyclicMetrics> analyse_cycle(std::span<const double> travel_mm,
                                           std::span<const double> force_n,
                                           double contact_travel_mm, double diameter_mm,
                                           const CyclicOptions& options = {});

}  // namespace tetragel::recordings
