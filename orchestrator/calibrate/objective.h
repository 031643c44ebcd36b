#pragma once
// What a calibration or validation compares: a simulated mean force-strain curve against a target
// curve on the aggregation grid (0.000-0.600, step 0.005), by RMSLE over a strain window.
//
// Targets: the replicate-mean loading curve of a recording set at one rate (monotonic tests,
// analysed by the recordings pipeline with its defaults), or an exponential fit F = a exp(b eps)
// (the paper's Eq. 9 is a = 0.023 N, b = 6.551 at 3 mm/s).
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "orchestrator/recordings/analysis/strain_grid.h"
#include "orchestrator/stats/aggregate.h"
#include "orchestrator/store/database.h"

namespace tetragel::calibrate {

struct Curve {
  std::vector<std::optional<double>> force_n;  // per point of the aggregation grid
};

// The aggregation grid as the recordings pipeline spells it.
recordings::StrainGrid recordings_grid(const stats::StrainGrid& grid);

struct RateCurve {
  double rate_mm_s = 0.0;
  Curve curve;
};

// The target of a calibration (`target` of schemas/campaign.schema.json), one curve per rate it
// names, by increasing rate: one for `rate_mm_s`, one per rate of `rates_mm_s`, and one for an
// exponential (its rate 0: it stands for the campaign's rate). Throws std::invalid_argument when
// the recording set is unknown or has no monotonic replicate at a rate (within the target's
// diameter_mm range, if it gives one; the message names them).
std::vector<RateCurve> target_curves(store::Database& db, const nlohmann::json& target,
                                     const stats::StrainGrid& grid);
// The single curve of a one-rate or exponential target (std::invalid_argument for a target at
// several rates, or as target_curves).
Curve target_curve(store::Database& db, const nlohmann::json& target,
                   const stats::StrainGrid& grid);
// The replicate-mean monotonic curve of a recording set at each rate that has analysed
// replicates, by increasing rate (the set is loaded and analysed once).
// `diameter_mm` [lo, hi] keeps only the replicates whose analysed diameter lies in it (a set of
// two bead batches, one size calibrated); a rate with none left is left out.
struct DiameterRange {
  double lo_mm = 0.0, hi_mm = 0.0;
};
std::vector<RateCurve> recording_mean_curves(
    store::Database& db, const std::string& set, const stats::StrainGrid& grid,
    const std::optional<DiameterRange>& diameter_mm = std::nullopt);
// The curve at `rate_mm_s` (within 1e-9 relative), or null.
const Curve* curve_at(const std::vector<RateCurve>& curves, double rate_mm_s);
// The monotonic rates a recording set holds, increasing.
std::vector<double> recording_rates(store::Database& db, const std::string& set);

// The stored mean envelope of one aggregation group of a campaign (nullopt when the group has no
// done realisation).
std::optional<Curve> simulated_mean_curve(store::Database& db, std::int64_t campaign_id,
                                          const stats::GroupKey& key,
                                          const stats::StrainGrid& grid);

struct Comparison {
  std::optional<double> rmsle_log1p, rmsle_relative;
  std::size_t points = 0;  // grid points of the window where both curves have a value
  // Where in the window the simulation is furthest from the target, in log ratio.
  std::optional<double> worst_strain, worst_ratio;  // ratio = F_sim / F_target there
};
Comparison compare(const Curve& simulated, const Curve& target, const stats::StrainGrid& grid,
                   const recordings::StrainWindow& window);

}  // namespace tetragel::calibrate
