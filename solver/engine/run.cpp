#include "solver/engine/run.h"

namespace tetragel {

void run_steps(System& system, std::uint64_t steps, std::uint64_t sample_every,
               const std::function<void(const System&)>& on_sample) {
  system.check_health();
  if (on_sample) on_sample(system);
  for (std::uint64_t s = 1; s <= steps; ++s) {
    system.step();
    if (s % sample_every == 0 || s == steps) {
      system.check_health();
      if (on_sample) on_sample(system);
    }
  }
}

}  // namespace tetragel
