#pragma once
// `tetragel diagnose`, step 3 (Model) at the screening level: the named mechanism's fitted
// surrogate parameters (name.h) as the settings that put it where it belongs — a solver mechanism
// (RUN.json "mechanisms", docs/mechanisms.md), a correction of the comparison or protocol (an
// instrument effect, not material physics), a per-batch parameter set, or an ensemble over bead
// diameters. Pure functions; docs/diagnose.md gives the mappings and why.
//
//   drainage      t_d = L^2 mu / (k M), L the simulated bead's radius, M ~ its apparent
//                 reduced modulus Y*_app, mu = 1e-3 Pa s:  k = L^2 mu / (t_d(d_sim) M)
//   viscoelastic  maxwell.relaxation_time_s = tau; stiffness_ratio = A (A > 0: the baseline is
//                 the relaxed limit) or |A| / (1 - |A|) with the cohesion scaled by 1 - |A|
//                 (A < 0: the baseline is the fast limit)
//   compliance    comparison: eps_meas = eps + F / (k_c d)
//   pre_compression  comparison / protocol: strain origin shifted by eps0
//   aging         the solver's mechanisms.aging per batch age: stiffness x exp(beta (age -
//   age_ref)) size_scatter  an ensemble over the recordings' diameter distribution, F ~ d^p
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "orchestrator/diagnose/name.h"

namespace tetragel::diagnose {

// What the mappings need besides the fit: the simulated bead and the recordings' diameters.
struct ModelInputs {
  std::optional<double> sim_diameter_mm, sim_reduced_modulus_pa;
  std::optional<ContactShares> sim_contact_shares;      // at 30 % strain
  double diameter_mean_mm = 0.0, diameter_sd_mm = 0.0;  // the recordings'
  std::vector<double> ages_days;  // the recordings' distinct storage ages, increasing
  double viscosity_pa_s = 1e-3;   // water at ~20 C
};

struct ModelSetting {
  Mechanism mechanism = Mechanism::kNone;
  // "solver" (a RUN.json fragment switches it on), "comparison", "protocol", "parameter set"
  // (per batch), "ensemble" (a campaign over diameters).
  std::string where;
  nlohmann::json run_fragment;  // RUN.json fragment; null when not a solver setting
  nlohmann::json settings;      // every derived value, with its unit in the key
  std::vector<std::string> notes;
};

// The simulated bead's mean diameter and modulus over the groups, the recordings' diameters.
ModelInputs model_inputs(const std::vector<NameGroup>& groups);

// One setting per named mechanism (the winner, then each tied one); empty for "none".
std::vector<ModelSetting> model_settings(const NameResult& result, const ModelInputs& inputs);

nlohmann::json to_json(const ModelSetting& setting);

// The drainage permeability k [m^2] for a drainage time t_d [s] over the length L [m] with
// the modulus M [Pa] and viscosity mu [Pa s] (docs/mechanisms.md §2).
double permeability_for_drainage_time(double t_d_s, double length_m, double modulus_pa,
                                      double viscosity_pa_s);

}  // namespace tetragel::diagnose
