#pragma once
// What `tetragel diagnose` prints and writes: the Locate result and, when something was located,
// the screening-level Name / Model / Show (name.h, model.h) as JSON (the fields of issue 8 §3)
// and as plain words (terminal text; Markdown for report.md).
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "orchestrator/diagnose/locate.h"
#include "orchestrator/diagnose/locate_inputs.h"
#include "orchestrator/diagnose/model.h"
#include "orchestrator/diagnose/name.h"

namespace tetragel::diagnose {

struct ReportContext {
  std::string campaign, recordings;
  std::vector<PhaseNote> not_compared;
};

// Steps 2-4: Name's result on one parameter set's groups and the Model settings of the named
// mechanism. The command runs them on every diagnosis: Locate compares rate-group means, Name
// also sees the batches and the replicates' scatter (aging and size scatter can hide from
// Locate). "No significant missing physics" is said when neither finds anything.
struct Diagnosis {
  std::string param_set_id;
  NameResult name;
  std::vector<ModelSetting> model;
  std::vector<std::string> notes;
  // The solver verification of the winner: {"campaigns": [{mechanism, file, name}], "commands",
  // "status"} when the command wrote verification campaigns; null: not prepared (the report
  // says what would be done).
  nlohmann::json verification;
  // The overlays figure's file name in the report folder ("overlays.png"); empty when none was
  // drawn (no report folder, nothing held out, or --no-plot).
  std::string overlays_figure;
};

// {"campaign", "recordings", "step": "locate" | "name", "mechanism": "none" | null | a name
//  (tied names joined by "|"), "named", "naming", "confidence", "tied", "located": [...],
//  "parameters", "rmsle_before", "rmsle_after", "after_source", "verification", "evidence",
//  "model", "name_rule", "groups": [...], "families": [...], "not_compared": [...],
//  "rule": {...}}. "mechanism" is "none" when neither Locate nor Name finds anything, null when
//  something is located but naming was not possible. Without a diagnosis the naming fields say
//  why there is none.
nlohmann::json report_json(const LocateResult& result, const ReportContext& context,
                           const Diagnosis* diagnosis = nullptr);
// The data of the report's overlays (overlays.json, drawn by scripts/plot_diagnosis.py): the
// shown candidate (the named one, or none), its ties, the validation table's window; per
// held-out cell {protocol, rate_mm_s, batch, diameter_mm, replicates, before_relative,
// after_relative, floor_relative, curve: [{strain, recorded_n, recorded_min_n, recorded_max_n,
// before_n, before_sd_n, after_n}]} (empty when Name held nothing out); and per compared hold
// {protocol, rate_mm_s, strain, duration_s, n_sim, n_rec, final_ratio {simulated, recorded, z,
// significant}, curve: [{time_s, simulated, simulated_min, simulated_max, recorded,
// recorded_min, recorded_max}]} (F(t)/F(t0), the tests' mean and range). Null when there is
// neither.
nlohmann::json overlays_json(const LocateResult& result, const ReportContext& context,
                             const Diagnosis& diagnosis);
// The plain-words verdict of a diagnosis: the first finding, then what is missing, the
// screening fit and the held-out RMSLE before and after.
std::string verdict_in_words(const LocateResult& result, const Diagnosis& diagnosis);
// One sentence per family with a finding ("between 0.1 and 3 mm/s the recordings are 12-25 %
// softer than the model at every strain, more so as the rate falls").
std::vector<std::string> findings_in_words(const LocateResult& result);
std::string report_text(const LocateResult& result, const ReportContext& context,
                        const Diagnosis* diagnosis = nullptr);
std::string report_markdown(const LocateResult& result, const ReportContext& context,
                            const Diagnosis* diagnosis = nullptr);
// `text` as `dir`/`name` (dir created), written under a temporary name and renamed, so that no
// half-written file ever has the final name.
void write_report_file(const std::filesystem::path& dir, const std::string& name,
                       const std::string& text);
// report.json and report.md in `dir` (created), each written by write_report_file.
void write_report(const std::filesystem::path& dir, const LocateResult& result,
                  const ReportContext& context, const Diagnosis* diagnosis = nullptr);

}  // namespace tetragel::diagnose
