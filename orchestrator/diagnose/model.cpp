#include "orchestrator/diagnose/model.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <optional>
#include <sstream>
#include <stdexcept>

namespace tetragel::diagnose {

namespace {

using Json = nlohmann::json;

// The drainage model the diagnosis switches on: the solver's Biot pore fluid (RUN.json
// mechanisms.drainage.model "biot", docs/mechanisms.md §2), whose pressure drains with the square
// of the bead size and with 1 / k. Its Biot modulus M_b, a penalty for the water's
// incompressibility well above the bead's drained modulus (~2e5 Pa), as in the runs there.
constexpr double kBiotModulusPa = 1e7;
// Above about this permeability (times the time scale) the Biot fluid's explicit update on the
// lambda = 2 bead passes the diffusion number 1/2 and the solver refuses the run (measured 0.002
// at 4.5e-15 m^2 with M_b = 1e7 Pa, proportional to k M_b).
constexpr double kBiotStablePermeabilityLambda2 = 1e-12;  // m^2

std::optional<double> find_value(const Evidence& e, const std::string& name) {
  for (const FittedParameter& p : e.parameters) {
    if (p.name == name) return p.value;
  }
  return std::nullopt;
}

double value_of(const Evidence& e, const std::string& name) {
  if (const std::optional<double> v = find_value(e, name)) return *v;
  throw std::out_of_range("no parameter " + name);
}

// The hold relaxation beyond the stiffening (name.h), when the set had holds to fit it.
std::optional<double> hold_relaxation(const Evidence& e) {
  return find_value(e, kHoldRelaxationParameter);
}

std::string number(double x) {
  std::ostringstream out;
  out.precision(3);
  out << x;
  return out.str();
}

// Which cohesive pairs carry the Maxwell element: those that carry the model's load, the
// largest shares first until they hold kLoadPathShare of the contact force at 30 % strain. A
// bead-level stiffening can only come from elements on its load path: on a coarse bead the
// water meso-spheres' contacts carry most of the force (docs/mechanisms.md §1), and elements on
// the network's bonds alone change nothing the recordings could show.
constexpr double kLoadPathShare = 0.9;

struct LoadPath {
  std::vector<std::string> pairs;
  double share = 0.0;  // of the contact force, the chosen pairs together; NaN when not stored
  std::string note;
};

LoadPath load_path(const std::optional<ContactShares>& shares) {
  LoadPath path;
  if (!shares) {
    path.pairs = {"tetrapod-tetrapod"};
    path.share = std::numeric_limits<double>::quiet_NaN();
    path.note =
        "the model's contact-force shares are not stored: the element goes on the network's "
        "bonds (tetrapod-tetrapod, the solver's default), which may not carry the bead's load";
    return path;
  }
  std::vector<std::pair<double, std::string>> by_share = {
      {shares->tetrapod_tetrapod, "tetrapod-tetrapod"},
      {shares->tetrapod_water, "tetrapod-water"},
      {shares->water_water, "water-water"}};
  std::stable_sort(by_share.begin(), by_share.end(),
                   [](const auto& a, const auto& b) { return a.first > b.first; });
  const double total = shares->tetrapod_tetrapod + shares->tetrapod_water + shares->water_water;
  std::string listed;
  for (const auto& [share, pair] : by_share) {
    listed += (listed.empty() ? "" : ", ") + pair + " " + number(100.0 * share) + " %";
    if (path.share >= kLoadPathShare * total) continue;
    path.pairs.push_back(pair);
    path.share += share;
  }
  path.note = "the model's contact force at 30 % strain is carried by " + listed +
              ": the element goes on the pairs that carry " + number(100.0 * kLoadPathShare) +
              " % of it (" + number(100.0 * path.share) + " %)";
  return path;
}

ModelSetting rate_stiffening(const Evidence& e, const NameResult& r, const ModelInputs& in) {
  ModelSetting s;
  s.mechanism = e.mechanism;
  s.where = "solver";
  const double amplitude = value_of(e, "A");
  const bool baseline_is_fast_limit = amplitude < 0.0;
  if (e.mechanism == Mechanism::kViscoelastic) {
    const double tau = value_of(e, "tau");
    double ratio = baseline_is_fast_limit ? -amplitude / (1.0 + amplitude) : amplitude;
    // A standard linear solid loaded fast relaxes the fraction ratio / (1 + ratio) on hold; a
    // larger relaxation B than the stiffening implies asks for the ratio that relaxes as much.
    const std::optional<double> beyond = hold_relaxation(e);
    const bool from_hold = beyond && *beyond / (1.0 - *beyond) > ratio;
    if (from_hold) ratio = *beyond / (1.0 - *beyond);
    const LoadPath path = load_path(in.sim_contact_shares);
    nlohmann::json maxwell = {{"stiffness_ratio", ratio}, {"relaxation_time_s", tau}};
    if (path.pairs != std::vector<std::string>{"tetrapod-tetrapod"}) maxwell["pairs"] = path.pairs;
    s.run_fragment = {{"mechanisms", {{"maxwell", maxwell}}}};
    s.settings = {{"relaxation_time_s", tau},
                  {"stiffness_ratio", ratio},
                  {"amplitude_A", amplitude},
                  {"pairs", path.pairs},
                  {"load_share_of_pairs", path.share}};
    s.notes.push_back(path.note);
    if (beyond) s.settings["hold_relaxation_B"] = *beyond;
    if (from_hold)
      s.notes.push_back("the holds relax by more (B = " + number(*beyond) +
                        ") than the loading's stiffening implies (A = " + number(amplitude) +
                        "): the ratio is B / (1 - B), the element that relaxes a fast-loaded "
                        "standard linear solid by B on hold");
    s.notes.push_back(
        "the surrogate's bead-level stiffening 1 + A is mapped one to one onto the pair-level "
        "ratio k_m / (2 h) of those pairs; the rest of the bead's stiffness has no element, so "
        "the solver run stiffens less than the surrogate (screening level: verify with a run)");
  } else {
    const double t_ref = value_of(e, "t_d_ref");
    const double d_sim = in.sim_diameter_mm.value_or(r.reference.diameter_mm);
    const double t_d =
        t_ref * (d_sim / r.reference.diameter_mm) * (d_sim / r.reference.diameter_mm);
    const double length_m = 0.5 * d_sim * 1e-3;
    s.settings = {{"t_d_ref_s", t_ref},
                  {"reference_diameter_mm", r.reference.diameter_mm},
                  {"simulated_diameter_mm", d_sim},
                  {"t_d_simulated_bead_s", t_d},
                  {"drainage_length_m", length_m},
                  {"viscosity_pa_s", in.viscosity_pa_s},
                  {"amplitude_A", amplitude}};
    if (const std::optional<double> beyond = hold_relaxation(e)) {
      s.settings["hold_relaxation_B"] = *beyond;
      s.notes.push_back("the holds' relaxation beyond the stiffening (B = " + number(*beyond) +
                        ") is the surrogate's; the solver's drag and pore pressure relax a hold "
                        "by what they do (verify with a run)");
    }
    if (!in.sim_diameter_mm)
      s.notes.push_back(
          "the simulated bead's diameter is not stored: L uses the recordings' "
          "mean diameter");
    if (in.sim_reduced_modulus_pa && *in.sim_reduced_modulus_pa > 0.0) {
      // Consolidation's storage: the skeleton's compliance 1 / M and the fluid's 1 / M_b.
      const double m_d = *in.sim_reduced_modulus_pa;
      const double m_eff = 1.0 / (1.0 / m_d + 1.0 / kBiotModulusPa);
      const double k = permeability_for_drainage_time(t_d, length_m, m_eff, in.viscosity_pa_s);
      s.settings["modulus_m_pa"] = m_d;
      s.settings["biot_modulus_pa"] = kBiotModulusPa;
      s.settings["permeability_m2"] = k;
      s.run_fragment = {{"mechanisms",
                         {{"drainage",
                           {{"model", "biot"},
                            {"permeability_m2", k},
                            {"viscosity_pa_s", in.viscosity_pa_s},
                            {"bulk_modulus_pa", kBiotModulusPa}}}}}};
      s.notes.push_back("M is taken as the baseline's apparent reduced modulus Y*_app (" +
                        number(m_d) +
                        " Pa; for nu ~ 0.1 the drained constrained modulus differs by ~3 %), "
                        "with the Biot modulus M_b = " +
                        number(kBiotModulusPa) + " Pa: k = L^2 mu (1/M + 1/M_b) / t_d");
      if (k > kBiotStablePermeabilityLambda2)
        s.notes.push_back("k = " + number(k) +
                          " m^2: above ~1e-12 m^2 (times the time scale) the Biot fluid's "
                          "explicit update passes its diffusion limit at lambda = 2 and the "
                          "solver refuses the run (docs/mechanisms.md §2)");
    } else {
      s.run_fragment = nullptr;
      s.notes.push_back(
          "no apparent modulus of the simulated bead is stored: the permeability "
          "cannot be derived from t_d (k = L^2 mu / (t_d M))");
    }
    s.notes.push_back(
        "the solver's Biot pore fluid drains its pressure with the square of the bead size and "
        "with 1 / k when the loading time over the drainage time is kept (docs/mechanisms.md "
        "§2); the wall force's hold time follows less cleanly on the small test beads, and "
        "at one loading rate a hold mixes short and long drainage lengths: verify with a run");
    s.notes.push_back(
        "on coarse DEM beads the fluid drains over a few sphere spacings, not over the bead's "
        "radius L: on the paper's lambda = 2 bead the loading stiffened with rate at ~30 x "
        "lower k than this formula gives (1e-16 against 3.3e-15 m^2 for t_d = 1.3 s; "
        "docs/diagnosis-proof.md, \"The paper's reconstruction\"); the solver fit "
        "searches k on a log scale, from well below this one");
  }
  if (baseline_is_fast_limit) {
    s.settings["cohesion_scale"] = 1.0 + amplitude;
    s.notes.push_back(
        "A < 0: the baseline is the fast (unrelaxed) limit, so the elastic network "
        "must be softened to " +
        number(1.0 + amplitude) +
        " x (cohesion h11, h12, h22) when the mechanism is switched on; that "
        "recalibration is not done here");
  }
  return s;
}

ModelSetting setting_for(const Evidence& e, const NameResult& r, const ModelInputs& in) {
  switch (e.mechanism) {
    case Mechanism::kDrainage:
    case Mechanism::kViscoelastic:
      return rate_stiffening(e, r, in);
    case Mechanism::kCompliance: {
      ModelSetting s;
      s.mechanism = e.mechanism;
      s.where = "comparison";
      const double k_c = value_of(e, "k_c");
      s.settings = {{"frame_stiffness_n_per_m", k_c},
                    {"compliance_m_per_n", 1.0 / k_c},
                    {"rule", "eps_measured = eps + F / (k_c d)"}};
      s.notes.push_back(
          "an instrument effect, not material physics: correct the recordings' "
          "displacement by F / k_c (or the simulated strain before comparing); no "
          "solver setting");
      return s;
    }
    case Mechanism::kPreCompression: {
      ModelSetting s;
      s.mechanism = e.mechanism;
      s.where = "protocol";
      const double eps0 = value_of(e, "eps0");
      s.settings = {{"strain_origin_shift", eps0},
                    {"rule", "F_recorded(eps) = F_model(eps + eps0)"}};
      s.notes.push_back(
          "an instrument or analysis effect: run the protocol with the recordings' "
          "two-stage approach (protocol.pre_compression_mm_s, e.g. 0.20) if they "
          "had one, or correct the contact point of the analysis by eps0");
      return s;
    }
    case Mechanism::kAging: {
      ModelSetting s;
      s.mechanism = e.mechanism;
      s.where = "parameter set";
      const double beta = value_of(e, "beta");
      const double reference = r.reference.age_days.value_or(0.0);
      s.settings = {{"beta_per_day", beta},
                    {"reference_age_days",
                     r.reference.age_days ? Json(*r.reference.age_days) : Json(nullptr)},
                    {"rule", "stiffness x exp(beta (age - reference_age))"}};
      // One parameter set per batch age: the solver's aging mechanism at that age.
      Json by_age = Json::object();
      for (const double age : in.ages_days) {
        char key[32];
        std::snprintf(key, sizeof key, "%g", age);
        by_age[key] = {{"mechanisms",
                        {{"aging",
                          {{"age_days", age},
                           {"stiffening_per_day", beta},
                           {"reference_age_days", reference}}}}}};
      }
      s.settings["run_fragments_by_age_days"] = by_age;
      s.notes.push_back(
          "the solver's mechanisms.aging (docs/mechanisms.md §5) scales every elastic constant "
          "by the factor: one parameter set per batch age (run_fragments_by_age_days), each "
          "compared with its batch's recordings");
      return s;
    }
    case Mechanism::kSizeScatter: {
      ModelSetting s;
      s.mechanism = e.mechanism;
      s.where = "ensemble";
      s.settings = {{"diameter_mean_mm", in.diameter_mean_mm},
                    {"diameter_sd_mm", in.diameter_sd_mm},
                    {"force_exponent_p", value_of(e, "p")}};
      s.notes.push_back(
          "run the ensemble over the recordings' diameter distribution (a campaign "
          "over run.diameter_ratio), not over packing seeds only");
      return s;
    }
    case Mechanism::kNone:
      break;
  }
  return {};
}

}  // namespace

double permeability_for_drainage_time(double t_d_s, double length_m, double modulus_pa,
                                      double viscosity_pa_s) {
  return length_m * length_m * viscosity_pa_s / (t_d_s * modulus_pa);
}

ModelInputs model_inputs(const std::vector<NameGroup>& groups) {
  ModelInputs in;
  double sum_d = 0.0, sum_d2 = 0.0, sim_d = 0.0, sim_m = 0.0;
  ContactShares shares;  // sums
  std::size_t n = 0, nd = 0, nm = 0, ns = 0;
  for (const NameGroup& g : groups) {
    for (const ReplicateCurve& r : g.replicates) {
      if (!(r.diameter_mm > 0.0)) continue;
      sum_d += r.diameter_mm;
      sum_d2 += r.diameter_mm * r.diameter_mm;
      ++n;
    }
    if (g.sim_diameter_mm) {
      sim_d += *g.sim_diameter_mm;
      ++nd;
    }
    if (g.sim_reduced_modulus_pa) {
      sim_m += *g.sim_reduced_modulus_pa;
      ++nm;
    }
    if (g.sim_contact_shares) {
      shares.tetrapod_tetrapod += g.sim_contact_shares->tetrapod_tetrapod;
      shares.tetrapod_water += g.sim_contact_shares->tetrapod_water;
      shares.water_water += g.sim_contact_shares->water_water;
      ++ns;
    }
  }
  if (n > 0) {
    in.diameter_mean_mm = sum_d / static_cast<double>(n);
    if (n > 1) {
      const double var =
          (sum_d2 - sum_d * sum_d / static_cast<double>(n)) / static_cast<double>(n - 1);
      in.diameter_sd_mm = std::sqrt(std::max(0.0, var));
    }
  }
  for (const NameGroup& g : groups) {
    for (const ReplicateCurve& r : g.replicates) {
      if (r.age_days && std::none_of(in.ages_days.begin(), in.ages_days.end(),
                                     [&](double a) { return std::abs(a - *r.age_days) < 1e-9; }))
        in.ages_days.push_back(*r.age_days);
    }
  }
  std::sort(in.ages_days.begin(), in.ages_days.end());
  if (nd > 0) in.sim_diameter_mm = sim_d / static_cast<double>(nd);
  if (nm > 0) in.sim_reduced_modulus_pa = sim_m / static_cast<double>(nm);
  if (ns > 0) {
    const double n_s = static_cast<double>(ns);
    in.sim_contact_shares = ContactShares{shares.tetrapod_tetrapod / n_s,
                                          shares.tetrapod_water / n_s, shares.water_water / n_s};
  }
  return in;
}

std::vector<ModelSetting> model_settings(const NameResult& r, const ModelInputs& in) {
  std::vector<ModelSetting> out;
  if (!r.possible || r.mechanism == Mechanism::kNone) return out;
  out.push_back(setting_for(r.of(r.mechanism), r, in));
  for (const Mechanism m : r.tied) out.push_back(setting_for(r.of(m), r, in));
  return out;
}

nlohmann::json to_json(const ModelSetting& s) {
  return {{"mechanism", to_string(s.mechanism)},
          {"where", s.where},
          {"run_fragment", s.run_fragment},
          {"settings", s.settings},
          {"notes", s.notes}};
}

}  // namespace tetragel::diagnose
