// tetragel synth: the instrument simulator.
#include <iostream>
#include <memory>
#include <sstream>

#include "orchestrator/app/cli.h"
#include "orchestrator/app/table.h"
#include "orchestrator/recordings/issues.h"
#include "orchestrator/recordings/synth/solver_truth.h"
#include "orchestrator/recordings/synth/synthesizer.h"

namespace tetragel::app {
namespace {

using namespace tetragel::recordings;

// The experimental replicate CV of the paper's Table 4 (3 mm/s).
const std::vector<std::pair<double, double>> kPaperCv{{0.2, 0.141}, {0.4, 0.0703}, {0.5, 0.0634}};

struct SynthArgs {
  std::string out;
  std::string truth = "paper";
  std::string truth_file;
  double truth_diameter_mm = 2.22;
  // --truth campaign: the group of realisations and how the replicates use them.
  std::string campaign;
  std::optional<double> truth_rate_mm_s;
  std::string param_set;
  std::string realisations = "cycle";
  // Whether the user set these (solver truths otherwise take them from the results).
  bool rates_given = false, diameter_given = false, diameter_sd_given = false;
  std::optional<double> ystar_kpa;
  std::optional<double> a_n;
  std::optional<double> b;
  std::string rate_law = "default";
  std::optional<double> rate_law_n, rate_law_v50, rate_law_vref;
  std::string protocol = "monotonic";
  std::optional<double> target_strain;
  std::optional<double> hold_time_s;
  std::string cv = "none";
  std::string description;
  SynthOptions options;
  Format format = Format::kTable;
};

std::vector<std::pair<double, double>> parse_cv(const std::string& text) {
  if (text == "none") return {};
  if (text == "paper") return kPaperCv;
  std::vector<std::pair<double, double>> out;
  std::stringstream items(text);
  std::string item;
  while (std::getline(items, item, ',')) {
    try {
      const auto colon = item.find(':');
      if (colon == std::string::npos) {
        out.push_back({0.0, std::stod(item)});
      } else {
        out.push_back({std::stod(item.substr(0, colon)), std::stod(item.substr(colon + 1))});
      }
    } catch (const std::exception&) {
      throw UsageError("--cv: cannot read '" + item +
                       "' (use CV, STRAIN:CV,STRAIN:CV,..., paper or none)");
    }
  }
  if (out.size() > 1) {
    for (const auto& [strain, cv] : out) {
      if (!(strain > 0.0)) throw UsageError("--cv: several targets need a strain each");
    }
  }
  return out;
}

RateLaw rate_law_from(const SynthArgs& a, bool default_constant) {
  RateLaw law;
  if (a.rate_law == "constant" || (a.rate_law == "default" && default_constant)) {
    return RateLaw::rate_independent();
  }
  if (a.rate_law_n) law.exponent = *a.rate_law_n;
  if (a.rate_law_v50) law.half_rate_mm_s = *a.rate_law_v50;
  if (a.rate_law_vref) law.reference_rate_mm_s = *a.rate_law_vref;
  return law;
}

nlohmann::json campaign_source(const Context& context, const std::string& campaign,
                               const CampaignRealisations& group) {
  return {{"kind", "campaign"},
          {"database", context.database},
          {"campaign", campaign},
          {"param_set_id", group.param_set_id},
          {"rate_mm_s", group.rate_mm_s},
          {"protocol", group.protocol},
          {"jobs_in_group", group.jobs_in_group},
          {"done_realisations_used", group.curves.size()}};
}

RealisationUse realisation_use(const SynthArgs& a) {
  return a.realisations == "mean" ? RealisationUse::kMean : RealisationUse::kCycle;
}

// The defaults a solver truth brings unless given: its rates, its beads' diameters (each
// replicate its own bead; with only --diameter-sd, drawn around their mean), a description.
void apply_solver_truth_defaults(SynthArgs& a, std::vector<double> rates, double mean_height_mm,
                                 std::string description) {
  SynthOptions& o = a.options;
  if (!a.rates_given) o.rates_mm_s = std::move(rates);
  if (!a.diameter_given && !a.diameter_sd_given) {
    o.diameters_from_truth = true;
  } else if (!a.diameter_given) {
    o.diameter_mean_mm = mean_height_mm;
  }
  if (a.description.empty()) a.description = std::move(description);
}

double mean_initial_height_mm(const std::vector<SolverCurve>& curves) {
  double sum = 0.0;
  for (const SolverCurve& c : curves) sum += c.initial_height_mm;
  return sum / static_cast<double>(curves.size());
}

// The done realisations of a rate sweep: each synthetic rate is served by the realisations run
// at it (no rate law between them).
std::unique_ptr<Truth> rate_table_truth_from(SynthArgs& a, const Context& context,
                                             std::vector<CampaignRealisations> groups) {
  std::vector<std::unique_ptr<Truth>> truths;
  std::vector<double> rates;
  double height_sum = 0.0;
  for (CampaignRealisations& g : groups) {
    height_sum += mean_initial_height_mm(g.curves);
    rates.push_back(g.rate_mm_s);
    nlohmann::json source = campaign_source(context, a.campaign, g);
    truths.push_back(
        make_solver_truth(std::move(g.curves), realisation_use(a), RateLaw{}, std::move(source)));
  }
  const std::size_t n_rates = rates.size();
  apply_solver_truth_defaults(a, std::move(rates), height_sum / static_cast<double>(n_rates),
                              "from the done realisations of campaign '" + a.campaign + "' at " +
                                  std::to_string(n_rates) + " rates (database " + context.database +
                                  ")");
  return make_rate_table_truth(std::move(truths));
}

// A truth made of solver results: one result file, one group of a campaign, or every rate of a
// rate sweep (campaign without --truth-rate).
std::unique_ptr<Truth> solver_truth_from(SynthArgs& a, const Context& context) {
  std::vector<SolverCurve> curves;
  nlohmann::json source;
  std::string description;
  if (a.truth == "solver") {
    if (a.truth_file.empty()) throw UsageError("--truth solver needs --truth-file R.h5");
    curves.push_back(read_solver_curve(a.truth_file));
    source = {{"kind", "result file"}, {"file", curves[0].file}, {"sha256", curves[0].sha256}};
    description =
        "from the tetragel-solver result " + curves[0].file + " (SHA-256 " + curves[0].sha256 + ")";
  } else {
    if (a.campaign.empty()) throw UsageError("--truth campaign needs --campaign NAME");
    CampaignRealisations group;
    if (a.truth_rate_mm_s) {
      group = load_campaign_realisations(
          {context.database, a.campaign, a.truth_rate_mm_s, a.param_set});
    } else {
      std::vector<CampaignRealisations> groups =
          load_campaign_rate_groups({context.database, a.campaign, std::nullopt, a.param_set});
      if (groups.size() > 1) return rate_table_truth_from(a, context, std::move(groups));
      group = std::move(groups.front());
    }
    source = campaign_source(context, a.campaign, group);
    curves = std::move(group.curves);
    description = "from the done realisations of campaign '" + a.campaign + "' (database " +
                  context.database + ")";
  }
  const double mean_height = mean_initial_height_mm(curves);
  auto truth =
      make_solver_truth(std::move(curves), realisation_use(a), rate_law_from(a, true), source);
  apply_solver_truth_defaults(a, {*truth->native_rate_mm_s()}, mean_height, std::move(description));
  return truth;
}

std::unique_ptr<Truth> truth_from(SynthArgs& a, const Context& context) {
  if (a.truth == "solver" || a.truth == "campaign") return solver_truth_from(a, context);
  if (a.truth == "paper") {
    PaperLawParams p;
    if (a.ystar_kpa) p.reduced_modulus_pa = *a.ystar_kpa * 1e3;
    if (a.a_n) p.a_n = *a.a_n;
    if (a.b) p.b = *a.b;
    p.rate = rate_law_from(a, false);
    return make_paper_truth(p);
  }
  if (a.truth == "hertz") {
    HertzLawParams p;
    if (a.ystar_kpa) p.reduced_modulus_pa = *a.ystar_kpa * 1e3;
    p.rate = rate_law_from(a, true);
    return make_hertz_truth(p);
  }
  if (a.truth == "exponential") {
    ExponentialLawParams p;
    if (a.a_n) p.a_n = *a.a_n;
    if (a.b) p.b = *a.b;
    p.rate = rate_law_from(a, false);
    return make_exponential_truth(p);
  }
  if (a.truth_file.empty()) throw UsageError("--truth csv needs --truth-file");
  return load_csv_truth(a.truth_file, a.truth_diameter_mm, rate_law_from(a, true));
}

int run_synth(SynthArgs& a, const Context& context) {
  SynthOptions& o = a.options;
  o.protocol.kind = protocol_kind_from_string(a.protocol);
  o.protocol.target_strain = a.target_strain;
  o.protocol.hold_time_s = a.hold_time_s;
  if (o.protocol.kind == ProtocolKind::kMonotonic && (a.target_strain || a.hold_time_s)) {
    throw UsageError("--target-strain and --hold-time belong to cyclic and relaxation tests");
  }
  if (o.protocol.kind == ProtocolKind::kCyclic && a.hold_time_s) {
    throw UsageError("--hold-time belongs to relaxation tests");
  }
  o.cv_targets = parse_cv(a.cv);
  o.command = context.command_line;
  // Solver truths set their defaults (rate, diameters, description) here.
  const auto truth = truth_from(a, context);
  o.description = a.description;
  if (o.description.empty() && a.truth == "paper") {
    o.description =
        "reconstructed from the published fits of Gibowsky, Maier et al., Materials & Design "
        "2026 (Eq. 9 at 3.00 mm/s; reduced apparent modulus 190-562 kPa over 0.10-3.00 mm/s "
        "with a plateau above 0.5 mm/s" +
        std::string(a.cv == "paper" ? "; replicate CV of Table 4's experiment" : "") + ")";
  }
  const SynthSummary summary = write_synthetic_set(*truth, o, a.out);

  Table table{{{"recordings"},
               {"samples"},
               {"bytes"},
               {"sigma_alpha", 4},
               {"sigma_beta", 4},
               {"correlation", 4}},
              {}};
  table.rows.push_back(row_of(static_cast<std::int64_t>(summary.recordings),
                              static_cast<std::int64_t>(summary.samples),
                              static_cast<std::int64_t>(summary.bytes), summary.scatter.sigma_alpha,
                              summary.scatter.sigma_beta, summary.scatter.correlation));
  if (a.format == Format::kTable) {
    std::cout << "wrote " << summary.recordings << " synthetic recordings to " << a.out << "\n"
              << std::string(kSyntheticLabel) << "\n\n";
  }
  print(std::cout, table, a.format,
        nlohmann::json{
            {"out", a.out}, {"synthetic", true}, {"notice", std::string(kSyntheticLabel)}});
  return kExitOk;
}

}  // namespace

void add_synth_command(CLI::App& app, Context& context) {
  auto args = std::make_shared<SynthArgs>();
  SynthOptions& o = args->options;
  InstrumentModel& im = o.instrument;
  CLI::App* synth = app.add_subcommand(
      "synth",
      "Instrument simulator: turn a force-compression truth into texture-analyser recordings "
      "(manifest.json + one CSV per test, all marked synthetic)");
  synth->add_option("--out", args->out, "Folder to write")->required();
  synth
      ->add_option("--truth", args->truth,
                   "paper: Hertz + Eq. 9 reconstructed from the paper's fits (default); hertz; "
                   "exponential; csv (a tabulated curve, --truth-file); solver (a "
                   "tetragel-solver bead result, --truth-file R.h5); campaign (the done "
                   "realisations of a campaign's group, --campaign)")
      ->check(CLI::IsMember({"paper", "hertz", "exponential", "csv", "solver", "campaign"}));
  synth
      ->add_option("--truth-file", args->truth_file,
                   "--truth csv: CSV with compression (mm) and force (N) columns; --truth "
                   "solver: a bead result file (HDF5)")
      ->check(CLI::ExistingFile);
  synth->add_option("--campaign", args->campaign,
                    "--truth campaign: the campaign whose done realisations are the truth (the "
                    "database is --db)");
  synth->add_option("--truth-rate", args->truth_rate_mm_s,
                    "--truth campaign: the group's rate [mm/s]; without it a rate sweep gives "
                    "every rate, each from its own realisations");
  synth->add_option("--param-set", args->param_set,
                    "--truth campaign: a prefix of the group's param-set id, when the campaign "
                    "has several");
  synth
      ->add_option("--realisations", args->realisations,
                   "--truth campaign: cycle (replicate k takes realisation k mod n, at its "
                   "initial height: the ensemble's own scatter) or mean (the mean curve)")
      ->check(CLI::IsMember({"cycle", "mean"}))
      ->capture_default_str();
  synth
      ->add_option("--truth-diameter", args->truth_diameter_mm,
                   "Bead diameter of the --truth-file curve [mm]")
      ->capture_default_str();
  synth->add_option("--ystar-kpa", args->ystar_kpa,
                    "Reduced apparent modulus at the reference rate [kPa] (paper, hertz; "
                    "default 562)");
  synth->add_option("--a", args->a_n, "Eq. 9 prefactor at the reference rate [N] (default 0.023)");
  synth->add_option("--b", args->b, "Eq. 9 exponent (default 6.551)");
  synth
      ->add_option("--rate-law", args->rate_law,
                   "hill: stiffness ~ v^n/(v^n+v50^n), normalised at v_ref (default for paper "
                   "and exponential); constant (default for hertz and csv)")
      ->check(CLI::IsMember({"default", "hill", "constant"}));
  synth->add_option("--rate-law-n", args->rate_law_n, "Hill exponent n (default 2.57)");
  synth->add_option("--rate-law-v50", args->rate_law_v50, "Hill half rate [mm/s] (default 0.130)");
  synth->add_option("--rate-law-vref", args->rate_law_vref,
                    "Reference rate where the law's values hold [mm/s] (default 3.00)");
  CLI::Option* rates =
      synth
          ->add_option("--rates", o.rates_mm_s, "Test rates [mm/s] (solver truths: the run's rate)")
          ->delimiter(',')
          ->capture_default_str();
  synth->add_option("--replicates", o.replicates, "Recordings per rate")->capture_default_str();
  synth->add_option("--seed", o.seed, "Random seed (same seed, same files)")->capture_default_str();
  synth->add_option("--protocol", args->protocol, "monotonic, cyclic or relaxation")
      ->check(CLI::IsMember({"monotonic", "cyclic", "relaxation"}))
      ->capture_default_str();
  synth
      ->add_option("--target-strain", args->target_strain,
                   "Turning strain (cyclic) or hold strain (relaxation)")
      ->check(CLI::Range(0.0, 0.95));
  synth->add_option("--hold-time", args->hold_time_s, "Hold duration of relaxation tests [s]")
      ->check(CLI::PositiveNumber);
  synth->add_option("--max-strain", o.max_strain, "Monotonic tests stop at this strain")
      ->capture_default_str();
  CLI::Option* diameter =
      synth
          ->add_option("--diameter", o.diameter_mean_mm,
                       "Mean bead diameter [mm] (solver truths: without --diameter and "
                       "--diameter-sd each replicate is the result's own bead, its initial "
                       "height)")
          ->capture_default_str();
  CLI::Option* diameter_sd =
      synth->add_option("--diameter-sd", o.diameter_sd_mm, "Bead diameter standard deviation [mm]")
          ->capture_default_str();
  synth
      ->add_option("--cv", args->cv,
                   "Replicate force scatter: none, CV (same at every strain), STRAIN:CV,... "
                   "(up to three), or paper (Table 4: 0.2:0.141,0.4:0.0703,0.5:0.0634)")
      ->capture_default_str();
  synth->add_option("--sample-rate", im.sample_rate_hz, "Samples per second")
      ->capture_default_str();
  synth->add_option("--force-resolution", im.force_resolution_n, "Force quantisation [N]")
      ->capture_default_str();
  synth
      ->add_option("--displacement-resolution", im.displacement_resolution_mm,
                   "Displacement quantisation [mm]")
      ->capture_default_str();
  synth->add_option("--force-noise", im.force_noise_n, "Force noise sd before quantisation [N]")
      ->capture_default_str();
  synth
      ->add_option("--displacement-noise", im.displacement_noise_mm,
                   "Displacement noise sd before quantisation [mm]")
      ->capture_default_str();
  synth
      ->add_option("--force-offset-sd", im.force_offset_sd_n,
                   "Load-cell offset scatter between recordings [N]")
      ->capture_default_str();
  synth
      ->add_option("--ringing", im.ringing_amplitude_n,
                   "Amplitude of the ringing after each speed change [N] (0: none)")
      ->capture_default_str();
  synth->add_option("--stop-force", im.stop_force_n, "Stop when the force reaches this [N]")
      ->capture_default_str();
  synth
      ->add_option("--precompression-speed", im.precompression_speed_mm_s,
                   "Pre-compression speed [mm/s]")
      ->capture_default_str();
  synth
      ->add_option("--precompression-travel", im.precompression_travel_mm,
                   "Travel at the pre-compression speed before the test speed [mm]")
      ->capture_default_str();
  synth
      ->add_option("--start-height", im.start_height_mm,
                   "Probe start height above the lower plate [mm]")
      ->capture_default_str();
  synth->add_flag("--decimate", im.decimate,
                  "At slow rates keep one sample per displacement resolution step (smaller files)");
  synth->add_option("--frame-stiffness", im.frame_stiffness_n_per_m,
                    "Frame stiffness k_c [N/m]: the recorded travel includes the frame's "
                    "deflection F / k_c (default 0: a rigid frame)");
  synth->add_option("--stiffness-factor", o.stiffness_factor,
                    "Every force of the truth times this, e.g. a batch stiffened by storage "
                    "(default 1)");
  synth->add_option("--batch", o.batch, "Batch label")->capture_default_str();
  synth->add_option("--age-days", o.age_days, "Bead age [days]");
  synth->add_option("--poisson", o.apparent_poisson_ratio,
                    "Apparent Poisson ratio written into the metadata");
  synth->add_option("--description", args->description, "What the set reconstructs");
  synth->add_flag("--overwrite", o.overwrite, "Replace recordings already in the folder");
  synth->add_flag("--match-moments", o.match_moments,
                  "Per rate, make the replicates' diameters and stiffness scatter match the "
                  "stated mean, sd and CV exactly (a reconstruction rather than one random "
                  "sample)");
  add_format_option(*synth, args->format);
  add_database_option(*synth, context);
  synth->callback([args, &context, rates, diameter, diameter_sd] {
    args->rates_given = rates->count() > 0;
    args->diameter_given = diameter->count() > 0;
    args->diameter_sd_given = diameter_sd->count() > 0;
    context.action = [args, &context] { return run_synth(*args, context); };
  });
}

}  // namespace tetragel::app
