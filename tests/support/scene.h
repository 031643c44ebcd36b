#pragma once
// Builders for scene JSON (schemas/scene.schema.json), so that a test states its physics and not
// the schema's spelling. Every scene still goes through load_scene, i.e. through the schema.
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>

#include "solver/engine/system.h"
#include "solver/io/scene.h"
#include "solver/state/vec3.h"

namespace tetragel::test {

using Json = nlohmann::json;

inline Json vec(const Vec3& v) { return Json::array({v.x, v.y, v.z}); }

inline Json species(const std::string& name, double youngs, double poisson, double density) {
  return {
      {"name", name}, {"youngs_modulus", youngs}, {"poisson_ratio", poisson}, {"density", density}};
}

struct ContactSpec {
  double restitution = 1.0;
  double friction = 0.0;
  double rolling_friction = 0.0;
  double rolling_damping = 0.0;
};

inline Json contact_fields(const ContactSpec& c) {
  return {{"restitution", c.restitution},
          {"friction", c.friction},
          {"rolling_friction", c.rolling_friction},
          {"rolling_damping", c.rolling_damping}};
}

inline Json pair(const std::string& a, const std::string& b, const ContactSpec& c) {
  Json j = contact_fields(c);
  j["species"] = Json::array({a, b});
  return j;
}

inline Json wall_pair(const std::string& s, const ContactSpec& c) {
  Json j = contact_fields(c);
  j["species"] = s;
  return j;
}

inline Json wall(const std::string& name, const Vec3& point, const Vec3& normal,
                 const Vec3& velocity = {}) {
  return {
      {"name", name}, {"point", vec(point)}, {"normal", vec(normal)}, {"velocity", vec(velocity)}};
}

inline Json sphere(const std::string& s, double radius, const Vec3& position,
                   const Vec3& velocity = {}, const Vec3& angular_velocity = {}) {
  return {{"species", s},
          {"radius", radius},
          {"position", vec(position)},
          {"velocity", vec(velocity)},
          {"angular_velocity", vec(angular_velocity)}};
}

// A scene skeleton: one time block, the species, models, and empty particle lists to append to.
inline Json scene(const Json& species_list, const Json& models, double dt, std::uint64_t steps) {
  return {{"time", {{"dt", dt}, {"steps", steps}}},
          {"species", species_list},
          {"models", models},
          {"pairs", Json::array()},
          {"spheres", Json::array()}};
}

inline System build_system(const Json& scene_json) {
  return load_scene(scene_json, "test scene").system;
}

// Row of the k-th entry of the scene's "spheres" list: the solver sorts particle rows in space,
// so row k is in general another sphere.
inline std::size_t free_row(const System& sys, std::size_t k) {
  return sys.free_row_of_input.at(k);
}

}  // namespace tetragel::test
