// tetragel-solver: runs one realisation per process.
//   a scene (schemas/scene.schema.json):
//     tetragel-solver run --config SCENE.json --out RESULT.h5
//   a bead (schemas/run.schema.json), its protocol at F x the step when F is given:
//     tetragel-solver run --config RUN.json --seed N --out RESULT.h5 [--time-step-factor F]
//   a packing only:
//     tetragel-solver pack --preset paper --seed N --out PACK.h5
// Exit codes: 0 success, 2 invalid input, 3 the simulation became unstable (in a bead run: in its
// protocol), 4 a bead run became unstable while its packing was prepared, 1 anything else.
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>

#include "solver/engine/run.h"
#include "solver/io/result_file.h"
#include "solver/io/scene.h"
#include "solver/json/parse.h"
#include "solver/protocol/bead_run.h"
#include "solver/version.h"

namespace {

constexpr int kExitInvalidInput = 2;
constexpr int kExitUnstable = 3;
constexpr int kExitPreparationUnstable = 4;

class UnstableRun : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Progress on a terminal every couple of seconds: step, simulated time, speed, ETA.
class Progress {
 public:
  Progress(std::uint64_t total, bool enabled) : total_(total), enabled_(enabled) {}
  void update(std::uint64_t step, double sim_time) {
    if (!enabled_) return;
    const auto now = std::chrono::steady_clock::now();
    const double since = std::chrono::duration<double>(now - last_).count();
    if (since < 2.0 && step < total_) return;
    last_ = now;
    const double elapsed = std::chrono::duration<double>(now - start_).count();
    const double rate = elapsed > 0 ? static_cast<double>(step) / elapsed : 0.0;
    const double eta = rate > 0 ? static_cast<double>(total_ - step) / rate : 0.0;
    std::fprintf(stderr, "\rstep %llu/%llu  t = %.4g s  %.0f steps/s  ETA %.0f s   ",
                 static_cast<unsigned long long>(step), static_cast<unsigned long long>(total_),
                 sim_time, rate, eta);
    if (step >= total_) std::fprintf(stderr, "\n");
  }

 private:
  std::uint64_t total_;
  bool enabled_;
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
  std::chrono::steady_clock::time_point last_ = start_;
};

int run_scene(const std::string& config, const std::string& out, bool progress) {
  tetragel::Scene scene = tetragel::load_scene_file(config);
  tetragel::System& sys = scene.system;
  spdlog::info("scene {}: {} spheres ({} free, {} tetrapods), {} walls, dt = {:.4g} s, {} steps",
               config, sys.spheres.size(), sys.n_free, sys.tetrapods.size(), sys.walls.size(),
               sys.dt, scene.run.steps);
  tetragel::TimeSeries series;
  Progress bar(scene.run.steps, progress);
  const auto start = std::chrono::steady_clock::now();
  try {
    tetragel::run_steps(sys, scene.run.steps, scene.run.sample_every,
                        [&](const tetragel::System& s) {
                          series.sample(s);
                          bar.update(s.step_count, s.time);
                        });
  } catch (const std::runtime_error& e) {
    throw UnstableRun(e.what());
  }
  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  tetragel::write_scene_result(out, sys, series, scene.resolved);
  spdlog::info("wrote {} ({} samples); {:.3g} s wall, {:.3g} sphere-steps/s", out, series.size(),
               wall,
               wall > 0 ? static_cast<double>(sys.spheres.size() * scene.run.steps) / wall : 0.0);
  return 0;
}

int run_bead(const nlohmann::json& config, const std::string& source, std::uint64_t seed,
             double time_step_factor, const std::string& out, bool progress) {
  tetragel::bead_run::RunSpec spec = tetragel::bead_run::parse_run(config, source);
  spec.protocol_time_step_factor = time_step_factor;
  if (time_step_factor != 1.0)
    spdlog::info("the protocol's time step x {} (--time-step-factor)", time_step_factor);
  spdlog::info("bead run {}: preset {} lambda {}, {} at {} mm/s, seed {}", source, spec.preset,
               spec.lambda, spec.resolved["protocol"]["kind"].get<std::string>(),
               spec.protocol.rate * 1e3, seed);
  const auto start = std::chrono::steady_clock::now();
  auto last = start;
  auto report = [&](const std::string& stage, double fraction) {
    if (!progress) return;
    const auto now = std::chrono::steady_clock::now();
    if (std::chrono::duration<double>(now - last).count() < 2.0) return;
    last = now;
    const double elapsed = std::chrono::duration<double>(now - start).count();
    std::fprintf(stderr, "\r%-13s %5.1f %%  elapsed %.0f s   ", stage.c_str(), 100.0 * fraction,
                 elapsed);
  };
  try {
    tetragel::bead_run::run(spec, seed, out, report);
  } catch (const tetragel::InputError&) {
    throw;
  } catch (const tetragel::bead_run::PreparationUnstable&) {
    throw;
  } catch (const std::runtime_error& e) {
    throw UnstableRun(e.what());
  }
  if (progress) std::fprintf(stderr, "\n");
  spdlog::info("wrote {} in {:.1f} s", out,
               std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  return 0;
}

int pack(const std::string& preset, double lambda, double ratio, std::uint64_t seed,
         const std::string& out) {
  nlohmann::json cfg = {{"preset", preset},
                        {"protocol", {{"kind", "monotonic"}, {"rate_mm_s", 3.0}}}};
  if (preset != "paper") cfg["lambda"] = lambda;
  if (preset == "small") cfg["diameter_ratio"] = ratio;
  const tetragel::bead_run::RunSpec spec = tetragel::bead_run::parse_run(cfg, "pack options");
  const auto recipe = tetragel::bead_run::recipe_for(spec);
  const auto packing = tetragel::bead::generate_packing(recipe, seed);
  tetragel::bead_run::write_packing(out, packing, {{"preset", preset}, {"lambda", spec.lambda}});
  const auto& s = packing.stats;
  std::printf(
      "packing %s seed %llu: N1 = %zu tetrapods (%zu surface), N2 = %zu water, w = %.3f wt.%%, "
      "solid fraction %.3f (of d = %.3f mm), lattice gap %.3f\n",
      recipe.label.c_str(), static_cast<unsigned long long>(seed), s.n_tetrapods,
      s.n_surface_tetrapods, s.n_water, 100.0 * s.alginate_mass_fraction, s.solid_volume_fraction,
      1e3 * s.bead_diameter, s.lattice_gap);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"tetragel-solver: one DEM realisation of spheres and rigid tetrapods per process"};
  app.set_version_flag("--version",
                       std::string(tetragel::kSolverVersion) + " (" + tetragel::kSolverBuild + ")");
  app.require_subcommand(1);
  std::string log_level = "info";
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error or off")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "off"}));

  CLI::App* run = app.add_subcommand(
      "run",
      "Run a scene (schemas/scene.schema.json) or a bead realisation (schemas/run.schema.json)");
  std::string config, out;
  bool quiet = false;
  std::uint64_t seed = 1;
  run->add_option("--config", config, "scene JSON or RUN.json (a bead: it has \"preset\")")
      ->required()
      ->check(CLI::ExistingFile);
  run->add_option("--seed", seed, "packing seed of a bead realisation")->capture_default_str();
  run->add_option("--out", out, "result HDF5 file (written atomically)")->required();
  run->add_flag("--quiet", quiet, "no progress line");
  double time_step_factor = 1.0;
  run->add_option("--time-step-factor", time_step_factor,
                  "a bead run only: the protocol's time step x this (the packing and its "
                  "preparation keep theirs, so a seed gives the same prepared bead); the "
                  "orchestrator's retry of a run that went unstable")
      ->check(CLI::Range(1e-3, 1.0))
      ->capture_default_str();

  CLI::App* pk =
      app.add_subcommand("pack", "Generate a bead packing (SPEC 2.3 steps 1-4) into HDF5");
  std::string preset = "paper";
  double lambda = 2.0, ratio = 0.5;
  pk->add_option("--preset", preset, "paper, coarse or small")
      ->check(CLI::IsMember({"paper", "coarse", "small"}))
      ->capture_default_str();
  pk->add_option("--lambda", lambda, "resolution of coarse/small presets")->capture_default_str();
  pk->add_option("--diameter-ratio", ratio, "small preset: bead diameter / 2.22 mm")
      ->capture_default_str();
  pk->add_option("--seed", seed, "packing seed")->capture_default_str();
  pk->add_option("--out", out, "packing HDF5 file")->required();

  CLI11_PARSE(app, argc, argv);
  auto logger = spdlog::stderr_color_mt("tetragel-solver");
  spdlog::set_default_logger(logger);
  spdlog::set_level(spdlog::level::from_str(log_level));

  try {
    if (pk->parsed()) return pack(preset, lambda, ratio, seed, out);
    if (run->parsed()) {
      tetragel::json::Document doc;
      try {
        doc = tetragel::json::load_document(config);
      } catch (const std::runtime_error& e) {
        throw tetragel::InputError(e.what());
      }
      const bool progress = !quiet && ::isatty(STDERR_FILENO);
      if (doc.value.is_object() && doc.value.contains("preset"))
        return run_bead(doc.value, config, seed, time_step_factor, out, progress);
      if (time_step_factor != 1.0)
        throw tetragel::InputError(config +
                                   ": --time-step-factor applies to bead runs only (a scene "
                                   "sets its own time step in /time)");
      return run_scene(config, out, progress);
    }
  } catch (const tetragel::InputError& e) {
    spdlog::error("invalid input: {}", e.what());
    return kExitInvalidInput;
  } catch (const UnstableRun& e) {
    spdlog::error("{}", e.what());
    return kExitUnstable;
  } catch (const tetragel::bead_run::PreparationUnstable& e) {
    spdlog::error("{}", e.what());
    return kExitPreparationUnstable;
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
  return 0;
}
