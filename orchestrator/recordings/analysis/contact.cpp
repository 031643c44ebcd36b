#include "orchestrator/recordings/analysis/contact.h"

#include <algorithm>
#include <vector>

#include "orchestrator/recordings/analysis/signal.h"

namespace tetragel::recordings {

std::optional<TriggerPoint> find_trigger(std::span<const double> force_n,
                                         const ContactOptions& options) {
  if (force_n.empty()) return std::nullopt;
  const std::vector<double> average = running_average(force_n, options.window);
  const std::size_t nb = std::clamp<std::size_t>(options.baseline_samples, 1, force_n.size());
  const double baseline = median(std::vector<double>(average.begin(), average.begin() + nb));
  const double level = baseline + options.trigger_n;
  for (std::size_t i = nb; i < average.size(); ++i) {
    if (average[i] <= level) continue;
    const std::size_t end = std::min(average.size() - 1, i + options.window);
    bool consistent = end > i && average[end] > average[i];
    for (std::size_t j = i; consistent && j <= end; ++j) consistent = average[j] > level;
    if (consistent) return TriggerPoint{i, baseline};
  }
  return std::nullopt;
}

}  // namespace tetragel::recordings
