#include "orchestrator/recordings/analysis/analysis.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <tuple>

#include "orchestrator/recordings/analysis/signal.h"

namespace tetragel::recordings {
namespace {

// Travel coordinates grow with compression whatever the recording's displacement column is.
std::vector<double> travel_of(const Recording& r) {
  std::vector<double> s = r.samples.displacement_mm;
  if (r.metadata.displacement == DisplacementKind::kHeight) {
    for (double& v : s) v = -v;
  }
  return s;
}

template <typename Get>
Stats stats_of(const std::vector<RecordingAnalysis>& all, const std::vector<std::size_t>& members,
               Get get) {
  std::vector<double> values;
  for (std::size_t i : members) {
    if (const std::optional<double> v = get(all[i])) values.push_back(*v);
  }
  return describe(values);
}

}  // namespace

RecordingAnalysis analyse_recording(const Recording& recording, const AnalysisOptions& options) {
  RecordingAnalysis a;
  a.file = recording.file_name;
  a.metadata = recording.metadata;
  const RecordingMetadata& m = recording.metadata;
  const Samples& samples = recording.samples;

  // Smoothing the travel removes the 1 um quantisation steps at slow rates; during the test
  // the probe moves at constant speed, where a centred average is unbiased.
  const std::vector<double> raw_travel = travel_of(recording);
  const std::vector<double> travel = running_average(raw_travel, options.contact.window);
  a.trigger = find_trigger(samples.force_n, options.contact);
  if (!a.trigger) {
    a.failure = "the force never rises consistently above the trigger (" +
                std::to_string(options.contact.trigger_n) + " N over the baseline)";
    return a;
  }
  std::vector<double> force = samples.force_n;
  for (double& f : force) f -= a.trigger->baseline_n;

  // The loading branch ends where the probe first reaches its deepest position (the hold of a
  // relaxation test, the turning point of a cycle, the end of a monotonic test), judged on the
  // raw travel: a running average would reach it up to half a window early.
  const double deepest = *std::max_element(raw_travel.begin(), raw_travel.end());
  a.loading_end_index = 0;
  while (a.loading_end_index + 1 < raw_travel.size() &&
         raw_travel[a.loading_end_index] < deepest - options.relaxation.hold_tolerance_mm) {
    ++a.loading_end_index;
  }
  if (a.trigger->index >= a.loading_end_index) {
    a.failure = "contact only at the end of the loading branch";
    return a;
  }
  const std::span<const double> loading_travel(travel.data(), a.loading_end_index + 1);
  const std::span<const double> loading_force(force.data(), a.loading_end_index + 1);

  // Height recordings measure the diameter directly: the height at contact is the diameter.
  std::function<double(double)> diameter_at;
  if (m.displacement == DisplacementKind::kHeight) {
    diameter_at = [](double onset) { return -onset; };
    a.diameter_source = DiameterSource::kContact;
  } else if (m.start_height_mm) {
    const double start = *m.start_height_mm;
    diameter_at = [start](double onset) { return start - onset; };
    a.diameter_source = DiameterSource::kContact;
  } else {
    const double measured = m.measured_diameter_mm.value_or(0.0);
    diameter_at = [measured](double) { return measured; };
    a.diameter_source = DiameterSource::kMeasured;
  }

  HertzOptions hertz = options.hertz;
  hertz.free_onset = options.contact_method == ContactMethod::kHertzOnset;
  a.hertz = fit_hertz(loading_travel, loading_force, a.trigger->index, diameter_at, hertz);
  if (a.hertz) {
    a.contact_travel_mm = a.hertz->onset_travel_mm;
    for (double& f : force) f -= a.hertz->baseline_offset_n;
  } else if (options.contact_method == ContactMethod::kTrigger) {
    a.contact_travel_mm = travel[a.trigger->index];
  } else {
    a.failure = "the loading branch is too short for the Hertz fit (needs " +
                std::to_string(options.hertz.min_window_strain) + " strain past the contact)";
    return a;
  }
  a.diameter_mm = diameter_at(a.contact_travel_mm);
  if (!(a.diameter_mm > 0.0)) {
    a.failure = "the contact point gives a non-positive diameter (check start_height_mm)";
    return a;
  }
  // The time of the contact, interpolated between the samples around it.
  std::size_t after = 0;
  while (after < loading_travel.size() && loading_travel[after] < a.contact_travel_mm) ++after;
  if (after == 0 || after >= loading_travel.size()) {
    a.contact_time_s = samples.time_s[std::min(after, loading_travel.size() - 1)];
  } else {
    const double w = (a.contact_travel_mm - loading_travel[after - 1]) /
                     (loading_travel[after] - loading_travel[after - 1]);
    a.contact_time_s =
        samples.time_s[after - 1] + w * (samples.time_s[after] - samples.time_s[after - 1]);
  }

  const std::optional<double> nu =
      options.poisson_ratio ? options.poisson_ratio : m.apparent_poisson_ratio;
  if (a.hertz && nu) a.youngs_modulus_pa = youngs_modulus(a.hertz->reduced_modulus_pa, *nu);

  std::vector<double> strain(loading_travel.size());
  for (std::size_t i = 0; i < strain.size(); ++i) {
    strain[i] = (loading_travel[i] - a.contact_travel_mm) / a.diameter_mm;
  }
  // The deepest raw travel: the smoothed one flattens the peak of a cycle.
  a.max_strain = (deepest - a.contact_travel_mm) / a.diameter_mm;
  a.loading_curve = resample_to_grid(strain, loading_force, options.grid);
  a.exponential = fit_exponential(options.grid, a.loading_curve, options.exponential_window);

  if (m.protocol.kind == ProtocolKind::kRelaxation) {
    a.relaxation = analyse_relaxation(samples.time_s, raw_travel, force, options.relaxation);
    if (!a.relaxation) a.failure = "no hold found in a relaxation recording";
  } else if (m.protocol.kind == ProtocolKind::kCyclic) {
    a.cyclic = analyse_cycle(raw_travel, force, a.contact_travel_mm, a.diameter_mm, options.cyclic);
    if (!a.cyclic) a.failure = "no unloading branch found in a cyclic recording";
  }
  return a;
}

void summarise_group(RateGroup& g, const std::vector<RecordingAnalysis>& all,
                     const AnalysisOptions& options) {
  using A = RecordingAnalysis;
  using Opt = std::optional<double>;
  g.diameter_mm = stats_of(all, g.members, [](const A& a) -> Opt { return a.diameter_mm; });
  g.reduced_modulus_pa = stats_of(all, g.members, [](const A& a) -> Opt {
    return a.hertz ? Opt(a.hertz->reduced_modulus_pa) : std::nullopt;
  });
  g.youngs_modulus_pa =
      stats_of(all, g.members, [](const A& a) -> Opt { return a.youngs_modulus_pa; });
  g.hertz_window_strain = stats_of(all, g.members, [](const A& a) -> Opt {
    return a.hertz ? Opt(a.hertz->window_end_strain) : std::nullopt;
  });
  g.replicate_a_n = stats_of(all, g.members, [](const A& a) -> Opt {
    return a.exponential ? Opt(a.exponential->a_n) : std::nullopt;
  });
  g.replicate_b = stats_of(all, g.members, [](const A& a) -> Opt {
    return a.exponential ? Opt(a.exponential->b) : std::nullopt;
  });
  g.max_strain = stats_of(all, g.members, [](const A& a) -> Opt { return a.max_strain; });

  std::vector<std::vector<std::optional<double>>> curves;
  for (std::size_t i : g.members) curves.push_back(all[i].loading_curve);
  g.envelope = replicate_statistics(curves);
  std::vector<std::optional<double>> mean(g.envelope.size());
  for (std::size_t p = 0; p < g.envelope.size(); ++p) {
    if (!g.members.empty() && g.envelope[p].n == g.members.size()) mean[p] = g.envelope[p].mean;
  }
  g.mean_curve_fit = fit_exponential(options.grid, mean, options.exponential_window);

  g.t50_s = stats_of(all, g.members, [](const A& a) -> Opt {
    return a.relaxation ? a.relaxation->t50_s : std::nullopt;
  });
  g.t80_s = stats_of(all, g.members, [](const A& a) -> Opt {
    return a.relaxation ? a.relaxation->t80_s : std::nullopt;
  });
  g.final_ratio = stats_of(all, g.members, [](const A& a) -> Opt {
    return a.relaxation ? Opt(a.relaxation->final_ratio) : std::nullopt;
  });
  g.stretched_tau_s = stats_of(all, g.members, [](const A& a) -> Opt {
    return a.relaxation && a.relaxation->stretched ? Opt(a.relaxation->stretched->tau_s)
                                                   : std::nullopt;
  });
  g.stretched_beta = stats_of(all, g.members, [](const A& a) -> Opt {
    return a.relaxation && a.relaxation->stretched ? Opt(a.relaxation->stretched->beta)
                                                   : std::nullopt;
  });
  g.hysteresis_mj = stats_of(all, g.members, [](const A& a) -> Opt {
    return a.cyclic ? Opt(a.cyclic->hysteresis_mj) : std::nullopt;
  });
  g.loss_ratio = stats_of(all, g.members, [](const A& a) -> Opt {
    return a.cyclic ? Opt(a.cyclic->loss_ratio) : std::nullopt;
  });
  g.residual_strain = stats_of(all, g.members, [](const A& a) -> Opt {
    return a.cyclic ? a.cyclic->residual_strain : std::nullopt;
  });
}

SetAnalysis analyse_set(const RecordingSet& set, const AnalysisOptions& options) {
  SetAnalysis out;
  out.name = set.name;
  out.synthetic = set.synthetic;
  out.options = options;
  std::map<std::tuple<ProtocolKind, double>, std::size_t> index;
  for (const Recording& r : set.recordings) {
    const std::size_t i = out.recordings.size();
    out.recordings.push_back(analyse_recording(r, options));
    const auto key = std::tuple{r.metadata.protocol.kind, r.metadata.rate_mm_s};
    auto [it, inserted] = index.emplace(key, out.groups.size());
    if (inserted) {
      RateGroup g;
      g.protocol = r.metadata.protocol.kind;
      g.rate_mm_s = r.metadata.rate_mm_s;
      out.groups.push_back(g);
    }
    RateGroup& g = out.groups[it->second];
    if (out.recordings.back().failure) {
      ++g.failed;
    } else {
      g.members.push_back(i);
    }
  }
  std::sort(out.groups.begin(), out.groups.end(), [](const RateGroup& a, const RateGroup& b) {
    return std::tuple{a.protocol, a.rate_mm_s} < std::tuple{b.protocol, b.rate_mm_s};
  });

  for (RateGroup& g : out.groups) summarise_group(g, out.recordings, options);
  return out;
}

std::optional<Stats> envelope_at(const RateGroup& group, const StrainGrid& grid, double strain) {
  const auto i = grid.index_of(strain);
  if (!i || *i >= group.envelope.size()) return std::nullopt;
  return group.envelope[*i];
}

}  // namespace tetragel::recordings
