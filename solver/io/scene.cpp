#include "solver/io/scene.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>

#include "solver/io/embedded_schemas.h"
#include "solver/json/schema.h"

namespace tetragel {
namespace {

using Json = nlohmann::json;

Vec3 vec3(const Json& a) {
  return {a.at(0).get<double>(), a.at(1).get<double>(), a.at(2).get<double>()};
}
Vec3 vec3_or_zero(const Json& obj, const char* key) {
  return obj.contains(key) ? vec3(obj.at(key)) : Vec3{};
}

const tetragel::json::Schema& scene_schema() {
  static const tetragel::json::Schema schema(Json::parse(schemas::kScene));
  return schema;
}

[[noreturn]] void fail(const std::string& source, const std::string& pointer,
                       const std::string& rule, const std::string& message) {
  throw InputError(source + ": " + (pointer.empty() ? "/" : pointer) + ": " + message + " [" +
                   rule + "]");
}

struct ContactInput {
  double restitution;
  double friction;
  double rolling_friction;
  double rolling_damping;
};

ContactInput contact_input(const Json& j) {
  return {j.at("restitution").get<double>(), j.value("friction", 0.0),
          j.value("rolling_friction", 0.0), j.value("rolling_damping", 0.0)};
}

PairConstants make_constants(const contact::ElasticMaterial& a, const contact::ElasticMaterial& b,
                             const ContactInput& c) {
  PairConstants pc;
  pc.hertz.effective_youngs = contact::effective_youngs_modulus(a, b);
  pc.hertz.effective_shear = contact::effective_shear_modulus(a, b);
  pc.hertz.damping_factor = -2.0 * std::sqrt(5.0 / 6.0) * contact::damping_beta(c.restitution);
  pc.tangential.friction = c.friction;
  pc.rolling.rolling_friction = c.rolling_friction;
  pc.rolling.rolling_damping = c.rolling_damping;
  return pc;
}

// Builds the system from a scene that passed the schema.
Scene build_scene(const Json& in, const std::string& source) {
  Scene scene;
  scene.resolved = in;
  System& sys = scene.system;

  // Species.
  std::map<std::string, SpeciesIndex> species_index;
  std::vector<contact::ElasticMaterial> material;
  std::vector<double> density;
  const Json& species = in.at("species");
  for (std::size_t k = 0; k < species.size(); ++k) {
    const std::string name = species[k].at("name");
    if (species_index.count(name))
      fail(source, "/species/" + std::to_string(k) + "/name", "unique",
           "species '" + name + "' is defined twice");
    species_index[name] = static_cast<SpeciesIndex>(k);
    sys.species_names.push_back(name);
    material.push_back({species[k].at("youngs_modulus"), species[k].at("poisson_ratio")});
    density.push_back(species[k].at("density"));
  }
  const std::size_t ns = species.size();
  sys.n_species = ns;
  auto lookup = [&](const Json& name, const std::string& pointer) {
    const auto it = species_index.find(name.get<std::string>());
    if (it == species_index.end())
      fail(source, pointer, "species", "unknown species '" + name.get<std::string>() + "'");
    return it->second;
  };

  // Models (the registry is the one list of keywords).
  const Json& models = in.at("models");
  auto pick = [&](const auto& table, const char* key, auto fallback) {
    if (!models.contains(key)) return fallback;
    const auto kind = contact::find_law(table, models.at(key).get<std::string>());
    if (!kind) fail(source, std::string("/models/") + key, "enum", "unknown law");
    return *kind;
  };
  sys.models.normal = pick(contact::kNormalLaws, "normal", contact::NormalKind::kHertz);
  sys.models.tangential =
      pick(contact::kTangentialLaws, "tangential", contact::TangentialKind::kHistory);
  sys.models.rolling = pick(contact::kRollingLaws, "rolling", contact::RollingKind::kNone);
  sys.models.cohesion = pick(contact::kCohesionLaws, "cohesion", contact::CohesionKind::kNone);

  // Species pairs: every unordered pair exactly once.
  sys.pair.assign(ns * ns, PairConstants{});
  std::vector<int> seen(ns * ns, 0);
  const Json& pairs = in.at("pairs");
  for (std::size_t k = 0; k < pairs.size(); ++k) {
    const std::string ptr = "/pairs/" + std::to_string(k);
    const SpeciesIndex a = lookup(pairs[k].at("species")[0], ptr + "/species/0");
    const SpeciesIndex b = lookup(pairs[k].at("species")[1], ptr + "/species/1");
    if (seen[a * ns + b])
      fail(source, ptr + "/species", "unique", "this species pair is given twice");
    PairConstants pc = make_constants(material[a], material[b], contact_input(pairs[k]));
    if (pairs[k].contains("cohesion")) {
      const Json& c = pairs[k].at("cohesion");
      pc.cohesion = {c.at("h"), c.at("s_eq"), c.at("s_max")};
      if (pc.cohesion.s_max <= pc.cohesion.s_eq)
        fail(source, ptr + "/cohesion/s_max", "s_max > s_eq",
             "the cut-off must lie beyond the equilibrium distance");
      pc.cohesive = pc.cohesion.strength > 0.0;
      pc.reach_factor = std::max(1.0, 0.5 * pc.cohesion.s_max);
    }
    sys.pair[a * ns + b] = sys.pair[b * ns + a] = pc;
    seen[a * ns + b] = seen[b * ns + a] = 1;
  }
  for (std::size_t a = 0; a < ns; ++a)
    for (std::size_t b = a; b < ns; ++b)
      if (!seen[a * ns + b])
        fail(source, "/pairs", "complete",
             "no entry for species pair [" + sys.species_names[a] + ", " + sys.species_names[b] +
                 "]: every pair of species needs its contact parameters");

  // Mechanisms (docs/mechanisms.md): off unless the model slot names them.
  const auto bond_viscosity =
      pick(contact::kBondViscosityLaws, "bond_viscosity", contact::BondViscosityKind::kNone);
  for (std::size_t k = 0; k < pairs.size(); ++k) {
    if (!pairs[k].contains("maxwell")) continue;
    const std::string ptr = "/pairs/" + std::to_string(k) + "/maxwell";
    if (bond_viscosity != contact::BondViscosityKind::kMaxwell)
      fail(source, ptr, "models",
           "Maxwell parameters are given but models.bond_viscosity is not \"maxwell\"");
    const Json& m = pairs[k].at("maxwell");
    try {
      sys.enable_maxwell(species_index.at(pairs[k].at("species")[0]),
                         species_index.at(pairs[k].at("species")[1]),
                         {m.at("stiffness"), m.at("relaxation_time")});
    } catch (const std::invalid_argument& e) {
      fail(source, ptr, "maxwell", e.what());
    }
  }
  if (bond_viscosity == contact::BondViscosityKind::kMaxwell &&
      sys.models.bond_viscosity != contact::BondViscosityKind::kMaxwell)
    fail(source, "/models/bond_viscosity", "maxwell", "no pair gives \"maxwell\" parameters");
  const auto drainage = pick(contact::kDrainageLaws, "drainage", contact::DrainageKind::kNone);
  if (in.contains("drainage") != (drainage == contact::DrainageKind::kDarcy))
    fail(source, "/drainage", "models",
         "the \"drainage\" block and models.drainage = \"darcy\" go together");
  if (drainage == contact::DrainageKind::kDarcy) {
    const Json& d = in.at("drainage");
    DrainageSettings ds;
    ds.fluid = lookup(d.at("fluid_species"), "/drainage/fluid_species");
    ds.network = lookup(d.at("network_species"), "/drainage/network_species");
    ds.params = {d.at("permeability"), d.at("viscosity"), d.value("range_factor", 2.0)};
    if (d.contains("bulk_modulus"))
      ds.pore_pressure =
          contact::PorePressureParams{d.at("bulk_modulus"), d.value("pressure_range_factor", 1.5)};
    else if (d.contains("pressure_range_factor"))
      fail(source, "/drainage/pressure_range_factor", "drainage",
           "a pressure range factor without a bulk modulus (the pore pressure is off)");
    try {
      sys.enable_drainage(ds);
    } catch (const std::invalid_argument& e) {
      fail(source, "/drainage", "drainage", e.what());
    }
    scene.resolved["drainage"]["range_factor"] = ds.params.range_factor;
    if (ds.pore_pressure)
      scene.resolved["drainage"]["pressure_range_factor"] = ds.pore_pressure->range_factor;
  }

  // Walls.
  if (in.contains("walls")) {
    if (!in.contains("wall_material"))
      fail(source, "", "required", "walls are given but no \"wall_material\"");
    const contact::ElasticMaterial wm{in.at("wall_material").at("youngs_modulus"),
                                      in.at("wall_material").at("poisson_ratio")};
    sys.wall_pair.assign(ns, PairConstants{});
    std::vector<int> wseen(ns, 0);
    const Json& wp = in.value("wall_pairs", Json::array());
    for (std::size_t k = 0; k < wp.size(); ++k) {
      const std::string ptr = "/wall_pairs/" + std::to_string(k);
      const SpeciesIndex a = lookup(wp[k].at("species"), ptr + "/species");
      if (wseen[a]) fail(source, ptr + "/species", "unique", "species given twice");
      sys.wall_pair[a] = make_constants(material[a], wm, contact_input(wp[k]));
      wseen[a] = 1;
    }
    for (std::size_t a = 0; a < ns; ++a)
      if (!wseen[a])
        fail(source, "/wall_pairs", "complete",
             "no wall contact parameters for species '" + sys.species_names[a] + "'");
    const Json& walls = in.at("walls");
    for (std::size_t k = 0; k < walls.size(); ++k) {
      Wall w;
      w.name = walls[k].at("name");
      w.point = vec3(walls[k].at("point"));
      const Vec3 nrm = vec3(walls[k].at("normal"));
      if (norm(nrm) == 0.0)
        fail(source, "/walls/" + std::to_string(k) + "/normal", "nonzero", "the normal is zero");
      w.normal = nrm * (1.0 / norm(nrm));
      w.velocity = vec3_or_zero(walls[k], "velocity");
      sys.walls.push_back(std::move(w));
    }
  }

  // Particles: free spheres first, then the member spheres of the tetrapods.
  const Json& spheres = in.value("spheres", Json::array());
  const Json& tetrapods = in.value("tetrapods", Json::array());
  sys.n_free = spheres.size();
  const std::size_t n_total = sys.n_free + 4 * tetrapods.size();
  sys.spheres.resize(n_total);
  SphereArrays& sp = sys.spheres;
  for (std::size_t k = 0; k < spheres.size(); ++k) {
    const std::string ptr = "/spheres/" + std::to_string(k);
    const Json& s = spheres[k];
    const SpeciesIndex si = lookup(s.at("species"), ptr + "/species");
    const double r = s.at("radius");
    sp.position[k] = vec3(s.at("position"));
    sp.velocity[k] = vec3_or_zero(s, "velocity");
    sp.angular_velocity[k] = vec3_or_zero(s, "angular_velocity");
    sp.radius[k] = r;
    sp.mass[k] = sp.contact_mass[k] = density[si] * 4.0 / 3.0 * M_PI * r * r * r;
    sp.species[k] = si;
    sp.group[k] = static_cast<std::int32_t>(k);
  }
  if (!tetrapods.empty()) {
    if (!in.contains("tetrapod"))
      fail(source, "", "required", "tetrapods are given but no \"tetrapod\" geometry");
    const Json& g = in.at("tetrapod");
    TetrapodArrays& t = sys.tetrapods;
    t.species = lookup(g.at("species"), "/tetrapod/species");
    t.sphere_radius = g.at("sphere_radius");
    t.circumradius = g.at("circumradius");
    const double r = t.sphere_radius;
    const double m_sphere = density[t.species] * 4.0 / 3.0 * M_PI * r * r * r;
    t.mass = 4.0 * m_sphere;
    t.inertia = tetrapod_inertia(m_sphere, r, t.circumradius);
    t.offsets = regular_tetrahedron(t.circumradius);
    t.resize(tetrapods.size());
    for (std::size_t b = 0; b < tetrapods.size(); ++b) {
      const Json& tj = tetrapods[b];
      const std::string ptr = "/tetrapods/" + std::to_string(b);
      t.position[b] = vec3(tj.at("position"));
      t.velocity[b] = vec3_or_zero(tj, "velocity");
      Quat q{};
      if (tj.contains("orientation")) {
        const Json& o = tj.at("orientation");
        q = {o[0].get<double>(), o[1].get<double>(), o[2].get<double>(), o[3].get<double>()};
        const double qn = std::sqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z);
        if (std::fabs(qn - 1.0) > 1e-6)
          fail(source, ptr + "/orientation", "unit quaternion",
               "the orientation quaternion has norm " + std::to_string(qn) + ", expected 1");
        q = normalized(q);
      }
      t.orientation[b] = q;
      t.angular_momentum[b] = vec3_or_zero(tj, "angular_velocity") * t.inertia;
      for (std::size_t k = 0; k < 4; ++k) {
        const std::size_t m = sys.n_free + 4 * b + k;
        sp.radius[m] = r;
        sp.mass[m] = m_sphere;
        sp.contact_mass[m] = t.mass;
        sp.species[m] = t.species;
        sp.group[m] = static_cast<std::int32_t>(sys.n_free + b);
      }
    }
  }
  if (n_total == 0) fail(source, "/spheres", "minItems", "the scene has no particles");

  // Time step: explicit, or a fraction of the smallest sphere's Rayleigh time.
  const Json& time = in.at("time");
  double rayleigh = 1e300;
  for (std::size_t i = 0; i < n_total; ++i) {
    const SpeciesIndex si = sp.species[i];
    rayleigh = std::min(rayleigh, contact::rayleigh_time(sp.radius[i], density[si], material[si]));
  }
  if (time.contains("dt") && time.contains("dt_rayleigh_fraction"))
    fail(source, "/time", "oneOf", "give either \"dt\" or \"dt_rayleigh_fraction\", not both");
  sys.dt = time.contains("dt") ? time.at("dt").get<double>()
                               : time.value("dt_rayleigh_fraction", 0.1) * rayleigh;
  scene.run.sample_every = time.value("sample_every", std::uint64_t{100});
  scene.run.steps =
      time.contains("steps")
          ? time.at("steps").get<std::uint64_t>()
          : static_cast<std::uint64_t>(std::llround(time.at("duration").get<double>() / sys.dt));

  // Body forces, neighbour skin, limits.
  sys.body_forces.gravity = vec3_or_zero(in, "gravity");
  if (in.contains("central_force")) {
    sys.body_forces.central = true;
    sys.body_forces.central_centre = vec3(in.at("central_force").at("centre"));
    sys.body_forces.central_acceleration = in.at("central_force").at("acceleration");
  }
  double r_min = 1e300;
  for (double r : sp.radius) r_min = std::min(r_min, r);
  sys.skin = in.contains("neighbor") && in.at("neighbor").contains("skin")
                 ? in.at("neighbor").at("skin").get<double>()
                 : 0.3 * r_min;
  if (in.contains("limits")) {
    const Json& l = in.at("limits");
    sys.limits.max_overlap_fraction =
        l.value("max_overlap_fraction", sys.limits.max_overlap_fraction);
    sys.limits.max_step_fraction = l.value("max_step_fraction", sys.limits.max_step_fraction);
    sys.limits.max_drag_step = l.value("max_drag_step", sys.limits.max_drag_step);
  }

  scene.resolved["time"]["dt"] = sys.dt;
  scene.resolved["time"].erase("dt_rayleigh_fraction");
  scene.resolved["time"].erase("duration");
  scene.resolved["time"]["steps"] = scene.run.steps;
  scene.resolved["time"]["sample_every"] = scene.run.sample_every;
  scene.resolved["neighbor"]["skin"] = sys.skin;
  sys.initialise();
  return scene;
}

}  // namespace

Scene load_scene(const Json& in, const std::string& source) {
  const auto errors = scene_schema().validate(in);
  if (!errors.empty()) throw InputError(tetragel::json::format_errors(source, errors));
  return build_scene(in, source);
}

Scene load_scene_file(const std::string& path) {
  tetragel::json::Document doc;
  try {
    doc = tetragel::json::load_document(path);
  } catch (const std::runtime_error& e) {
    throw InputError(e.what());
  }
  const auto errors = scene_schema().validate(doc.value);
  if (!errors.empty()) throw InputError(tetragel::json::format_errors(doc, errors));
  return build_scene(doc.value, path);
}

}  // namespace tetragel
