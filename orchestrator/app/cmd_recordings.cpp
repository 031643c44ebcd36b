// tetragel recordings import | list | show | delete
#include <algorithm>
#include <cstdio>
#include <iostream>
#include <map>
#include <memory>

#include "orchestrator/app/cli.h"
#include "orchestrator/app/table.h"
#include "orchestrator/recordings/analysis/analysis.h"
#include "orchestrator/recordings/import.h"
#include "orchestrator/recordings/issues.h"
#include "orchestrator/recordings/repository.h"
#include "orchestrator/store/migrations.h"

namespace tetragel::app {
namespace {

using namespace tetragel::recordings;

std::string rates_text(const std::vector<double>& rates) {
  std::string out;
  for (double r : rates) {
    char buffer[32];
    std::snprintf(buffer, sizeof buffer, "%g", r);
    if (!out.empty()) out += ' ';
    out += buffer;
  }
  return out;
}

std::string strain_label(double strain) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%g", strain);
  return buffer;
}

// Prints the synthetic label where a person reads it: on stdout before a table, on stderr
// beside CSV (which must stay machine-readable); JSON carries it as fields.
void label_synthetic(bool synthetic, const std::string& name, Format format) {
  if (!synthetic) return;
  const std::string line = "set '" + name + "': " + std::string(kSyntheticLabel);
  if (format == Format::kTable) {
    std::cout << line << "\n\n";
  } else if (format == Format::kCsv) {
    std::cerr << line << '\n';
  }
}

nlohmann::json envelope_of(const std::string& name, bool synthetic, const std::string& what) {
  nlohmann::json out{{"set", name}, {"synthetic", synthetic}, {"table", what}};
  if (synthetic) out["notice"] = std::string(kSyntheticLabel);
  return out;
}

// ------------------------------------------------------------------------------- import
struct ImportArgs {
  std::string dir;
  std::string name;
  bool replace = false;
  Format format = Format::kTable;
};

int run_import(const ImportArgs& args, const Context& context) {
  const RecordingSet set = read_recording_set(args.dir, args.name);
  store::Database db = store::open_results_database(context.database);
  save_recording_set(db, set, args.replace);

  std::map<std::pair<ProtocolKind, double>, std::pair<int, std::size_t>> groups;
  for (const Recording& r : set.recordings) {
    auto& [count, samples] = groups[{r.metadata.protocol.kind, r.metadata.rate_mm_s}];
    ++count;
    samples += r.samples.size();
  }
  Table table{{{"protocol"}, {"rate_mm_s", 2}, {"recordings"}, {"samples"}}, {}};
  for (const auto& [key, value] : groups) {
    table.rows.push_back(row_of(std::string(to_string(key.first)), key.second,
                                static_cast<std::int64_t>(value.first),
                                static_cast<std::int64_t>(value.second)));
  }
  if (args.format == Format::kTable) {
    std::cout << "imported set '" << set.name << "': " << set.recordings.size()
              << " recordings from " << set.source_dir.string() << " into " << context.database
              << (set.synthetic ? "\n" + std::string(kSyntheticLabel) : "") << "\n\n";
  }
  nlohmann::json envelope = envelope_of(set.name, set.synthetic, "import");
  envelope["database"] = context.database;
  envelope["source_dir"] = set.source_dir.string();
  print(std::cout, table, args.format, envelope);
  return kExitOk;
}

// ------------------------------------------------------------------------------- list
int run_list(Format format, const Context& context) {
  store::Database db = store::open_results_database(context.database);
  Table table{
      {{"name"}, {"synthetic"}, {"recordings"}, {"rates_mm_s"}, {"imported_at"}, {"source_dir"}},
      {}};
  for (const StoredSet& s : list_recording_sets(db)) {
    table.rows.push_back(row_of(s.name, s.synthetic, static_cast<std::int64_t>(s.recordings),
                                rates_text(s.rates_mm_s), s.imported_at, s.source_dir));
  }
  print(std::cout, table, format,
        format == Format::kJson ? nlohmann::json{{"database", context.database}}
                                : nlohmann::json(nullptr));
  return kExitOk;
}

// ------------------------------------------------------------------------------- delete
int run_delete(const std::string& name, const Context& context) {
  store::Database db = store::open_results_database(context.database);
  if (!delete_recording_set(db, name)) {
    throw InvalidInput("no recording set named '" + name + "' in " + context.database);
  }
  std::cout << "deleted set '" << name << "'\n";
  return kExitOk;
}

// ------------------------------------------------------------------------------- show
struct ShowArgs {
  std::string name;
  std::string what = "rates";
  Format format = Format::kTable;
  std::optional<double> poisson;
  std::string contact = "hertz";
  std::optional<double> trigger_n;
  std::optional<std::size_t> window;
  std::vector<double> hertz_window;
  std::vector<double> exp_window;
  std::vector<double> grid;
  std::vector<double> strains;
};

AnalysisOptions options_from(const ShowArgs& args) {
  AnalysisOptions o;
  o.contact_method =
      args.contact == "trigger" ? ContactMethod::kTrigger : ContactMethod::kHertzOnset;
  if (args.trigger_n) o.contact.trigger_n = *args.trigger_n;
  if (args.window) {
    o.contact.window = *args.window;
    o.relaxation.window = *args.window;
    o.cyclic.window = *args.window;
  }
  if (!args.hertz_window.empty()) {
    if (!(args.hertz_window[0] > 0.0 && args.hertz_window[1] >= args.hertz_window[0])) {
      throw UsageError("--hertz-window MIN,MAX needs 0 < MIN <= MAX");
    }
    o.hertz.min_window_strain = args.hertz_window[0];
    o.hertz.max_window_strain = args.hertz_window[1];
  }
  if (!args.exp_window.empty()) {
    if (!(args.exp_window[1] > args.exp_window[0]))
      throw UsageError("--exp-window LO,HI needs LO < HI");
    o.exponential_window = {args.exp_window[0], args.exp_window[1]};
  }
  if (!args.grid.empty()) {
    if (!(args.grid[2] > 0.0 && args.grid[1] > args.grid[0])) {
      throw UsageError("--grid START,STOP,STEP needs START < STOP and STEP > 0");
    }
    o.grid = {args.grid[0], args.grid[1], args.grid[2]};
  }
  if (!args.strains.empty()) o.report_strains = args.strains;
  o.poisson_ratio = args.poisson;
  return o;
}

Cell stat_s(const Stats& s, double scale = 1.0) {
  return s.s ? Cell(*s.s * scale) : Cell(std::monostate{});
}
Cell stat_mean(const Stats& s, double scale = 1.0) {
  return s.n > 0 ? Cell(s.mean * scale) : Cell(std::monostate{});
}

Table rates_table(const SetAnalysis& analysis) {
  Table t;
  t.columns = {{"protocol"},
               {"rate_mm_s", 2},
               {"n"},
               {"failed"},
               {"diameter_mean_mm", 3},
               {"diameter_s_mm", 3},
               {"ystar_mean_kpa", 1},
               {"ystar_s_kpa", 1}};
  const bool with_y = std::any_of(analysis.groups.begin(), analysis.groups.end(),
                                  [](const RateGroup& g) { return g.youngs_modulus_pa.n > 0; });
  if (with_y) {
    t.columns.push_back({"yapp_mean_kpa", 1});
    t.columns.push_back({"yapp_s_kpa", 1});
  }
  t.columns.push_back({"hertz_window_mean", 3});
  t.columns.push_back({"a_n", 4});
  t.columns.push_back({"b", 3});
  t.columns.push_back({"r2", 4});
  for (double e : analysis.options.report_strains)
    t.columns.push_back({"F" + strain_label(e) + "_n", 3});
  for (double e : analysis.options.report_strains) t.columns.push_back({"cv" + strain_label(e), 4});
  for (const RateGroup& g : analysis.groups) {
    auto row =
        row_of(std::string(to_string(g.protocol)), g.rate_mm_s,
               static_cast<std::int64_t>(g.members.size()), static_cast<std::int64_t>(g.failed),
               stat_mean(g.diameter_mm), stat_s(g.diameter_mm),
               stat_mean(g.reduced_modulus_pa, 1e-3), stat_s(g.reduced_modulus_pa, 1e-3));
    if (with_y) {
      row.push_back(stat_mean(g.youngs_modulus_pa, 1e-3));
      row.push_back(stat_s(g.youngs_modulus_pa, 1e-3));
    }
    row.push_back(stat_mean(g.hertz_window_strain));
    if (g.mean_curve_fit) {
      row.push_back(g.mean_curve_fit->a_n);
      row.push_back(g.mean_curve_fit->b);
      row.push_back(g.mean_curve_fit->r_squared);
    } else {
      row.insert(row.end(), 3, std::monostate{});
    }
    for (double e : analysis.options.report_strains) {
      const auto s = envelope_at(g, analysis.options.grid, e);
      row.push_back(s && s->n > 0 ? Cell(s->mean) : Cell(std::monostate{}));
    }
    for (double e : analysis.options.report_strains) {
      const auto s = envelope_at(g, analysis.options.grid, e);
      row.push_back(s && s->cv ? Cell(*s->cv) : Cell(std::monostate{}));
    }
    t.rows.push_back(std::move(row));
  }
  return t;
}

Table recordings_table(const SetAnalysis& analysis) {
  Table t{{{"file"},
           {"protocol"},
           {"rate_mm_s", 2},
           {"replicate"},
           {"trigger_index"},
           {"contact_time_s", 3},
           {"diameter_mm", 4},
           {"ystar_kpa", 1},
           {"hertz_window", 4},
           {"hertz_rmse_mn", 3},
           {"max_strain", 3},
           {"a_n", 4},
           {"b", 3},
           {"r2", 4},
           {"failure"}},
          {}};
  for (const RecordingAnalysis& a : analysis.recordings) {
    auto row = row_of(a.file, std::string(to_string(a.metadata.protocol.kind)),
                      a.metadata.rate_mm_s, a.metadata.replicate);
    row.push_back(a.trigger ? Cell(static_cast<std::int64_t>(a.trigger->index)) : Cell());
    const bool contact = a.hertz || (!a.failure && a.trigger);
    row.push_back(contact ? Cell(a.contact_time_s) : Cell());
    row.push_back(a.diameter_mm > 0.0 ? Cell(a.diameter_mm) : Cell());
    row.push_back(a.hertz ? Cell(a.hertz->reduced_modulus_pa * 1e-3) : Cell());
    row.push_back(a.hertz ? Cell(a.hertz->window_end_strain) : Cell());
    row.push_back(a.hertz ? Cell(a.hertz->rmse_n * 1e3) : Cell());
    row.push_back(a.diameter_mm > 0.0 ? Cell(a.max_strain) : Cell());
    row.push_back(a.exponential ? Cell(a.exponential->a_n) : Cell());
    row.push_back(a.exponential ? Cell(a.exponential->b) : Cell());
    row.push_back(a.exponential ? Cell(a.exponential->r_squared) : Cell());
    row.push_back(a.failure ? Cell(*a.failure) : Cell());
    t.rows.push_back(std::move(row));
  }
  return t;
}

Table envelope_table(const SetAnalysis& analysis) {
  Table t{{{"protocol"},
           {"rate_mm_s", 2},
           {"strain", 3},
           {"n"},
           {"mean_n", 4},
           {"s_n", 4},
           {"cv", 4},
           {"min_n", 4},
           {"max_n", 4}},
          {}};
  for (const RateGroup& g : analysis.groups) {
    for (std::size_t p = 0; p < g.envelope.size(); ++p) {
      const Stats& s = g.envelope[p];
      if (s.n == 0) continue;
      t.rows.push_back(row_of(std::string(to_string(g.protocol)), g.rate_mm_s,
                              analysis.options.grid.at(p), static_cast<std::int64_t>(s.n), s.mean,
                              cell(s.s), cell(s.cv), s.min, s.max));
    }
  }
  return t;
}

Table relaxation_table(const SetAnalysis& analysis) {
  Table t{{{"rate_mm_s", 2},
           {"n"},
           {"final_ratio_mean", 3},
           {"t50_mean_s", 2},
           {"t50_s_s", 2},
           {"t80_mean_s", 2},
           {"t80_s_s", 2},
           {"stretched_tau_mean_s", 2},
           {"stretched_beta_mean", 3}},
          {}};
  for (const RateGroup& g : analysis.groups) {
    if (g.protocol != ProtocolKind::kRelaxation) continue;
    t.rows.push_back(row_of(g.rate_mm_s, static_cast<std::int64_t>(g.members.size()),
                            stat_mean(g.final_ratio), stat_mean(g.t50_s), stat_s(g.t50_s),
                            stat_mean(g.t80_s), stat_s(g.t80_s), stat_mean(g.stretched_tau_s),
                            stat_mean(g.stretched_beta)));
  }
  return t;
}

Table cyclic_table(const SetAnalysis& analysis) {
  Table t{{{"rate_mm_s", 2},
           {"n"},
           {"max_strain_mean", 3},
           {"hysteresis_mean_mj", 4},
           {"hysteresis_s_mj", 4},
           {"loss_ratio_mean", 3},
           {"residual_strain_mean", 4},
           {"residual_strain_s", 4}},
          {}};
  for (const RateGroup& g : analysis.groups) {
    if (g.protocol != ProtocolKind::kCyclic) continue;
    t.rows.push_back(row_of(g.rate_mm_s, static_cast<std::int64_t>(g.members.size()),
                            stat_mean(g.max_strain), stat_mean(g.hysteresis_mj),
                            stat_s(g.hysteresis_mj), stat_mean(g.loss_ratio),
                            stat_mean(g.residual_strain), stat_s(g.residual_strain)));
  }
  return t;
}

int run_show(const ShowArgs& args, const Context& context) {
  const AnalysisOptions options = options_from(args);
  store::Database db = store::open_results_database(context.database);
  const RecordingSet set = load_recording_set(db, args.name);
  const SetAnalysis analysis = analyse_set(set, options);
  Table table;
  if (args.what == "rates") {
    table = rates_table(analysis);
  } else if (args.what == "recordings") {
    table = recordings_table(analysis);
  } else if (args.what == "envelope") {
    table = envelope_table(analysis);
  } else if (args.what == "relaxation") {
    table = relaxation_table(analysis);
  } else {
    table = cyclic_table(analysis);
  }
  label_synthetic(set.synthetic, set.name, args.format);
  nlohmann::json envelope = envelope_of(set.name, set.synthetic, args.what);
  envelope["contact"] = args.contact;
  envelope["exponential_window"] = {options.exponential_window.lo, options.exponential_window.hi};
  print(std::cout, table, args.format, envelope);
  return kExitOk;
}

}  // namespace

void add_recordings_commands(CLI::App& app, Context& context) {
  CLI::App* group = app.add_subcommand(
      "recordings", "Laboratory recordings: import texture-analyser CSVs, analyse them");
  group->require_subcommand(1);

  auto import_args = std::make_shared<ImportArgs>();
  CLI::App* import_command = group->add_subcommand(
      "import",
      "Validate a folder of recordings (manifest.json or NAME.json sidecars, one CSV per test) "
      "and store it as a set; nothing is stored if any file has an error");
  import_command->add_option("dir", import_args->dir, "Folder with the CSVs and their metadata")
      ->required()
      ->check(CLI::ExistingDirectory);
  import_command->add_option("--name", import_args->name, "Name of the set in the database")
      ->required();
  import_command->add_flag("--replace", import_args->replace,
                           "Replace a stored set of the same name");
  add_database_option(*import_command, context);
  add_format_option(*import_command, import_args->format);
  import_command->callback([import_args, &context] {
    context.action = [import_args, &context] { return run_import(*import_args, context); };
  });

  auto list_format = std::make_shared<Format>(Format::kTable);
  CLI::App* list = group->add_subcommand("list", "List the stored recording sets");
  add_database_option(*list, context);
  add_format_option(*list, *list_format);
  list->callback([list_format, &context] {
    context.action = [list_format, &context] { return run_list(*list_format, context); };
  });

  auto delete_name = std::make_shared<std::string>();
  CLI::App* remove = group->add_subcommand("delete", "Delete a stored recording set");
  remove->add_option("set", *delete_name, "Name of the set")->required();
  add_database_option(*remove, context);
  remove->callback([delete_name, &context] {
    context.action = [delete_name, &context] { return run_delete(*delete_name, context); };
  });

  auto show_args = std::make_shared<ShowArgs>();
  CLI::App* show = group->add_subcommand(
      "show",
      "Analyse a stored set: contact point, diameter, Hertz Y*_app, exponential fit, "
      "replicate statistics per rate");
  show->add_option("set", show_args->name, "Name of the set")->required();
  show->add_option("--what", show_args->what,
                   "rates: per-rate statistics (default); recordings: one row per test; "
                   "envelope: replicate mean/s/CV/min/max on the strain grid; relaxation; cyclic")
      ->check(CLI::IsMember({"rates", "recordings", "envelope", "relaxation", "cyclic"}));
  add_format_option(*show, show_args->format);
  add_database_option(*show, context);
  show->add_option("--poisson", show_args->poisson,
                   "Apparent Poisson ratio for Y_app = Y*_app (1 - nu^2) (the paper: 0.103); "
                   "default: the recordings' apparent_poisson_ratio")
      ->check(CLI::Range(0.0, 0.4999));
  show->add_option("--contact", show_args->contact,
                   "hertz: strain zero at the fitted Hertz onset (default); trigger: at the "
                   "trigger point, as the paper's script does")
      ->check(CLI::IsMember({"hertz", "trigger"}));
  show->add_option("--trigger", show_args->trigger_n,
                   "Trigger force above the baseline [N] (default 0.002)")
      ->check(CLI::PositiveNumber);
  show->add_option("--window", show_args->window, "Running-average window [samples] (default 11)")
      ->check(CLI::Range(1, 10000));
  show->add_option("--hertz-window", show_args->hertz_window,
                   "Range of Hertz window ends as strain, MIN,MAX (default 0.05,0.15)")
      ->expected(2)
      ->delimiter(',');
  show->add_option("--exp-window", show_args->exp_window,
                   "Strain window of the exponential fit, LO,HI (default 0.10,0.50)")
      ->expected(2)
      ->delimiter(',');
  show->add_option("--grid", show_args->grid, "Strain grid START,STOP,STEP (default 0,0.6,0.005)")
      ->expected(3)
      ->delimiter(',');
  show->add_option("--strains", show_args->strains,
                   "Strains of the force/CV columns (default 0.2,0.4,0.5)")
      ->delimiter(',');
  show->callback([show_args, &context] {
    context.action = [show_args, &context] { return run_show(*show_args, context); };
  });
}

}  // namespace tetragel::app
