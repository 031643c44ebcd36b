// tetragel-solver: runs one realisation per process.
//   tetragel-solver run --config SCENE.json --out RESULT.h5
// Exit codes: 0 success, 2 invalid input, 3 the simulation became unstable, 1 anything else.
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include "solver/engine/run.h"
#include "solver/io/result_file.h"
#include "solver/io/scene.h"
#include "solver/version.h"

namespace {

constexpr int kExitInvalidInput = 2;
constexpr int kExitUnstable = 3;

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
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  tetragel::write_scene_result(out, sys, series, scene.resolved);
  spdlog::info("wrote {} ({} samples); {:.3g} s wall, {:.3g} sphere-steps/s", out, series.size(),
               wall, wall > 0 ? static_cast<double>(sys.spheres.size() * scene.run.steps) / wall : 0.0);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"tetragel-solver: one DEM realisation of spheres and rigid tetrapods per process"};
  app.set_version_flag("--version", std::string(tetragel::kSolverVersion) + " (" +
                                        tetragel::kSolverBuild + ")");
  app.require_subcommand(1);
  std::string log_level = "info";
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error or off")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "off"}));

  CLI::App* run = app.add_subcommand("run", "Run a scene and write its HDF5 result");
  std::string config, out;
  bool quiet = false;
  run->add_option("--config", config, "scene JSON (schemas/scene.schema.json)")
      ->required()
      ->check(CLI::ExistingFile);
  run->add_option("--out", out, "result HDF5 file (written atomically)")->required();
  run->add_flag("--quiet", quiet, "no progress line");

  CLI11_PARSE(app, argc, argv);
  auto logger = spdlog::stderr_color_mt("tetragel-solver");
  spdlog::set_default_logger(logger);
  spdlog::set_level(spdlog::level::from_str(log_level));

  try {
    if (run->parsed()) return run_scene(config, out, !quiet && ::isatty(STDERR_FILENO));
  } catch (const tetragel::InputError& e) {
    spdlog::error("invalid input: {}", e.what());
    return kExitInvalidInput;
  } catch (const UnstableRun& e) {
    spdlog::error("{}", e.what());
    return kExitUnstable;
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
  return 0;
}
