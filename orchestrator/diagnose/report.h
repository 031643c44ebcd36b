#pragma once
// What `tetragel diagnose` prints and writes: the Locate result as JSON (the fields of issue 8
// §3 that step 1 can fill) and as plain words (terminal text; Markdown for report.md).
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "orchestrator/diagnose/locate.h"
#include "orchestrator/diagnose/locate_inputs.h"

namespace tetragel::diagnose {

struct ReportContext {
  std::string campaign, recordings;
  std::vector<PhaseNote> not_compared;
};

// {"campaign", "recordings", "step": "locate", "mechanism": "none" | null, "named": false,
//  "naming": "not implemented ...", "located": [...], "groups": [...], "families": [...],
//  "not_compared": [...], "rule": {...}}
nlohmann::json report_json(const LocateResult& result, const ReportContext& context);
// One sentence per family with a finding ("between 0.1 and 3 mm/s the recordings are 12-25 %
// softer than the model at every strain, more so as the rate falls").
std::vector<std::string> findings_in_words(const LocateResult& result);
std::string report_text(const LocateResult& result, const ReportContext& context);
std::string report_markdown(const LocateResult& result, const ReportContext& context);
// report.json and report.md in `dir` (created), each written under a temporary name and renamed.
void write_report(const std::filesystem::path& dir, const LocateResult& result,
                  const ReportContext& context);

}  // namespace tetragel::diagnose
