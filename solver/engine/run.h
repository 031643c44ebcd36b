#pragma once
#include <cstdint>
#include <functional>

#include "solver/engine/system.h"

namespace tetragel {

// Advances `steps` steps, calling on_sample at the start and every sample_every steps (and at
// the end). The system's health is checked at every sample: a blow-up stops the run with an error.
void run_steps(System& system, std::uint64_t steps, std::uint64_t sample_every,
               const std::function<void(const System&)>& on_sample);

}  // namespace tetragel
