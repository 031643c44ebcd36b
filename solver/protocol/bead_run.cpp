#include "solver/protocol/bead_run.h"

#include <spdlog/fmt/fmt.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <limits>

#include "solver/bead/tetrapod.h"
#include "solver/io/embedded_schemas.h"
#include "solver/io/hdf5.h"
#include "solver/io/result_file.h"
#include "solver/io/scene.h"
#include "solver/json/schema.h"
#include "solver/version.h"

namespace tetragel::bead_run {
namespace {

using Json = nlohmann::json;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr SpeciesIndex kTetrapod = 0;
constexpr SpeciesIndex kWater = 1;

[[noreturn]] void reject(const std::string& source, const std::string& pointer,
                         const std::string& rule, const std::string& message) {
  throw InputError(source + ": " + pointer + ": " + message + " [" + rule + "]");
}

Json vec(const Vec3& v) { return Json::array({v.x, v.y, v.z}); }

double solid_volume(const System& s) {
  double v = 0.0;
  for (double r : s.spheres.radius) v += sphere_volume(r);
  return v;
}

Vec3 centroid(const System& s) {
  Vec3 c{};
  for (const Vec3& p : s.spheres.position) c += p;
  return c * (1.0 / static_cast<double>(s.spheres.size()));
}

double outer_radius(const System& s, const Vec3& c) {
  double r = 0.0;
  for (std::size_t i = 0; i < s.spheres.size(); ++i)
    r = std::max(r, norm(s.spheres.position[i] - c) + s.spheres.radius[i]);
  return r;
}

// Width of the side-view silhouette: the extent of the particle cloud across the loading axis,
// the mean of its x and y extents (what a camera looking along y and along x would see).
double lateral_width(const System& s) {
  double xmin = 1e300, xmax = -1e300, ymin = 1e300, ymax = -1e300;
  for (std::size_t i = 0; i < s.spheres.size(); ++i) {
    const Vec3& p = s.spheres.position[i];
    const double r = s.spheres.radius[i];
    xmin = std::min(xmin, p.x - r);
    xmax = std::max(xmax, p.x + r);
    ymin = std::min(ymin, p.y - r);
    ymax = std::max(ymax, p.y + r);
  }
  return 0.5 * ((xmax - xmin) + (ymax - ymin));
}

// Mean |net force| on the integrated bodies over mean |normal force| of the interacting pairs
// (Hertz spring and cohesion counted separately, so balanced bonds still set the scale).
double force_ratio(const System& s) {
  const SphereArrays& sp = s.spheres;
  double net = 0.0;
  for (std::size_t i = 0; i < s.n_free; ++i) net += norm(sp.force[i]);
  for (std::size_t b = 0; b < s.tetrapods.size(); ++b) net += norm(s.tetrapods.force[b]);
  net /= static_cast<double>(s.n_free + s.tetrapods.size());
  double scale = 0.0;
  std::size_t count = 0;
  for (std::size_t i = 0; i < sp.size(); ++i) {
    for (std::uint32_t k = s.neighbors.offsets_[i]; k < s.neighbors.offsets_[i + 1]; ++k) {
      const std::uint32_t j = s.neighbors.neighbors_[k];
      const PairConstants& pc = s.pair[sp.species[i] * s.n_species + sp.species[j]];
      const double r = norm(sp.position[i] - sp.position[j]);
      const double rsum = sp.radius[i] + sp.radius[j];
      const double dn = rsum - r;
      double f = 0.0;
      if (dn > 0.0) f += contact::hertz(s.entry_constants[k].hertz, dn, 0.0).force;
      if (pc.cohesive) f += std::fabs(contact::cohesion_force(pc.cohesion, r, 0.5 * rsum));
      if (f > 0.0) {
        scale += f;
        ++count;
      }
    }
  }
  if (count == 0 || scale == 0.0) return std::numeric_limits<double>::infinity();
  return net / (scale / static_cast<double>(count));
}

// The deepest sphere-sphere overlap over the smaller radius, and the species of that pair.
std::pair<double, std::string> deepest_overlap(const System& s) {
  const SphereArrays& sp = s.spheres;
  double worst = 0.0;
  std::string pair;
  for (std::size_t i = 0; i < sp.size(); ++i) {
    for (std::uint32_t k = s.neighbors.offsets_[i]; k < s.neighbors.offsets_[i + 1]; ++k) {
      const std::uint32_t j = s.neighbors.neighbors_[k];
      const double rmin = std::min(sp.radius[i], sp.radius[j]);
      const double dn = sp.radius[i] + sp.radius[j] - norm(sp.position[i] - sp.position[j]);
      if (dn > worst * rmin) {
        worst = dn / rmin;
        pair = s.species_names[sp.species[i]] + "-" + s.species_names[sp.species[j]];
      }
    }
  }
  return {worst, pair};
}

double interpolate(const std::vector<double>& x, const std::vector<double>& y, double at) {
  for (std::size_t k = 1; k < x.size(); ++k) {
    if (x[k] >= at && x[k - 1] <= at) {
      const double span = x[k] - x[k - 1];
      const double w = span > 0 ? (at - x[k - 1]) / span : 0.0;
      return y[k - 1] + w * (y[k] - y[k - 1]);
    }
  }
  return kNaN;
}

}  // namespace

RunSpec parse_run(const Json& in, const std::string& source) {
  static const tetragel::json::Schema schema(Json::parse(schemas::kRun));
  const auto errors = schema.validate(in);
  if (!errors.empty()) throw InputError(tetragel::json::format_errors(source, errors));
  RunSpec s;
  s.preset = in.at("preset");
  if (s.preset == "paper") {
    if (in.contains("lambda") && in.at("lambda").get<double>() != 1.0)
      reject(source, "/lambda", "paper preset",
             "the paper preset is lambda = 1; use preset \"coarse\"");
    s.lambda = 1.0;
  } else {
    s.lambda = in.value("lambda", 2.0);
  }
  if (in.contains("diameter_ratio") && s.preset != "small")
    reject(source, "/diameter_ratio", "small preset only",
           "only the \"small\" preset takes a diameter ratio");
  s.diameter_ratio = in.value("diameter_ratio", s.preset == "small" ? 0.5 : 1.0);
  s.packing_file = in.value("packing_file", "");
  const Json o = in.value("overrides", Json::object());
  BeadParameters& p = s.params;
  p.youngs_modulus = o.value("youngs_modulus", p.youngs_modulus);
  p.poisson_ratio = o.value("poisson_ratio", p.poisson_ratio);
  p.restitution = o.value("restitution", p.restitution);
  p.friction_particle = o.value("friction_particle", p.friction_particle);
  p.friction_wall = o.value("friction_wall", p.friction_wall);
  p.rolling_friction = o.value("rolling_friction", p.rolling_friction);
  p.rolling_model = o.value("rolling_model", p.rolling_model);
  p.rolling_damping = o.value("rolling_damping", p.rolling_damping);
  p.dt_rayleigh_fraction = o.value("dt_rayleigh_fraction", p.dt_rayleigh_fraction);
  const Json c = o.value("cohesion", Json::object());
  p.h11 = c.value("h11", p.h11);
  p.h22 = c.value("h22", p.h22);
  p.h12 = c.value("h12", p.h12);
  p.s_eq11 = c.value("s_eq11", p.s_eq11);
  p.s_eq22 = c.value("s_eq22", p.s_eq22);
  p.s_eq12 = c.value("s_eq12", p.s_eq12);
  p.s_max = c.value("s_max", p.s_max);
  for (const auto& [name, v] :
       {std::pair{"s_eq11", p.s_eq11}, {"s_eq22", p.s_eq22}, {"s_eq12", p.s_eq12}})
    if (p.s_max <= v)
      reject(source, std::string("/overrides/cohesion/") + name, "s_max > s_eq",
             "the cut-off s_max = " + std::to_string(p.s_max) + " must exceed " + name);
  const Json pre = in.value("precompaction", Json::object());
  s.precompaction_volume_fraction =
      pre.value("target_volume_fraction", s.precompaction_volume_fraction);
  s.precompaction_shell_speed = pre.value("shell_speed_m_s", s.precompaction_shell_speed);
  s.precompaction_shell_stiffness =
      pre.value("shell_stiffness_n_m", s.precompaction_shell_stiffness);
  s.preparation_damping_time = pre.value("damping_time_s", s.preparation_damping_time);
  const Json eq = in.value("equilibration", Json::object());
  s.equilibration_force_ratio = eq.value("force_ratio", s.equilibration_force_ratio);
  s.equilibration_max_time = eq.value("max_time_s", s.equilibration_max_time);
  const Json& pr = in.at("protocol");
  const std::string kind = pr.at("kind");
  ProtocolSpec& q = s.protocol;
  q.kind = kind == "monotonic" ? ProtocolKind::kMonotonic
           : kind == "cyclic"  ? ProtocolKind::kCyclic
                               : ProtocolKind::kRelaxation;
  q.rate = pr.at("rate_mm_s").get<double>() * 1e-3;
  q.max_strain = pr.value("max_strain", q.max_strain);
  q.target_strain = pr.value("target_strain", q.target_strain);
  q.hold_time = pr.value("hold_time_s", q.hold_time);
  q.pre_compression_rate = pr.value("pre_compression_mm_s", 0.0) * 1e-3;
  q.approach_gap = pr.value("approach_gap_m", 0.0);
  q.sample_strain = pr.value("sample_strain", q.sample_strain);
  const Json mech = in.value("mechanisms", Json::object());
  MechanismSpec& m = s.mechanisms;
  if (mech.contains("drainage")) {
    const Json& d = mech.at("drainage");
    m.drainage = true;
    m.permeability = d.at("permeability_m2");
    m.viscosity = d.value("viscosity_pa_s", m.viscosity);
    m.drag_range_factor = d.value("range_factor", m.drag_range_factor);
    m.drainage_model = d.value("model", m.drainage_model);
    if (m.drainage_model == "biot" && !d.contains("bulk_modulus_pa"))
      reject(source, "/mechanisms/drainage/bulk_modulus_pa", "required",
             "the Biot pore fluid (model \"biot\") needs its Biot modulus bulk_modulus_pa");
    if (m.drainage_model == "biot" && d.contains("range_factor"))
      reject(source, "/mechanisms/drainage/range_factor", "not-applicable",
             "range_factor is the interphase drag's range; the Biot pore fluid uses "
             "pressure_range_factor");
    if (d.contains("bulk_modulus_pa")) {
      m.pore_pressure = true;
      m.pore_bulk_modulus = d.at("bulk_modulus_pa");
      // The Biot pore fluid's Laplacian needs a kernel of several spacings (docs/mechanisms.md).
      const double default_range =
          m.drainage_model == "biot" ? kBiotPressureRangeFactor : m.pore_range_factor;
      m.pore_range_factor = d.value("pressure_range_factor", default_range);
    }
  }
  if (mech.contains("maxwell")) {
    const Json& x = mech.at("maxwell");
    m.maxwell = true;
    m.maxwell_stiffness_ratio = x.at("stiffness_ratio");
    m.maxwell_relaxation_time = x.at("relaxation_time_s");
    if (x.contains("pairs")) m.maxwell_pairs = x.at("pairs").get<std::vector<std::string>>();
  }
  if (mech.contains("aging")) {
    const Json& a = mech.at("aging");
    m.aging = true;
    m.age_days = a.at("age_days");
    m.aging_per_day = a.at("stiffening_per_day");
    m.aging_reference_days = a.value("reference_age_days", 0.0);
    const double f = m.aging_factor();
    if (!(f >= kMinAgingFactor && f <= kMaxAgingFactor))
      reject(source, "/mechanisms/aging", "range",
             "the stiffness factor exp(stiffening_per_day (age_days - reference_age_days)) = " +
                 std::to_string(f) + " is outside " + std::to_string(kMinAgingFactor) + "-" +
                 std::to_string(kMaxAgingFactor));
  }
  m.time_scale = in.value("time_scale", 1.0);
  const Json out = in.value("output", Json::object());
  s.strain_grid_step = out.value("strain_grid_step", s.strain_grid_step);
  if (out.contains("snapshot_strains"))
    s.snapshot_strains = out.at("snapshot_strains").get<std::vector<double>>();

  s.resolved = {
      {"preset", s.preset},
      {"lambda", s.lambda},
      {"diameter_ratio", s.diameter_ratio},
      {"overrides",
       {{"youngs_modulus", p.youngs_modulus},
        {"poisson_ratio", p.poisson_ratio},
        {"restitution", p.restitution},
        {"friction_particle", p.friction_particle},
        {"friction_wall", p.friction_wall},
        {"rolling_friction", p.rolling_friction},
        {"rolling_model", p.rolling_model},
        {"rolling_damping", p.rolling_damping},
        {"dt_rayleigh_fraction", p.dt_rayleigh_fraction},
        {"cohesion",
         {{"h11", p.h11},
          {"h22", p.h22},
          {"h12", p.h12},
          {"s_eq11", p.s_eq11},
          {"s_eq22", p.s_eq22},
          {"s_eq12", p.s_eq12},
          {"s_max", p.s_max}}}}},
      {"precompaction",
       {{"target_volume_fraction", s.precompaction_volume_fraction},
        {"shell_speed_m_s", s.precompaction_shell_speed},
        {"shell_stiffness_n_m", s.precompaction_shell_stiffness},
        {"damping_time_s", s.preparation_damping_time}}},
      {"equilibration",
       {{"force_ratio", s.equilibration_force_ratio}, {"max_time_s", s.equilibration_max_time}}},
      {"protocol",
       {{"kind", kind},
        {"rate_mm_s", q.rate * 1e3},
        {"max_strain", q.max_strain},
        {"target_strain", q.target_strain},
        {"hold_time_s", q.hold_time},
        {"approach_gap_m", q.approach_gap},
        {"sample_strain", q.sample_strain}}},
      {"output",
       {{"strain_grid_step", s.strain_grid_step}, {"snapshot_strains", s.snapshot_strains}}}};
  if (q.pre_compression_rate > 0)
    s.resolved["protocol"]["pre_compression_mm_s"] = q.pre_compression_rate * 1e3;
  if (!s.packing_file.empty()) s.resolved["packing_file"] = s.packing_file;
  // Only when given: a run without mechanisms keeps the identity (hash) it had before them.
  if (m.drainage && m.drainage_model == "biot")
    s.resolved["mechanisms"]["drainage"] = {{"model", m.drainage_model},
                                            {"permeability_m2", m.permeability},
                                            {"viscosity_pa_s", m.viscosity}};
  else if (m.drainage)  // the interphase drag keeps the identity it had before "model"
    s.resolved["mechanisms"]["drainage"] = {{"permeability_m2", m.permeability},
                                            {"viscosity_pa_s", m.viscosity},
                                            {"range_factor", m.drag_range_factor}};
  if (m.pore_pressure) {
    s.resolved["mechanisms"]["drainage"]["bulk_modulus_pa"] = m.pore_bulk_modulus;
    s.resolved["mechanisms"]["drainage"]["pressure_range_factor"] = m.pore_range_factor;
  }
  if (m.maxwell) {
    s.resolved["mechanisms"]["maxwell"] = {{"stiffness_ratio", m.maxwell_stiffness_ratio},
                                           {"relaxation_time_s", m.maxwell_relaxation_time}};
    // Only when not the network's bonds alone: such runs keep the identity they had before.
    if (m.maxwell_pairs != MechanismSpec{}.maxwell_pairs)
      s.resolved["mechanisms"]["maxwell"]["pairs"] = m.maxwell_pairs;
  }
  if (m.aging)
    s.resolved["mechanisms"]["aging"] = {{"age_days", m.age_days},
                                         {"stiffening_per_day", m.aging_per_day},
                                         {"reference_age_days", m.aging_reference_days}};
  if (in.contains("time_scale")) s.resolved["time_scale"] = m.time_scale;
  // The packing recipe these give must be feasible when the packing is generated (a small bead
  // of too small a diameter ratio has fewer tetrapods than its surface shell): an input error,
  // not a failed run. A packing file brings its own.
  if (s.packing_file.empty()) {
    try {
      (void)recipe_for(s);
    } catch (const std::invalid_argument& e) {
      reject(source, s.preset == "small" ? "/diameter_ratio" : "/lambda", "feasible packing recipe",
             e.what());
    }
  }
  return s;
}

bead::PackingRecipe recipe_for(const RunSpec& spec) {
  if (spec.preset == "paper") return bead::paper_recipe();
  if (spec.preset == "coarse") return bead::coarse_recipe(spec.lambda);
  return bead::small_bead_recipe(spec.lambda, spec.diameter_ratio);
}

System build_system(const bead::Packing& packing, const RunSpec& spec) {
  const BeadParameters& p = spec.params;
  const double lambda = packing.recipe.resolution;
  Json s;
  s["time"] = {{"dt_rayleigh_fraction", p.dt_rayleigh_fraction}, {"steps", 0}};
  s["species"] = Json::array({{{"name", "tetrapod"},
                               {"youngs_modulus", p.youngs_modulus},
                               {"poisson_ratio", p.poisson_ratio},
                               {"density", packing.tetrapod_density}},
                              {{"name", "water"},
                               {"youngs_modulus", p.youngs_modulus},
                               {"poisson_ratio", p.poisson_ratio},
                               {"density", packing.water_density}}});
  s["wall_material"] = {{"youngs_modulus", p.youngs_modulus}, {"poisson_ratio", p.poisson_ratio}};
  s["models"] = {{"normal", "hertz"},
                 {"tangential", "history"},
                 {"rolling", p.rolling_model},
                 {"cohesion", "truncated_harmonic"}};
  // Cohesion strengths scale with the resolution (docs/bead.md): h(lambda) = lambda h(1).
  auto pair = [&](const char* a, const char* b, double h, double s_eq) {
    return Json{{"species", {a, b}},
                {"restitution", p.restitution},
                {"friction", p.friction_particle},
                {"rolling_friction", p.rolling_friction},
                {"rolling_damping", p.rolling_damping},
                {"cohesion", {{"h", h * lambda}, {"s_eq", s_eq}, {"s_max", p.s_max}}}};
  };
  s["pairs"] = Json::array({pair("tetrapod", "tetrapod", p.h11, p.s_eq11),
                            pair("water", "water", p.h22, p.s_eq22),
                            pair("tetrapod", "water", p.h12, p.s_eq12)});
  s["wall_pairs"] = Json::array();
  for (const char* sp : {"tetrapod", "water"})
    s["wall_pairs"].push_back({{"species", sp},
                               {"restitution", p.restitution},
                               {"friction", p.friction_wall},
                               {"rolling_friction", p.rolling_friction},
                               {"rolling_damping", p.rolling_damping}});
  // Walls start parked far away; the protocol moves them to the bead.
  const double far = 10.0 * packing.domain_radius;
  s["walls"] = Json::array({{{"name", "bottom"}, {"point", {0, 0, -far}}, {"normal", {0, 0, 1}}},
                            {{"name", "top"}, {"point", {0, 0, far}}, {"normal", {0, 0, -1}}}});
  s["tetrapod"] = {{"species", "tetrapod"},
                   {"sphere_radius", packing.tetrapod.sphere_radius},
                   {"circumradius", packing.tetrapod.circumradius}};
  s["spheres"] = Json::array();
  for (const Vec3& x : packing.water_positions)
    s["spheres"].push_back(
        {{"species", "water"}, {"radius", packing.water_radius}, {"position", vec(x)}});
  s["tetrapods"] = Json::array();
  for (std::size_t b = 0; b < packing.tetrapod_centres.size(); ++b) {
    const Quat& q = packing.tetrapod_orientations[b];
    s["tetrapods"].push_back(
        {{"position", vec(packing.tetrapod_centres[b])}, {"orientation", {q.w, q.x, q.y, q.z}}});
  }
  s["neighbor"] = {{"skin", 0.3 * std::min(packing.water_radius, packing.tetrapod.sphere_radius)}};
  // At large strain the soft Hertz contacts of the paper's Y overlap by well over half the small
  // tetrapod radius (F ~ 0.03 N per contact at eps = 0.6); only a centre reaching the partner's
  // surface (or crossing a wall) is a failure, e.g. tetrapod spheres passing through at low Y.
  // The protocol ends a run whose spheres pass through each other (overlap of a whole smaller
  // radius, see deepest_overlap); the solver's own blow-up limit sits beyond that.
  s["limits"] = {{"max_overlap_fraction", 1.5}};
  Scene scene = load_scene(s, "bead of seed " + std::to_string(packing.seed));
  return std::move(scene.system);
}

PreparationReport prepare(System& sys, const bead::Packing& packing, const RunSpec& spec,
                          const std::function<void(const std::string&, double)>& progress) {
  (void)packing;
  PreparationReport rep;
  const double lambda = spec.lambda;
  // 1. Precompaction: a harmonic spherical shell, no damping (Clemmer et al.; paper 2.2.1),
  //    shrinks from the bead's outer radius until the solid fraction inside it reaches the target.
  const Vec3 c = centroid(sys);
  const double r_start = outer_radius(sys, c);
  const double r_end =
      std::cbrt(3.0 * solid_volume(sys) / (4.0 * M_PI * spec.precompaction_volume_fraction));
  const double k = spec.precompaction_shell_stiffness * lambda;
  double shell = r_start;
  // Preparation damping: a drag -m v / tau on every sphere while the packing is prepared (shell
  // and equilibration only, never during a protocol). Without it the elastic energy the shell
  // stores is released as a burst that throws spheres beyond the short cohesion range
  // (s_max = 2.10 reaches 5 % beyond contact) and the bead does not hold together.
  const double tau = spec.preparation_damping_time;
  bool shell_on = true;
  sys.external_forces = [&shell, &shell_on, c, k, tau](System& s) {
    SphereArrays& sp = s.spheres;
    for (std::size_t i = 0; i < sp.size(); ++i) {
      sp.force[i] -= sp.velocity[i] * (sp.mass[i] / tau);
      if (!shell_on) continue;
      const Vec3 d = sp.position[i] - c;
      const double dist = norm(d);
      const double push = dist + sp.radius[i] - shell;
      if (push > 0.0 && dist > 0.0) sp.force[i] -= d * (k * push / dist);
    }
  };
  const double shrink_time = std::max(0.0, r_start - r_end) / spec.precompaction_shell_speed;
  const auto shrink_steps = static_cast<std::uint64_t>(std::ceil(shrink_time / sys.dt));
  const std::uint64_t hold_steps = shrink_steps / 5 + 1;
  const double t0 = sys.time;
  for (std::uint64_t n = 0; n < shrink_steps + hold_steps; ++n) {
    shell = std::max(r_end, r_start - spec.precompaction_shell_speed * (sys.time - t0));
    sys.step();
    if (n % 2000 == 0) {
      sys.check_health();
      if (progress)
        progress("precompaction",
                 static_cast<double>(n) / static_cast<double>(shrink_steps + hold_steps));
    }
  }
  rep.shell_final_radius = shell;
  // Release: the shell widens at the same speed until nothing touches it, so the stored energy
  // leaves slowly while cohesion takes over.
  std::uint64_t release_steps = 0;
  for (;;) {
    double reach = 0.0;
    for (std::size_t i = 0; i < sys.spheres.size(); ++i)
      reach = std::max(reach, norm(sys.spheres.position[i] - c) + sys.spheres.radius[i]);
    if (reach < shell || release_steps > 4 * shrink_steps + 1000) break;
    for (int k2 = 0; k2 < 100; ++k2, ++release_steps) {
      shell += spec.precompaction_shell_speed * sys.dt;
      sys.step();
    }
  }
  shell_on = false;
  rep.precompaction_steps = shrink_steps + hold_steps + release_steps;
  spdlog::info("precompaction: shell {:.4g} -> {:.4g} mm and released, {} steps (dt = {:.3g} s)",
               1e3 * r_start, 1e3 * rep.shell_final_radius, rep.precompaction_steps, sys.dt);

  // 2. Equilibration under cohesion alone, until mean |net force| / mean |contact force| falls
  //    below the criterion, checked every 1000 steps, capped in simulated time.
  const auto cap = static_cast<std::uint64_t>(std::ceil(spec.equilibration_max_time / sys.dt));
  std::uint64_t n = 0;
  rep.equilibration_force_ratio = force_ratio(sys);
  while (n < cap) {
    for (int k2 = 0; k2 < 1000 && n < cap; ++k2, ++n) sys.step();
    sys.check_health();
    rep.equilibration_force_ratio = force_ratio(sys);
    if (progress) progress("equilibration", static_cast<double>(n) / static_cast<double>(cap));
    if (rep.equilibration_force_ratio < spec.equilibration_force_ratio) break;
  }
  sys.external_forces = nullptr;
  rep.equilibration_steps = n;
  rep.equilibration_capped = rep.equilibration_force_ratio >= spec.equilibration_force_ratio;
  rep.bead_diameter = 2.0 * outer_radius(sys, centroid(sys));
  spdlog::info(
      "equilibration: {} steps, force ratio {:.3g} (criterion {:.3g}{}), bead diameter {:.4g} mm",
      n, rep.equilibration_force_ratio, spec.equilibration_force_ratio,
      rep.equilibration_capped ? ", CAP HIT" : "", 1e3 * rep.bead_diameter);
  rep.bead_volume_fraction = solid_volume(sys) / (M_PI / 6.0 * std::pow(rep.bead_diameter, 3));
  return rep;
}

ForceShares force_shares(const System& s) {
  const SphereArrays& sp = s.spheres;
  double by[3] = {0, 0, 0};
  ForceShares out;
  for (std::size_t i = 0; i < sp.size(); ++i) {
    for (std::uint32_t k = s.neighbors.offsets_[i]; k < s.neighbors.offsets_[i + 1]; ++k) {
      const std::uint32_t j = s.neighbors.neighbors_[k];
      const double dn = sp.radius[i] + sp.radius[j] - norm(sp.position[i] - sp.position[j]);
      if (dn <= 0.0) continue;
      const double f = contact::hertz(s.entry_constants[k].hertz, dn, 0.0).force;
      const int kind =
          (sp.species[i] == kTetrapod) + (sp.species[j] == kTetrapod);  // 2 TT, 1 TW, 0 WW
      by[kind] += f;
      ++out.contacts;
    }
  }
  const double total = by[0] + by[1] + by[2];
  if (total > 0) {
    out.tetrapod_tetrapod = by[2] / total;
    out.tetrapod_water = by[1] / total;
    out.water_water = by[0] / total;
  }
  return out;
}

void enable_mechanisms(System& sys, const RunSpec& spec) {
  const MechanismSpec& m = spec.mechanisms;
  const double alpha = m.time_scale;
  // Aging first: a Maxwell element below is relative to the aged bonds (scale_stiffness scales
  // it with them), and a stiffer bead needs a step shorter by sqrt(factor), as the Rayleigh
  // step and a bond's period go with 1 / sqrt(stiffness).
  const double aged = m.aging_factor();
  if (m.aging) {
    sys.scale_stiffness(aged);
    if (aged > 1.0) sys.dt /= std::sqrt(aged);
  }
  if (m.maxwell) {
    // k_m relative to each pair's elastic bond stiffness 2 h (h at this resolution: lambda h).
    const BeadParameters& p = spec.params;
    for (const std::string& pair : m.maxwell_pairs) {
      SpeciesIndex a = kTetrapod, b = kTetrapod;
      double h = p.h11;
      if (pair == "water-water") {
        a = b = kWater;
        h = p.h22;
      } else if (pair == "tetrapod-water") {
        b = kWater;
        h = p.h12;
      } else if (pair != "tetrapod-tetrapod") {
        throw std::invalid_argument("mechanisms.maxwell.pairs: unknown pair '" + pair +
                                    "' (tetrapod-tetrapod, tetrapod-water or water-water)");
      }
      const double k = m.maxwell_stiffness_ratio * 2.0 * h * spec.lambda * aged;
      sys.enable_maxwell(a, b, {k, m.maxwell_relaxation_time / alpha});
    }
  }
  if (m.drainage && m.drainage_model == "biot") {
    // The same time scaling: t_d ~ L^2 mu (1/M + 1/M_d) / k.
    PoreFluidSettings p;
    p.params = {m.permeability * alpha, m.viscosity, m.pore_bulk_modulus, m.pore_range_factor};
    sys.enable_pore_fluid(p);
  } else if (m.drainage) {
    // The drainage time ~ L^2 (mu / k) / M: dividing it by alpha multiplies k by alpha.
    DrainageSettings d;
    d.fluid = kWater;
    d.network = kTetrapod;
    d.params = {m.permeability * alpha, m.viscosity, m.drag_range_factor};
    if (m.pore_pressure)
      d.pore_pressure = contact::PorePressureParams{m.pore_bulk_modulus, m.pore_range_factor};
    sys.enable_drainage(d);
  }
  if (m.maxwell || m.drainage) sys.refresh_neighbors();
}

ProtocolResult run_protocol(System& sys, const RunSpec& spec_in,
                            const std::function<void(const std::string&, double)>& progress) {
  // Rate-time similarity: the protocol runs alpha times faster (speeds x alpha, hold / alpha).
  RunSpec spec = spec_in;
  const double alpha = spec.mechanisms.time_scale;
  spec.protocol.rate *= alpha;
  spec.protocol.pre_compression_rate *= alpha;
  spec.protocol.hold_time /= alpha;
  sys.dt *= spec.protocol_time_step_factor;  // before the mechanisms, which may read the step
  enable_mechanisms(sys, spec);
  const ProtocolSpec& q = spec.protocol;
  ProtocolResult res;
  res.dt = sys.dt;
  res.time_scale = alpha;
  res.wall_speed = q.rate;
  SphereArrays& sp = sys.spheres;
  double zmin = 1e300, zmax = -1e300;
  for (std::size_t i = 0; i < sp.size(); ++i) {
    zmin = std::min(zmin, sp.position[i].z - sp.radius[i]);
    zmax = std::max(zmax, sp.position[i].z + sp.radius[i]);
  }
  Wall& bottom = sys.walls[0];
  Wall& top = sys.walls[1];
  bottom.point = {0, 0, zmin};
  bottom.velocity = {};
  top.point = {0, 0, zmax + q.approach_gap};
  const double approach_rate = q.pre_compression_rate > 0 ? q.pre_compression_rate : q.rate;
  top.velocity = {0, 0, -approach_rate};
  const double height_estimate = zmax - zmin;
  const auto every = static_cast<std::uint64_t>(
      std::max(1.0, std::round(q.sample_strain * height_estimate / q.rate / sys.dt)));

  const double end_strain = q.kind == ProtocolKind::kMonotonic ? q.max_strain : q.target_strain;
  // Generous cap: approach, loading, unloading or hold, three times over.
  const double expected_time =
      (q.approach_gap + 2.0 * end_strain * height_estimate) / approach_rate +
      (q.kind == ProtocolKind::kRelaxation ? q.hold_time : 0.0);
  const auto cap = static_cast<std::uint64_t>(3.0 * expected_time / sys.dt) + 10 * every;

  int phase = 0;
  bool contact = false;
  double top0 = 0.0, hold_start = 0.0;
  std::size_t next_snapshot = 0;
  std::vector<double> snaps = spec.snapshot_strains;
  std::sort(snaps.begin(), snaps.end());
  double eps = 0.0;
  bool done = false;
  for (std::uint64_t n = 1; n <= cap && !done; ++n) {
    sys.step();
    if (n % every) continue;
    // A sphere whose centre crossed a wall plane: the soft contacts let a small tetrapod sphere
    // pass through under load (SPEC 2.5). The curve up to here is valid; the run ends and says so.
    for (const Wall* w : {&bottom, &top}) {
      for (std::uint32_t i : w->candidates) {
        if (dot(sp.position[i] - w->point, w->normal) <= 0.0) {
          res.ended_early = "a " + sys.species_names[sp.species[i]] +
                            " sphere passed through the " + w->name + " wall at strain " +
                            std::to_string(eps);
          done = true;
          break;
        }
      }
      if (done) break;
    }
    if (!done) {
      const auto [overlap, pair] = deepest_overlap(sys);
      if (overlap >= 1.0) {
        res.ended_early = "two spheres (" + pair + ") overlap by " + std::to_string(overlap) +
                          " of the smaller radius at strain " + std::to_string(eps) +
                          ": the soft contacts let them pass through each other";
        done = true;
      }
    }
    if (done) {
      spdlog::warn("protocol ended early: {}", res.ended_early);
      break;
    }
    try {
      sys.check_health();
    } catch (const std::runtime_error& e) {
      throw std::runtime_error(std::string(e.what()) + " (protocol phase " + std::to_string(phase) +
                               ", strain " + std::to_string(eps) + ")");
    }
    res.pore_fluid_diffusion_max =
        std::max(res.pore_fluid_diffusion_max, sys.pore_fluid_stats().diffusion_number);
    const double f = top.force.z;  // particles push the upper wall up
    const double width = lateral_width(sys);
    if (!contact && f > 0.0) {
      contact = true;
      res.contact_time = sys.time;
      top0 = top.point.z;
      res.initial_height = top.point.z - bottom.point.z;
      res.initial_width = width;
      top.velocity = {0, 0, -q.rate};
      phase = 1;
    }
    eps = contact ? (top0 - top.point.z) / res.initial_height : 0.0;
    res.time.push_back(sys.time);
    res.top_z.push_back(top.point.z);
    res.bottom_z.push_back(bottom.point.z);
    res.force.push_back(f);
    res.bottom_force.push_back(-bottom.force.z);
    res.strain.push_back(eps);
    res.lateral_width.push_back(width);
    if (sys.pore_fluid) {
      const PoreFluidStats pf = sys.pore_fluid_stats();
      res.pore_pressure_mean.push_back(pf.mean_pressure);
      res.pore_pressure_abs_mean.push_back(pf.mean_abs_pressure);
      res.pore_fluid_drained.push_back(pf.drained_volume);
    }
    res.phase.push_back(phase);
    if (phase == 1) {
      while (next_snapshot < snaps.size() && eps >= snaps[next_snapshot]) {
        Snapshot s;
        s.strain = eps;
        for (std::size_t i = 0; i < sp.size(); ++i) {
          s.position.insert(s.position.end(),
                            {sp.position[i].x, sp.position[i].y, sp.position[i].z});
          s.radius.push_back(sp.radius[i]);
          s.species.push_back(sp.species[i]);
        }
        s.shares = force_shares(sys);
        res.snapshots.push_back(std::move(s));
        ++next_snapshot;
      }
      if (eps >= end_strain) {
        if (q.kind == ProtocolKind::kMonotonic) done = true;
        if (q.kind == ProtocolKind::kCyclic) {
          phase = 2;
          top.velocity = {0, 0, q.rate};
        }
        if (q.kind == ProtocolKind::kRelaxation) {
          phase = 3;
          top.velocity = {};
          hold_start = sys.time;
        }
      }
    } else if (phase == 2) {
      if (f <= 0.0 || top.point.z >= top0) {
        res.residual_strain = std::max(0.0, eps);
        done = true;
      }
    } else if (phase == 3) {
      if (sys.time - hold_start >= q.hold_time) done = true;
    }
    if (progress && res.time.size() % 20 == 0)
      progress(phase == 0   ? "approach"
               : phase == 1 ? "loading"
               : phase == 2 ? "unloading"
                            : "hold",
               phase == 3 ? (sys.time - hold_start) / q.hold_time : eps / end_strain);
  }
  res.steps = sys.step_count;
  spdlog::info(
      "protocol: contact at t = {:.4g} s, H0 = {:.4g} mm, strain reached {:.3f}, {} samples",
      res.contact_time, 1e3 * res.initial_height, eps, res.time.size());
  if (!done)
    throw std::runtime_error("protocol did not finish within " + std::to_string(cap) +
                             " steps (strain reached " + std::to_string(eps) + ")");

  // The loading branch on the uniform strain grid.
  std::vector<double> le, lf, lw;
  for (std::size_t k = 0; k < res.time.size(); ++k)
    if (res.phase[k] == 1) {
      le.push_back(res.strain[k]);
      lf.push_back(res.force[k]);
      lw.push_back(res.lateral_width[k]);
    }
  const double e_max = le.empty() ? 0.0 : le.back();
  for (double e = 0.0; e <= e_max + 1e-12; e += spec.strain_grid_step) {
    res.grid_strain.push_back(e);
    res.grid_force.push_back(interpolate(le, lf, e));
  }
  // Eq. 3 of the paper: nu = (dD / D0) / (dL / L0); TAR30 the same ratio at 30 % strain.
  auto ratio_at = [&](double e) {
    const double w = interpolate(le, lw, e);
    return std::isnan(w) ? kNaN : ((w - res.initial_width) / res.initial_width) / e;
  };
  res.tar30 = ratio_at(0.30);
  res.poisson_apparent = ratio_at(0.075);
  // Inertial number at the peak force, with the water spheres (most of the bead) as the grains.
  double f_max = 0.0;
  for (double f : res.force) f_max = std::max(f_max, f);
  if (sys.n_free > 0 && f_max > 0.0 && res.initial_height > 0.0 && res.initial_width > 0.0) {
    const double r = sp.radius[0];
    const double rho = sp.mass[0] / sphere_volume(r);
    const double pressure = f_max / (0.25 * M_PI * res.initial_width * res.initial_width);
    res.inertial_number = q.rate / res.initial_height * 2.0 * r * std::sqrt(rho / pressure);
  }
  res.pore_fluid = sys.pore_fluid_stats();
  res.drag_step_number = sys.drag_step_number();
  res.drag_solve = sys.drag_solve_stats();  // counted since enable_mechanisms switched it on
  if (spec.mechanisms.maxwell || spec.mechanisms.drainage) {
    std::size_t peak = 0;
    for (std::size_t k = 0; k < res.force.size(); ++k)
      if (res.force[k] > res.force[peak]) peak = k;
    double mass = 0.0;
    for (double m : sp.mass) mass += m;
    std::vector<double> hold_t, hold_f;
    for (std::size_t k = 0; k < res.time.size(); ++k)
      if (res.phase[k] == 3) {
        hold_t.push_back(res.time[k]);
        hold_f.push_back(res.force[k]);
      }
    if (!res.force.empty())
      res.time_check = time_scale_check(spec.mechanisms, res.initial_height, res.initial_width,
                                        res.force[peak], res.strain[peak], mass, hold_t, hold_f);
    const TimeScaleCheck& c = res.time_check;
    if (c.applies && !c.resolved) {
      std::string items;
      for (const MechanismTime& t : c.times)
        if (t.ratio < kResolvedWaveTimes)
          items += fmt::format("{}{} {:.3g} s ({:.2g} wave times)", items.empty() ? "" : ", ",
                               t.source, t.half_time, t.ratio);
      const double alpha = spec.mechanisms.time_scale;
      spdlog::warn(
          "time scale: half-times below {} wave times of the bead (t_w = {:.3g} s simulated): "
          "{}; the bead's inertia is part of that relaxation{}",
          kResolvedWaveTimes, c.wave_time, items,
          alpha != 1.0 ? fmt::format(", and its real-time reading (x time_scale {:.4g}) is too "
                                     "long: lower the time scale",
                                     alpha)
                       : std::string(": the run is not quasi-static in its mechanism's time"));
    }
  }
  return res;
}

TimeScaleCheck time_scale_check(const MechanismSpec& m, double initial_height, double initial_width,
                                double peak_force, double peak_strain, double mass,
                                const std::vector<double>& hold_time,
                                const std::vector<double>& hold_force) {
  TimeScaleCheck c;
  if (!(m.maxwell || m.drainage) || !(initial_height > 0.0) || !(initial_width > 0.0) ||
      !(peak_force > 0.0) || !(peak_strain > 0.0) || !(mass > 0.0))
    return c;
  const double alpha = m.time_scale;
  const double area = 0.25 * M_PI * initial_width * initial_width;
  c.applies = true;
  c.density = mass / (area * initial_height * 2.0 / 3.0);  // the spheroid H0 x W0 x W0
  c.apparent_modulus = peak_force / area / peak_strain;
  c.wave_time = initial_height * std::sqrt(c.density / c.apparent_modulus);
  if (m.maxwell)
    c.times.push_back({"maxwell", m.maxwell_relaxation_time * std::log(2.0) / alpha, 0.0});
  if (m.drainage && m.permeability > 0.0) {
    const double compliance =
        1.0 / c.apparent_modulus + (m.pore_pressure ? 1.0 / m.pore_bulk_modulus : 0.0);
    const double a = 0.5 * initial_height;
    c.times.push_back(
        {"drainage",
         kSphereConsolidationHalfTime * a * a * m.viscosity * compliance / (alpha * m.permeability),
         0.0});
  }
  if (hold_time.size() >= 2 && hold_force.front() > 0.0) {
    const double drop = hold_force.front() - hold_force.back();
    if (drop >= kHoldRelaxedMin * hold_force.front()) {
      const double target = hold_force.front() - 0.5 * drop;
      std::size_t k = 1;
      while (k + 1 < hold_force.size() && hold_force[k] > target) ++k;
      c.times.push_back({"hold", hold_time[k] - hold_time.front(), 0.0});
    }
  }
  if (c.times.empty()) return TimeScaleCheck{};
  c.min_ratio = std::numeric_limits<double>::infinity();
  for (MechanismTime& t : c.times) {
    t.ratio = t.half_time / c.wave_time;
    c.min_ratio = std::min(c.min_ratio, t.ratio);
  }
  c.resolved = c.min_ratio >= kResolvedWaveTimes;
  return c;
}

namespace {

void write_xdmf(const std::string& h5path, const std::string& xmf, const ProtocolResult& r) {
  std::ofstream out(xmf);
  const std::string base = h5path.substr(h5path.find_last_of('/') + 1);
  out << "<?xml version=\"1.0\" ?>\n<Xdmf Version=\"3.0\">\n <Domain>\n"
      << "  <Grid Name=\"bead\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
  for (std::size_t k = 0; k < r.snapshots.size(); ++k) {
    const std::size_t n = r.snapshots[k].radius.size();
    const std::string g = base + ":/snapshots/" + std::to_string(k);
    out << "   <Grid Name=\"strain " << r.snapshots[k].strain << "\" GridType=\"Uniform\">\n"
        << "    <Time Value=\"" << r.snapshots[k].strain << "\"/>\n"
        << "    <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" << n << "\"/>\n"
        << "    <Geometry GeometryType=\"XYZ\"><DataItem Dimensions=\"" << n
        << " 3\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">" << g
        << "/position</DataItem></Geometry>\n"
        << "    <Attribute Name=\"radius\" Center=\"Node\"><DataItem Dimensions=\"" << n
        << "\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">" << g
        << "/radius</DataItem></Attribute>\n"
        << "    <Attribute Name=\"species\" Center=\"Node\"><DataItem Dimensions=\"" << n
        << "\" NumberType=\"Int\" Precision=\"8\" Format=\"HDF\">" << g
        << "/species</DataItem></Attribute>\n"
        << "   </Grid>\n";
  }
  out << "  </Grid>\n </Domain>\n</Xdmf>\n";
  if (!out) throw std::runtime_error(xmf + ": cannot write");
}

Json stats_json(const bead::PackingStats& s) {
  return {{"n_tetrapods", s.n_tetrapods},
          {"n_surface_tetrapods", s.n_surface_tetrapods},
          {"n_water", s.n_water},
          {"n_water_sites", s.n_water_sites},
          {"n_overlap_removed", s.n_overlap_removed},
          {"alginate_mass_fraction", s.alginate_mass_fraction},
          {"solid_volume", s.solid_volume},
          {"bead_diameter", s.bead_diameter},
          {"solid_volume_fraction", s.solid_volume_fraction},
          {"solid_volume_fraction_target", s.solid_volume_fraction_target},
          {"lattice_spacing", s.lattice_spacing},
          {"lattice_gap", s.lattice_gap}};
}

}  // namespace

void write_result(const std::string& path, const RunSpec& spec, std::uint64_t seed,
                  const bead::Packing& packing, const PreparationReport& prep,
                  const ProtocolResult& r, double wall_seconds) {
  write_atomically(path, [&](const std::string& tmp) {
    h5::File f = h5::File::create(tmp);
    f.write_attribute("/", "kind", "bead");
    f.write_attribute("/", "config", spec.resolved.dump());
    f.write_attribute("/", "seed", std::to_string(seed));
    f.write_attribute("/", "solver_version", kSolverVersion);
    f.write_attribute("/", "solver_build", kSolverBuild);
    f.write_attribute("/", "recipe", packing.recipe.label);
    Json levers = Json::array();
    if (spec.lambda != 1.0)
      levers.push_back({{"lever", "coarse_resolution"}, {"lambda", spec.lambda}});
    if (spec.params.youngs_modulus != 1.0e8)
      levers.push_back({{"lever", "youngs_modulus"}, {"value", spec.params.youngs_modulus}});
    if (spec.preset == "small")
      levers.push_back({{"lever", "small_bead"}, {"diameter_ratio", spec.diameter_ratio}});
    if (spec.mechanisms.time_scale != 1.0)
      levers.push_back({{"lever", "time_scale"}, {"alpha", spec.mechanisms.time_scale}});
    f.write_attribute("/", "levers", levers.dump());
    Json prep_json = {{"precompaction_steps", prep.precompaction_steps},
                      {"shell_final_radius", prep.shell_final_radius},
                      {"equilibration_steps", prep.equilibration_steps},
                      {"equilibration_force_ratio", prep.equilibration_force_ratio},
                      {"equilibration_capped", prep.equilibration_capped},
                      {"bead_diameter", prep.bead_diameter},
                      {"bead_volume_fraction", prep.bead_volume_fraction},
                      {"wall_seconds", wall_seconds},
                      {"steps_total", r.steps}};
    f.write_attribute("/", "packing_stats", stats_json(packing.stats).dump());
    f.write_attribute("/", "preparation", prep_json.dump());
    const hsize_t t = r.time.size();
    f.create_group("/series");
    f.write("/series/time", r.time, {t});
    f.write("/series/top_wall_z", r.top_z, {t});
    f.write("/series/bottom_wall_z", r.bottom_z, {t});
    f.write("/series/force", r.force, {t});
    f.write("/series/bottom_force", r.bottom_force, {t});
    f.write("/series/strain", r.strain, {t});
    f.write("/series/lateral_width", r.lateral_width, {t});
    f.write("/series/phase", r.phase, {t});
    if (!r.pore_pressure_mean.empty()) {  // the Biot pore fluid (drainage model "biot")
      f.write("/series/pore_pressure_mean", r.pore_pressure_mean, {t});
      f.write("/series/pore_pressure_abs_mean", r.pore_pressure_abs_mean, {t});
      f.write("/series/pore_fluid_drained_volume", r.pore_fluid_drained, {t});
    }
    f.create_group("/curve");
    f.write("/curve/strain", r.grid_strain, {r.grid_strain.size()});
    f.write("/curve/force", r.grid_force, {r.grid_force.size()});
    Json derived = {{"contact_time", r.contact_time},
                    {"ended_early", r.ended_early},
                    {"max_strain_reached", r.grid_strain.empty() ? 0.0 : r.grid_strain.back()},
                    {"initial_height", r.initial_height},
                    {"initial_width", r.initial_width},
                    {"residual_strain", r.residual_strain},
                    {"tar30", std::isnan(r.tar30) ? Json() : Json(r.tar30)},
                    {"poisson_apparent_7_5",
                     std::isnan(r.poisson_apparent) ? Json() : Json(r.poisson_apparent)}};
    for (double e : {0.2, 0.4, 0.5}) {
      const double fv = interpolate(r.grid_strain, r.grid_force, e);
      derived["force_at_" + std::to_string(e).substr(0, 3)] = std::isnan(fv) ? Json() : Json(fv);
    }
    Json shares = Json::array();
    for (const Snapshot& s : r.snapshots)
      shares.push_back({{"strain", s.strain},
                        {"contacts", s.shares.contacts},
                        {"tetrapod_tetrapod", s.shares.tetrapod_tetrapod},
                        {"tetrapod_water", s.shares.tetrapod_water},
                        {"water_water", s.shares.water_water}});
    derived["contact_force_shares"] = shares;
    derived["time_scale"] = r.time_scale;
    derived["protocol_dt_s"] = r.dt;
    derived["protocol_time_step_factor"] = spec.protocol_time_step_factor;
    derived["wall_speed_simulated_m_s"] = r.wall_speed;
    derived["inertial_number"] = r.inertial_number;
    if (r.time_check.applies) {
      const TimeScaleCheck& c = r.time_check;
      Json times = Json::object();
      for (const MechanismTime& t : c.times)
        times[t.source] = {{"half_time_simulated_s", t.half_time},
                           {"half_time_real_s", t.half_time * r.time_scale},
                           {"wave_times", t.ratio}};
      derived["time_scale_check"] = {{"wave_time_s", c.wave_time},
                                     {"density_kg_m3", c.density},
                                     {"apparent_modulus_pa", c.apparent_modulus},
                                     {"half_times", times},
                                     {"min_wave_times", c.min_ratio},
                                     {"resolved", c.resolved},
                                     {"resolved_at_wave_times", kResolvedWaveTimes}};
    }
    if (spec.mechanisms.drainage && spec.mechanisms.drainage_model == "biot") {
      derived["pore_fluid"] = {{"drained_rows", r.pore_fluid.drained_rows},
                               {"drained_volume_m3", r.pore_fluid.drained_volume},
                               {"mean_pressure_pa", r.pore_fluid.mean_pressure},
                               {"max_pressure_pa", r.pore_fluid.max_pressure},
                               {"diffusion_number_max", r.pore_fluid_diffusion_max}};
    } else if (spec.mechanisms.drainage) {
      derived["drag_step_number"] = r.drag_step_number;
      derived["drag_solve_iterations"] = {{"mean", r.drag_solve.mean_iterations()},
                                          {"max", r.drag_solve.max_iterations}};
    }
    f.write_attribute("/", "derived", derived.dump());
    f.create_group("/snapshots");
    for (std::size_t k = 0; k < r.snapshots.size(); ++k) {
      const std::string g = "/snapshots/" + std::to_string(k);
      const Snapshot& s = r.snapshots[k];
      f.create_group(g);
      f.write(g + "/position", s.position, {s.radius.size(), 3});
      f.write(g + "/radius", s.radius, {s.radius.size()});
      f.write(g + "/species", s.species, {s.species.size()});
      f.write_attribute(g, "strain", std::to_string(s.strain));
    }
    f.close();
  });
  const std::string xmf = path.substr(0, path.find_last_of('.')) + ".xmf";
  write_xdmf(path, xmf, r);
}

void write_packing(const std::string& path, const bead::Packing& p, const Json& meta) {
  write_atomically(path, [&](const std::string& tmp) {
    h5::File f = h5::File::create(tmp);
    f.write_attribute("/", "kind", "packing");
    f.write_attribute("/", "meta", meta.dump());
    f.write_attribute("/", "stats", stats_json(p.stats).dump());
    f.write_attribute("/", "seed", std::to_string(p.seed));
    f.write_attribute("/", "solver_version", kSolverVersion);
    const Json geo = {{"water_radius", p.water_radius},
                      {"water_density", p.water_density},
                      {"tetrapod_sphere_radius", p.tetrapod.sphere_radius},
                      {"tetrapod_circumradius", p.tetrapod.circumradius},
                      {"tetrapod_density", p.tetrapod_density},
                      {"domain_radius", p.domain_radius},
                      {"resolution", p.recipe.resolution},
                      {"recipe", p.recipe.label}};
    f.write_attribute("/", "geometry", geo.dump());
    std::vector<double> w, c, q;
    for (const Vec3& x : p.water_positions) w.insert(w.end(), {x.x, x.y, x.z});
    for (const Vec3& x : p.tetrapod_centres) c.insert(c.end(), {x.x, x.y, x.z});
    for (const Quat& o : p.tetrapod_orientations) q.insert(q.end(), {o.w, o.x, o.y, o.z});
    f.write("/water_positions", w, {p.water_positions.size(), 3});
    f.write("/tetrapod_centres", c, {p.tetrapod_centres.size(), 3});
    f.write("/tetrapod_orientations", q, {p.tetrapod_orientations.size(), 4});
    f.close();
  });
}

bead::Packing read_packing(const std::string& path) {
  const h5::File f = h5::File::open_read(path);
  if (f.read_attribute("/", "kind") != "packing")
    throw InputError(path + ": not a tetragel packing file (kind attribute)");
  bead::Packing p;
  const Json geo = Json::parse(f.read_attribute("/", "geometry"));
  p.water_radius = geo.at("water_radius");
  p.water_density = geo.at("water_density");
  p.tetrapod = {geo.at("tetrapod_sphere_radius"), geo.at("tetrapod_circumradius")};
  p.tetrapod_density = geo.at("tetrapod_density");
  p.domain_radius = geo.at("domain_radius");
  p.recipe.resolution = geo.at("resolution");
  p.recipe.label = geo.at("recipe");
  p.seed = std::stoull(f.read_attribute("/", "seed"));
  const Json st = Json::parse(f.read_attribute("/", "stats"));
  p.stats.n_tetrapods = st.at("n_tetrapods");
  p.stats.n_water = st.at("n_water");
  p.stats.alginate_mass_fraction = st.at("alginate_mass_fraction");
  p.stats.solid_volume_fraction = st.at("solid_volume_fraction");
  p.stats.bead_diameter = st.at("bead_diameter");
  p.stats.solid_volume = st.at("solid_volume");
  const auto w = f.read_doubles("/water_positions");
  for (std::size_t k = 0; k + 2 < w.size(); k += 3)
    p.water_positions.push_back({w[k], w[k + 1], w[k + 2]});
  const auto c = f.read_doubles("/tetrapod_centres");
  for (std::size_t k = 0; k + 2 < c.size(); k += 3)
    p.tetrapod_centres.push_back({c[k], c[k + 1], c[k + 2]});
  const auto q = f.read_doubles("/tetrapod_orientations");
  for (std::size_t k = 0; k + 3 < q.size(); k += 4)
    p.tetrapod_orientations.push_back({q[k], q[k + 1], q[k + 2], q[k + 3]});
  return p;
}

void run(const RunSpec& spec, std::uint64_t seed, const std::string& out,
         const std::function<void(const std::string&, double)>& progress) {
  const auto start = std::chrono::steady_clock::now();
  bead::Packing packing;
  if (!spec.packing_file.empty()) {
    packing = read_packing(spec.packing_file);
  } else {
    packing = bead::generate_packing(recipe_for(spec), seed);
  }
  System sys = build_system(packing, spec);
  PreparationReport prep;
  try {
    prep = prepare(sys, packing, spec, progress);
  } catch (const InputError&) {
    throw;
  } catch (const std::runtime_error& e) {
    throw PreparationUnstable(std::string("while preparing the bead: ") + e.what());
  }
  const ProtocolResult res = run_protocol(sys, spec, progress);
  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  write_result(out, spec, seed, packing, prep, res, wall);
}

}  // namespace tetragel::bead_run
