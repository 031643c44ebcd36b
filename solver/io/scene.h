#pragma once
// Reading a scene (schemas/scene.schema.json) into a System. Every error names the source and
// the JSON pointer of the offending value, and the rule it breaks.
#include <cstdint>
#include <stdexcept>
#include <string>

#include <nlohmann/json.hpp>

#include "solver/engine/system.h"

namespace tetragel {

class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct RunLength {
  std::uint64_t steps = 0;
  std::uint64_t sample_every = 100;
};

struct Scene {
  System system;
  RunLength run;
  nlohmann::json resolved;  // the scene with every default filled in (recorded in results)
};

// Validates against the scene schema, then checks cross-references (species names, pairs).
// `source` names the input in error messages (a file path).
Scene load_scene(const nlohmann::json& scene, const std::string& source);
Scene load_scene_file(const std::string& path);

}  // namespace tetragel
