#include "orchestrator/recordings/synth/synthesizer.h"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <random>
#include <sstream>

#include "orchestrator/recordings/csv.h"
#include "orchestrator/recordings/issues.h"
#include "orchestrator/recordings/metadata.h"
#include "solver/version.h"

namespace tetragel::recordings {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// Digits after the point that print `step` exactly (0.002 -> 3, 0.001 -> 3, 0.0005 -> 4); 9 for
// a step of no quantisation (0) or one finer than that. (A step below 1e-6 used to count as
// "a whole number of units" at 0 digits, and every value was printed rounded to an integer.)
int decimals_for(double step) {
  if (!(step > 0.0)) return 9;
  for (int d = 0; d <= 9; ++d) {
    const double scaled = step * std::pow(10.0, d);
    if (scaled >= 0.5 && std::abs(scaled - std::round(scaled)) < 1e-6 * scaled) return d;
  }
  return 9;
}

void write_file(const fs::path& path, const std::string& text) {
  // Written under a temporary name and renamed, so that a crash never leaves half a file
  // with the final name.
  const fs::path temporary = path.string() + ".partial";
  {
    std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
    if (!out) throw std::runtime_error("cannot write " + temporary.string());
    out << text;
    if (!out) throw std::runtime_error("cannot write " + temporary.string());
  }
  fs::rename(temporary, path);
}

std::string number(double x) {
  std::ostringstream out;
  out << x;
  return out.str();
}

// How far a test's turning or hold strain may lie from the truth runs' own: the replayed branch
// starts at the runs' strain, so a test that turns elsewhere would jump there by the loading
// curve's slope times the difference (~1 % of the force at 0.002 on a bead stiffening as e^(6
// eps)).
constexpr double kBranchStrainTolerance = 0.002;

// A truth with its own unloading branch or hold (a solver run's, solver_truth.h) is replayed
// as it is: the test must turn or hold where the runs did, hold no longer than they held, and
// be of the same kind (the other kind would fall back on an assumed shape behind a real run).
void check_own_branches(const BeadLaw& law, const Protocol& protocol, double d) {
  const double target = protocol.target_strain.value_or(0.3);
  if (law.unloading_force_n) {
    if (protocol.kind == ProtocolKind::kRelaxation)
      throw InvalidInput(
          "the truth's runs are cyclic (they unload, they do not hold): a relaxation test needs "
          "truth runs with a hold");
    const double turn = law.unloading_turn_compression_mm / d;
    if (protocol.kind == ProtocolKind::kCyclic && std::abs(turn - target) > kBranchStrainTolerance)
      throw InvalidInput("--target-strain " + number(target) +
                         ": the truth's runs turned at strain " + number(turn) +
                         " and their unloading branch starts there; synthesise at that strain");
  }
  if (law.hold_force_n) {
    if (protocol.kind == ProtocolKind::kCyclic)
      throw InvalidInput(
          "the truth's runs are relaxation tests (they hold, they do not unload): a cyclic test "
          "needs cyclic truth runs");
    if (protocol.kind != ProtocolKind::kRelaxation) return;
    const double held = law.hold_compression_mm / d;
    if (std::abs(held - target) > kBranchStrainTolerance)
      throw InvalidInput("--target-strain " + number(target) +
                         ": the truth's runs held at strain " + number(held) +
                         "; synthesise at that strain");
    const double wanted = protocol.hold_time_s.value_or(0.0);
    if (wanted > 1.02 * law.hold_duration_s)
      throw InvalidInput("--hold-time " + number(wanted) +
                         " s is longer than the truth's own hold (" + number(law.hold_duration_s) +
                         " s of real time, time_scale x simulated); ask for at most that");
  }
}

void check(bool ok, const std::string& message, std::vector<Issue>& issues) {
  if (!ok) issues.push_back({"", std::nullopt, std::nullopt, message});
}

}  // namespace

std::string synthetic_file_name(ProtocolKind kind, double rate, int replicate) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%s_v%.2f_r%02d.csv", std::string(to_string(kind)).c_str(),
                rate, replicate);
  return buffer;
}

SynthSummary write_synthetic_set(const Truth& truth, const SynthOptions& o, const fs::path& dir) {
  std::vector<Issue> issues;
  check(o.replicates >= 1, "--replicates must be at least 1", issues);
  check(!o.rates_mm_s.empty(), "give at least one rate", issues);
  for (double rate : o.rates_mm_s) check(rate > 0.0, "rates must be positive", issues);
  check(o.max_strain > 0.0 && o.max_strain < 1.0, "--max-strain must lie in (0, 1)", issues);
  check(o.stiffness_factor > 0.0, "--stiffness-factor must be positive", issues);
  check(o.instrument.frame_stiffness_n_per_m >= 0.0,
        "--frame-stiffness must be positive (or 0: a rigid frame)", issues);
  check(o.diameter_mean_mm > 0.0 && o.diameter_sd_mm >= 0.0,
        "the diameter mean must be positive and its sd non-negative", issues);
  if (o.diameters_from_truth) {
    for (double rate : o.rates_mm_s) {
      for (int k = 1; k <= std::max(1, o.replicates); ++k) {
        const std::optional<double> d = truth.replicate_diameter_mm(k, rate);
        check(d.has_value(), "this truth has no bead diameter of its own: give --diameter", issues);
        if (!d) break;
        check(*d < o.instrument.start_height_mm,
              "the start height must clear the truth's bead (" + std::to_string(*d) + " mm)",
              issues);
      }
    }
  } else {
    check(o.diameter_mean_mm + 4.0 * o.diameter_sd_mm < o.instrument.start_height_mm,
          "the start height must clear the largest beads (mean + 4 sd)", issues);
  }
  if (o.protocol.kind != ProtocolKind::kMonotonic) {
    check(o.protocol.target_strain.has_value(), "cyclic and relaxation tests need --target-strain",
          issues);
  }
  if (o.protocol.kind == ProtocolKind::kRelaxation) {
    check(o.protocol.hold_time_s.has_value(), "relaxation tests need --hold-time", issues);
  }
  StiffnessScatter scatter;
  if (!o.cv_targets.empty()) {
    // Bead-size scatter already in the force scatter: none when the beads are the truth's own
    // (whatever scatter their realisations have is the truth's, not the stated CV's).
    const double size_cv = o.diameters_from_truth ? 0.0 : o.diameter_sd_mm / o.diameter_mean_mm;
    try {
      scatter = scatter_from_cv(o.cv_targets, 4.0 * std::log1p(size_cv * size_cv));
    } catch (const std::invalid_argument& error) {
      issues.push_back({"", std::nullopt, std::nullopt, std::string("--cv: ") + error.what()});
    }
  }
  if (fs::exists(dir) && !fs::is_directory(dir)) {
    issues.push_back({dir.string(), std::nullopt, std::nullopt, "exists and is not a folder"});
  } else if (fs::exists(dir) && !o.overwrite) {
    for (const auto& item : fs::directory_iterator(dir)) {
      const auto ext = item.path().extension();
      if (ext == ".csv" || item.path().filename() == kManifestFileName) {
        issues.push_back({dir.string(), std::nullopt, std::nullopt,
                          "already holds recordings (use --overwrite to replace them)"});
        break;
      }
    }
  }
  if (!issues.empty()) throw InvalidInput(std::move(issues));
  fs::create_directories(dir);
  if (o.overwrite) {
    for (const auto& item : fs::directory_iterator(dir)) {
      if (item.path().extension() == ".csv") fs::remove(item.path());
    }
  }

  const InstrumentModel& im = o.instrument;
  const int time_decimals = decimals_for(1.0 / im.sample_rate_hz);
  const int force_decimals = decimals_for(im.force_resolution_n);
  const int displacement_decimals = decimals_for(im.displacement_resolution_mm);

  SynthSummary summary;
  summary.scatter = scatter;
  json entries = json::array();
  for (std::size_t r = 0; r < o.rates_mm_s.size(); ++r) {
    const double rate = o.rates_mm_s[r];
    const auto n = static_cast<std::size_t>(o.replicates);
    // The bead population of a rate: diameters and stiffness draws from one stream per rate,
    // so that moment matching can see all replicates at once.
    std::seed_seq population_seq{static_cast<std::uint32_t>(o.seed),
                                 static_cast<std::uint32_t>(o.seed >> 32),
                                 static_cast<std::uint32_t>(r), 0xbeadu};
    std::mt19937_64 population(population_seq);
    const std::vector<BeadDraw> beads =
        draw_beads(o.diameter_mean_mm, o.diameter_sd_mm, scatter, n, o.match_moments, population);
    for (int k = 1; k <= o.replicates; ++k) {
      // Each recording's instrument noise has its own stream, so adding rates or replicates
      // leaves the others unchanged.
      std::seed_seq seq{static_cast<std::uint32_t>(o.seed),
                        static_cast<std::uint32_t>(o.seed >> 32), static_cast<std::uint32_t>(r),
                        static_cast<std::uint32_t>(k)};
      std::mt19937_64 rng(seq);
      const double d = o.diameters_from_truth ? truth.replicate_diameter_mm(k, rate).value()
                                              : beads[static_cast<std::size_t>(k - 1)].diameter_mm;
      if (!o.diameters_from_truth &&
          !(d > 0.5 * o.diameter_mean_mm && d < o.instrument.start_height_mm)) {
        throw InvalidInput("a drawn bead diameter (" + std::to_string(d) +
                           " mm) lies outside half the mean diameter to the start height (" +
                           std::to_string(o.instrument.start_height_mm) +
                           " mm); lower --diameter-sd");
      }
      const StiffnessDraw draw = beads[static_cast<std::size_t>(k - 1)].stiffness;
      BeadLaw law = truth.replicate_bead(k, d, rate);
      if (o.stiffness_factor != 1.0) {
        const auto scaled = [factor = o.stiffness_factor](std::function<double(double)> f) {
          return std::function<double(double)>(
              [f = std::move(f), factor](double x) { return factor * f(x); });
        };
        law.force_n = scaled(law.force_n);
        if (law.unloading_force_n) law.unloading_force_n = scaled(law.unloading_force_n);
        if (law.hold_force_n) law.hold_force_n = scaled(law.hold_force_n);
      }
      check_own_branches(law, o.protocol, d);
      if (o.protocol.target_strain && *o.protocol.target_strain * d > law.max_compression_mm) {
        throw InvalidInput("--target-strain " + std::to_string(*o.protocol.target_strain) +
                           " lies beyond the truth's range");
      }
      TestPlan plan;
      plan.rate_mm_s = rate;
      plan.protocol = o.protocol;
      plan.max_strain = o.max_strain;
      const SynthRecording rec =
          simulate_recording(law, d, plan, im, scatter, draw, o.unloading, o.relaxation, rng);
      const std::string file = synthetic_file_name(o.protocol.kind, rate, k);
      char bead[160];
      std::snprintf(bead, sizeof bead,
                    "%s at %.2f mm/s, replicate %d: bead diameter %.4f mm, contact at %.4f mm "
                    "travel (the manifest holds the full truth)",
                    std::string(to_string(o.protocol.kind)).c_str(), rate, k, d,
                    rec.truth.contact_travel_mm);
      const std::string text =
          write_recording_csv(rec.samples, time_decimals, displacement_decimals, force_decimals,
                              {std::string(kSyntheticLabel), "generated by: " + o.command, bead});
      write_file(dir / file, text);
      summary.recordings += 1;
      summary.samples += rec.samples.size();
      summary.bytes += text.size();

      char replicate[16];
      std::snprintf(replicate, sizeof replicate, "r%02d", k);
      entries.push_back({{"file", file},
                         {"replicate", replicate},
                         {"rate_mm_s", rate},
                         {"truth", rec.truth.to_json()}});
    }
  }

  RecordingMetadata defaults;
  defaults.protocol = o.protocol;
  defaults.precompression_speed_mm_s = im.precompression_speed_mm_s;
  defaults.batch = o.batch;
  defaults.age_days = o.age_days;
  defaults.start_height_mm = im.start_height_mm;
  defaults.apparent_poisson_ratio = o.apparent_poisson_ratio;
  json defaults_json = to_json(defaults);
  defaults_json.erase("replicate");
  defaults_json.erase("rate_mm_s");

  json manifest{{"format", kManifestFormat},
                {"version", kFormatVersion},
                {"synthetic", true},
                {"description", std::string(kSyntheticLabel) + (o.description.empty() ? "" : ": ") +
                                    o.description},
                {"provenance",
                 {{"generator", "tetragel synth"},
                  {"command", o.command},
                  {"tetragel_version", std::string(kSolverVersion) + " (" + kSolverBuild + ")"},
                  {"seed", o.seed},
                  {"truth", truth.describe()},
                  {"instrument", im.to_json()},
                  {"diameter", o.diameters_from_truth
                                   ? json{{"distribution", "truth"},
                                          {"description",
                                           "each replicate at the diameter of the bead behind "
                                           "its truth (see truth)"}}
                                   : json{{"distribution", "normal"},
                                          {"mean_mm", o.diameter_mean_mm},
                                          {"sd_mm", o.diameter_sd_mm}}},
                  {"stiffness_scatter", scatter.to_json()},
                  {"cv_targets", o.cv_targets},
                  {"max_strain", o.max_strain},
                  {"match_moments", o.match_moments},
                  {"stiffness_factor", o.stiffness_factor},
                  {"unloading", o.unloading.to_json()},
                  {"relaxation", o.relaxation.to_json()}}},
                {"defaults", defaults_json},
                {"recordings", entries}};
  const std::string text = manifest.dump(2) + "\n";
  write_file(dir / kManifestFileName, text);
  summary.bytes += text.size();
  return summary;
}

}  // namespace tetragel::recordings
