#include "orchestrator/diagnose/report.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace tetragel::diagnose {

namespace {

using Json = nlohmann::json;

constexpr const char* kNaming =
    "naming the missing mechanism (issue 8 §3 step 2) is not implemented: this report only "
    "locates where the model and the recordings differ";

Json opt(const std::optional<double>& x) { return x ? Json(*x) : Json(nullptr); }

std::string fmt(double x, int digits = 3) {
  std::ostringstream out;
  out.precision(digits);
  out << x;
  return out.str();
}

std::string rates_text(const std::vector<double>& rates) {
  if (rates.size() == 1) return std::string("at ") + fmt(rates.front()) + " mm/s";
  return std::string("between ") + fmt(rates.front()) + std::string(" and ") + fmt(rates.back()) +
         " mm/s";
}

// The recordings relative to the model: F_rec / F_sim - 1 = 1 / ratio - 1.
std::string softer_stiffer(const std::vector<double>& ratios) {
  std::vector<double> pct;
  for (const double r : ratios) pct.push_back((1.0 / r - 1.0) * 100.0);
  const bool softer = std::all_of(pct.begin(), pct.end(), [](double p) { return p < 0; });
  const bool stiffer = std::all_of(pct.begin(), pct.end(), [](double p) { return p > 0; });
  std::vector<double> mag;
  for (const double p : pct) mag.push_back(std::abs(p));
  const auto [lo, hi] = std::minmax_element(mag.begin(), mag.end());
  const std::string range =
      std::abs(*hi - *lo) < 0.5 ? fmt(*lo, 3) : fmt(*lo, 3) + std::string("–") + fmt(*hi, 3);
  if (softer) return "the recordings are " + range + " % softer than the model";
  if (stiffer) return "the recordings are " + range + " % stiffer than the model";
  return "the recordings are by turns softer and stiffer than the model (by " + range + " %)";
}

}  // namespace

std::vector<std::string> findings_in_words(const LocateResult& result) {
  std::vector<std::string> out;
  for (const FamilyResult& f : result.families) {
    if (f.pattern == Pattern::kNone) continue;
    std::vector<double> rates, ratios, quiet;
    double lo = 1.0, hi = 0.0;
    for (const std::size_t i : f.groups) {
      const GroupResult& g = result.groups[i];
      if (g.windows.empty()) {
        quiet.push_back(g.rate_mm_s);
        continue;
      }
      rates.push_back(g.rate_mm_s);
      double sum = 0.0;
      std::size_t n = 0;
      for (const Window& w : g.windows) {
        sum += w.mean_log_ratio * static_cast<double>(w.points);
        n += w.points;
        lo = std::min(lo, w.lo);
        hi = std::max(hi, w.hi);
      }
      ratios.push_back(std::exp(sum / static_cast<double>(n)));
    }
    std::string s = f.protocol + " " + f.phase + ": ";
    if (rates.empty()) {
      std::vector<double> all;
      for (const std::size_t i : f.groups) all.push_back(result.groups[i].rate_mm_s);
      s += std::string("across ") + fmt(all.front()) + std::string("–") + fmt(all.back()) +
           std::string(" mm/s (no single rate significant on its own) ") +
           softer_stiffer({std::exp(f.pooled_log_ratio.value_or(0.0))}) + " on average";
    } else {
      s += rates_text(rates) + std::string(" ") + softer_stiffer(ratios);
      switch (f.pattern) {
        case Pattern::kSmallStrainOnly:
          s += std::string(" at small strain only (") + fmt(lo) + std::string("–") + fmt(hi) + ")";
          break;
        case Pattern::kLargeStrainOnly:
          s += std::string(" at large strain only (") + fmt(lo) + std::string("–") + fmt(hi) + ")";
          break;
        case Pattern::kVariesWithStrain:
          s += std::string(" over strains ") + fmt(lo) + std::string("–") + fmt(hi) +
               ", by an amount that varies with strain";
          break;
        default:
          s += std::string(" at every strain (") + fmt(lo) + std::string("–") + fmt(hi) + ")";
      }
    }
    if (f.pattern == Pattern::kGrowsAsRateFalls) s += ", more so as the rate falls";
    if (f.pattern == Pattern::kGrowsAsRateRises) s += ", more so as the rate rises";
    if (f.pattern == Pattern::kChangesSignWithRate) s += "; the difference changes sign with rate";
    if (f.slope_significant)
      s += std::string(" (slope of ln ratio on ln rate ") + fmt(*f.slope) + std::string(", z ") +
           fmt(*f.slope_z) + ")";
    if (f.pattern == Pattern::kSomeRatesOnly && !quiet.empty()) {
      s += "; not significant at";
      for (const double r : quiet) s += std::string(" ") + fmt(r);
      s += " mm/s";
    }
    out.push_back(s + std::string(" [") + to_string(f.pattern) + "].");
  }
  if (out.empty()) {
    out.push_back(
        "No significant difference: at every compared rate, protocol and strain the "
        "model lies within the combined scatter of the ensembles and the recordings.");
  }
  return out;
}

Json report_json(const LocateResult& r, const ReportContext& c) {
  Json located = Json::array();
  for (const Located& l : r.located) {
    located.push_back({{"rate", opt(l.rate_mm_s)},
                       {"protocol", l.protocol},
                       {"phase", l.phase},
                       {"param_set_id", l.param_set_id},
                       {"window", {l.window_lo, l.window_hi}},
                       {"pattern", to_string(l.pattern)},
                       {"mean_ratio", l.mean_ratio},
                       {"max_abs_z", l.max_abs_z}});
  }
  Json groups = Json::array();
  for (const GroupResult& g : r.groups) {
    Json windows = Json::array();
    for (const Window& w : g.windows) {
      windows.push_back({{"window", {w.lo, w.hi}},
                         {"points", w.points},
                         {"mean_ratio", std::exp(w.mean_log_ratio)},
                         {"max_abs_z", w.max_abs_z}});
    }
    Json z = Json::array(), strain = Json::array(), log_ratio = Json::array();
    for (const PointResidual& p : g.points) {
      strain.push_back(p.strain);
      log_ratio.push_back(p.log_ratio);
      z.push_back(p.z);
    }
    groups.push_back({{"rate", g.rate_mm_s},
                      {"protocol", g.protocol},
                      {"phase", g.phase},
                      {"param_set_id", g.param_set_id},
                      {"n_sim", g.n_sim},
                      {"n_rec", g.n_rec},
                      {"recordings_scatter_only", g.recordings_scatter_only},
                      {"points", g.points.size()},
                      {"z_crit", opt(g.z_crit)},
                      {"mean_log_ratio", opt(g.mean_log_ratio)},
                      {"mean_se", opt(g.mean_se)},
                      {"max_abs_z", g.max_abs_z},
                      {"extent", to_string(g.extent)},
                      {"strain_difference_z", opt(g.strain_difference_z)},
                      {"windows", windows},
                      {"notes", g.notes},
                      {"strain", strain},
                      {"log_ratio", log_ratio},
                      {"z", z}});
  }
  Json families = Json::array();
  for (const FamilyResult& f : r.families) {
    Json rates = Json::array();
    for (const std::size_t i : f.groups) rates.push_back(r.groups[i].rate_mm_s);
    families.push_back({{"protocol", f.protocol},
                        {"phase", f.phase},
                        {"param_set_id", f.param_set_id},
                        {"rates", rates},
                        {"pattern", to_string(f.pattern)},
                        {"pooled_log_ratio", opt(f.pooled_log_ratio)},
                        {"pooled_z", opt(f.pooled_z)},
                        {"slope", opt(f.slope)},
                        {"slope_se", opt(f.slope_se)},
                        {"slope_z", opt(f.slope_z)},
                        {"heterogeneity_p", opt(f.heterogeneity_p)},
                        {"z_crit_across", f.z_crit_across}});
  }
  Json not_compared = Json::array();
  for (const PhaseNote& n : c.not_compared) {
    not_compared.push_back(
        {{"protocol", n.protocol}, {"phase", n.phase}, {"rate", n.rate_mm_s}, {"note", n.note}});
  }
  const LocateOptions& o = r.options;
  return {{"campaign", c.campaign},
          {"recordings", c.recordings},
          {"step", "locate"},
          {"mechanism", r.significant() ? Json(nullptr) : Json("none")},
          {"named", false},
          {"naming", kNaming},
          {"findings", findings_in_words(r)},
          {"located", located},
          {"groups", groups},
          {"families", families},
          {"not_compared", not_compared},
          {"rule",
           {{"residual", "ln F_sim - ln F_rec; z = r / sqrt(cv_sim^2/n_sim + cv_rec^2/n_rec)"},
            {"window", {o.window_lo, o.window_hi}},
            {"min_run", o.min_run},
            {"alpha", o.alpha},
            {"bonferroni_blocks", r.blocks},
            {"small_strain_limit", o.small_strain_limit}}}};
}

std::string report_text(const LocateResult& r, const ReportContext& c) {
  std::ostringstream out;
  out << "diagnose (locate): campaign '" << c.campaign << "' against recordings '" << c.recordings
      << "'\n\n";
  out << "protocol    phase    rate[mm/s]  n_sim n_rec  points  z_crit  mean F_sim/F_rec  max|z|  "
         "significant windows\n";
  for (const GroupResult& g : r.groups) {
    char line[160];
    std::snprintf(line, sizeof line, "%-11s %-8s %10.4g  %5zu %5zu  %6zu  %6s  %16s  %6.3g  ",
                  g.protocol.c_str(), g.phase.c_str(), g.rate_mm_s, g.n_sim, g.n_rec,
                  g.points.size(), g.z_crit ? fmt(*g.z_crit).c_str() : "-",
                  g.mean_log_ratio ? fmt(std::exp(*g.mean_log_ratio)).c_str() : "-", g.max_abs_z);
    out << line;
    if (g.windows.empty()) out << "none";
    for (std::size_t k = 0; k < g.windows.size(); ++k) {
      out << (k ? ", " : "") << fmt(g.windows[k].lo) << "–" << fmt(g.windows[k].hi) << " (x"
          << fmt(std::exp(g.windows[k].mean_log_ratio)) << ")";
    }
    out << '\n';
    for (const std::string& n : g.notes) out << "    note: " << n << '\n';
  }
  out << "\n";
  for (const std::string& s : findings_in_words(r)) out << s << '\n';
  for (const PhaseNote& n : c.not_compared) {
    out << "not compared: " << n.protocol << " " << n.phase << " at " << fmt(n.rate_mm_s)
        << " mm/s: " << n.note << '\n';
  }
  out << "\nmechanism: " << (r.significant() ? "not named" : "none") << " (" << kNaming << ")\n";
  out << "rule: |z| beyond Student's t at 1 - " << r.options.alpha << "/(2 x " << r.blocks
      << " blocks) over at least " << r.options.min_run << " consecutive grid points of "
      << r.options.window_lo << "–" << r.options.window_hi << " strain (docs/diagnose.md)\n";
  return out.str();
}

std::string report_markdown(const LocateResult& r, const ReportContext& c) {
  std::ostringstream out;
  out << "# Diagnosis, step 1 (Locate)\n\nCampaign `" << c.campaign << "` against recording set `"
      << c.recordings << "`.\n\n## Findings\n\n";
  for (const std::string& s : findings_in_words(r)) out << "- " << s << '\n';
  out << "\n**Mechanism:** " << (r.significant() ? "not named" : "none") << ". " << kNaming
      << ".\n\n## Per rate\n\n| protocol | phase | rate [mm/s] | n sim | n rec | points | z crit | "
         "mean F_sim/F_rec | max abs z | significant windows "
         "|\n|---|---|---|---|---|---|---|---|---|---|\n";
  for (const GroupResult& g : r.groups) {
    out << "| " << g.protocol << " | " << g.phase << " | " << fmt(g.rate_mm_s, 4) << " | "
        << g.n_sim << " | " << g.n_rec << " | " << g.points.size() << " | "
        << (g.z_crit ? fmt(*g.z_crit) : "–") << " | "
        << (g.mean_log_ratio ? fmt(std::exp(*g.mean_log_ratio)) : "–") << " | " << fmt(g.max_abs_z)
        << " | ";
    if (g.windows.empty()) out << "none";
    for (std::size_t k = 0; k < g.windows.size(); ++k) {
      out << (k ? ", " : "") << fmt(g.windows[k].lo) << "–" << fmt(g.windows[k].hi) << " (×"
          << fmt(std::exp(g.windows[k].mean_log_ratio)) << ")";
    }
    out << " |\n";
  }
  bool notes = false;
  for (const GroupResult& g : r.groups) {
    for (const std::string& n : g.notes) {
      if (!notes) out << "\n## Notes\n\n";
      notes = true;
      out << "- " << g.protocol << " at " << fmt(g.rate_mm_s) << " mm/s: " << n << '\n';
    }
  }
  if (!c.not_compared.empty()) out << "\n## Not compared\n\n";
  for (const PhaseNote& n : c.not_compared) {
    out << "- " << n.protocol << " " << n.phase << " at " << fmt(n.rate_mm_s) << " mm/s: " << n.note
        << '\n';
  }
  out << "\n## Rule\n\nr = ln F_sim − ln F_rec per grid point, z = r / sqrt(cv_sim²/n_sim + "
         "cv_rec²/n_rec); a window is significant where |z| exceeds Student's t (Welch degrees of "
         "freedom) at 1 − "
      << r.options.alpha << "/(2 × " << r.blocks << ") over at least " << r.options.min_run
      << " consecutive grid points of the strain range " << r.options.window_lo << "–"
      << r.options.window_hi << " (docs/diagnose.md).\n";
  return out.str();
}

void write_report(const std::filesystem::path& dir, const LocateResult& result,
                  const ReportContext& context) {
  std::filesystem::create_directories(dir);
  auto write = [&](const std::string& name, const std::string& text) {
    const std::filesystem::path final_path = dir / name;
    const std::filesystem::path temp = dir / ("." + name + ".tmp." + std::to_string(::getpid()));
    {
      std::ofstream out(temp, std::ios::binary | std::ios::trunc);
      out << text;
      out.flush();
      if (!out) throw std::runtime_error("cannot write " + temp.string());
    }
    std::filesystem::rename(temp, final_path);
  };
  write("report.json", report_json(result, context).dump(2) + "\n");
  write("report.md", report_markdown(result, context));
}

}  // namespace tetragel::diagnose
