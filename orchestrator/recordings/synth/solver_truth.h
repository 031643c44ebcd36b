#pragma once
// Solver results as the instrument simulator's truth: the loading curve of a tetragel-solver
// bead result (docs/results.md: /curve/strain, /curve/force, the `derived` attribute's
// initial_height), either one file or the done realisations of one group of a campaign
// (param set x rate x protocol) found through the results database.
//
// Cyclic and relaxation runs also give their own unloading branch and hold (from /series), which
// the instrument simulator then replays instead of its assumed unloading and relaxation shapes:
// a truth with a hidden mechanism carries its hysteresis and its relaxation into the recordings.
// The hold's time is the run's real time (time_scale x simulated); it is not rescaled with the
// diameter (no law says how a solver bead's relaxation time goes with size).
//
// The bead diameter of a result is its initial height (the gap between the plates at first
// contact, from which the solver's strain is measured): compression H = strain x initial
// height. Other diameters follow by similarity, as for the CSV truth (same strain, force times
// (d/d0)^2). Files are read with orchestrator/stats/result_reader.h, the orchestrator's one
// reader of the result format.
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "orchestrator/recordings/synth/truth.h"

namespace tetragel::recordings {

// One realisation's loading curve and where it came from.
struct SolverCurve {
  std::string file;    // the result file, absolute
  std::string sha256;  // of the file's bytes, computed when it was read
  std::string job_id;  // campaign realisations only
  std::optional<std::uint64_t> seed;
  std::string solver_version;
  double rate_mm_s = 0.0;  // the run's upper-wall speed
  std::string protocol;    // the run's protocol kind (the curve is its loading branch)
  double initial_height_mm = 0.0;
  // The loading curve up to its last finite force (a curve that ended early has NaN beyond the
  // strain it reached); strictly increasing strain from >= 0, force [N].
  std::vector<double> strain, force_n;
  // A cyclic run's own unloading branch (/series samples of phase 2 and the turning point before
  // them), by increasing strain: from where the force returned to zero up to the turn.
  std::vector<double> unloading_strain, unloading_force_n;
  // A relaxation run's own hold (/series phase 3 and the turning point before it): real time
  // since the hold began (time_scale x simulated time) and force, at hold_strain.
  std::vector<double> hold_time_s, hold_force_n;
  double hold_strain = 0.0;
};

// Reads a bead result file. Throws InvalidInput naming the file for anything that is not a
// complete bead result with a usable curve.
SolverCurve read_solver_curve(const std::filesystem::path& path);

// The done realisations of one group of a campaign. A campaign with several groups needs the
// rate (exact match, 1e-9 relative) and/or a param-set id prefix that leave exactly one; the
// error lists the groups. Every file's SHA-256 must equal the one the store recorded for it
// (a changed file is refused: `tetragel repair` re-queues it). Throws InvalidInput.
struct CampaignSelection {
  std::filesystem::path database;
  std::string campaign;
  std::optional<double> rate_mm_s;
  std::string param_set_prefix;
};
struct CampaignRealisations {
  std::string param_set_id;
  double rate_mm_s = 0.0;
  std::string protocol;
  std::size_t jobs_in_group = 0;  // done or not
  std::vector<SolverCurve> curves;
};
CampaignRealisations load_campaign_realisations(const CampaignSelection& selection);
// The groups of one parameter set and protocol at every rate the selection leaves (a rate
// sweep), by rate; the selection must not leave several parameter sets or protocols.
std::vector<CampaignRealisations> load_campaign_rate_groups(const CampaignSelection& selection);

// How a truth made of several realisations serves the replicates.
enum class RealisationUse {
  kCycle,  // replicate k takes realisation (k - 1) mod n: the recordings carry the ensemble's
           // own scatter and bead sizes
  kMean,   // every replicate takes the mean curve (mean force at each strain of the first
           // realisation's grid, up to the shortest curve) at the mean initial height
};

// All curves must share one rate (one group). `source` (file or campaign and group) goes into
// describe() beside each realisation's file and SHA-256. The rate law scales the force with the
// synthetic test rate; rate-independent by default (the curves hold at their own rate).
std::unique_ptr<Truth> make_solver_truth(std::vector<SolverCurve> curves, RealisationUse use,
                                         const RateLaw& rate, nlohmann::json source);

// Serves each test rate by the one-rate truth (native_rate_mm_s) made at that rate; a test
// rate without one is an InvalidInput. For the realisations of a rate sweep: no rate law is
// interpolated between the rates, each is the solver's own.
std::unique_ptr<Truth> make_rate_table_truth(std::vector<std::unique_ptr<Truth>> truths);

}  // namespace tetragel::recordings
