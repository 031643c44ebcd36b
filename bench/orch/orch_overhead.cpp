// tetragel-orch-bench: what the orchestrator costs next to the physics (issue 4, "Overhead").
//
//   part 1  N tiny scene jobs (two spheres, a few steps) through the whole path: submit ->
//           claim -> solver process -> result check (HDF5 read, SHA-256) -> done, with W
//           processes at a time. Baseline: the same N solver processes started by a bare
//           fork/exec/wait loop with the same parallelism. Reported: jobs/s, the orchestrator's
//           own CPU time per job, and its wall time per job beyond the baseline.
//   part 2  a store of M bead jobs with synthetic results (101-point curves, Table-4 scalars),
//           and the latency of `tetragel status`, `status --campaign`, `query envelope --rate`,
//           `query table4` as the processes a user runs (median of R runs).
//
//   tetragel-orch-bench [--jobs 2000] [--workers 2] [--store-jobs 10000] [--repeat 15]
//                       [--dir /tmp/tetragel-orch-bench] [--keep]
#include <fcntl.h>
#include <spdlog/sinks/basic_file_sink.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>

#include "orchestrator/exec/local_pool.h"
#include "orchestrator/exec/runner.h"
#include "orchestrator/stats/aggregate.h"
#include "orchestrator/store/jobs.h"
#include "orchestrator/store/migrations.h"
#include "solver/json/parse.h"
#include "solver/json/sha256.h"
#include "solver/version.h"

namespace {

namespace fs = std::filesystem;
using namespace tetragel;
using Clock = std::chrono::steady_clock;
using Json = nlohmann::json;

double seconds_since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

pid_t start(const std::vector<std::string>& argv) {
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  // vfork, as the orchestrator starts its solvers: the baseline must not pay for a page-table
  // copy the orchestrator does not pay for either.
  const pid_t pid = ::vfork();
  if (pid == 0) {
    const int null = ::open("/dev/null", O_WRONLY);
    ::dup2(null, 1);
    ::dup2(null, 2);
    ::execv(args[0], args.data());
    ::_exit(127);
  }
  return pid;
}

int wait_for(pid_t pid) {
  int status = 0;
  ::waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

std::vector<Json> scenes(int n) {
  Json scene = json::parse_file(std::string(TETRAGEL_SOURCE_DIR) + "/tests/peer/cases/case_B.json");
  scene["time"]["steps"] = 40;
  std::vector<Json> out;
  for (int i = 0; i < n; ++i) {
    scene["description"] = "bench job " + std::to_string(i);
    out.push_back(scene);
  }
  return out;
}

// The same solver processes with nothing around them: `workers` at a time, no store, no checks.
double baseline(const fs::path& solver, const fs::path& dir, const std::vector<Json>& jobs,
                std::size_t workers) {
  fs::create_directories(dir);
  std::vector<std::vector<std::string>> argvs;
  for (std::size_t i = 0; i < jobs.size(); ++i) {
    const fs::path config = dir / (std::to_string(i) + ".json");
    std::ofstream(config) << jobs[i].dump();
    argvs.push_back({solver.string(), "run", "--config", config.string(), "--out",
                     (dir / (std::to_string(i) + ".h5")).string(), "--quiet"});
  }
  const auto t0 = Clock::now();
  std::size_t next = 0, running = 0;
  while (next < argvs.size() || running > 0) {
    while (running < workers && next < argvs.size()) {
      start(argvs[next++]);
      ++running;
    }
    int status = 0;
    if (::waitpid(-1, &status, 0) > 0) --running;
  }
  return seconds_since(t0);
}

void part1(const fs::path& dir, const fs::path& solver, int n, std::size_t workers, Json& report) {
  std::printf("part 1: %d scene jobs (2 spheres, 40 steps), %zu at a time\n", n, workers);
  const std::vector<Json> jobs = scenes(n);
  const double base_before = baseline(solver, dir / "baseline1", jobs, workers);

  const fs::path db_path = dir / "part1.db";
  store::Database db = store::open_results_database(db_path);
  store::JobStore store(db);
  std::vector<store::NewJob> new_jobs;
  for (const Json& j : jobs) new_jobs.push_back(store::scene_job(j, kSolverVersion));
  store::CampaignRecord c;
  c.name = "bench";
  c.kind = "scenes";
  c.definition = {{"jobs", n}};
  c.definition_sha256 = json::sha256_hex(c.definition.dump());
  auto t0 = Clock::now();
  store.submit(c, new_jobs);
  const double submit_s = seconds_since(t0);

  exec::LocalPool pool(workers);
  exec::RunOptions options;
  options.solver = solver;
  options.results_root = dir;
  options.handle_signals = false;
  // A log file flushed on every line, as `tetragel run` writes it: part of what a run costs.
  auto sink = std::make_shared<spdlog::sinks::basic_file_sink_mt>((dir / "bench.log").string());
  spdlog::logger log("bench", sink);
  log.flush_on(spdlog::level::info);
  t0 = Clock::now();
  const exec::RunSummary s = exec::run_campaign(db, "bench", pool, options, log);
  const double run_s = seconds_since(t0);
  const double base_after = baseline(solver, dir / "baseline2", jobs, workers);
  const double base = 0.5 * (base_before + base_after);
  if (s.succeeded != static_cast<std::size_t>(n)) {
    std::printf("  ERROR: only %zu of %d jobs succeeded\n", s.succeeded, n);
  }
  const double cpu_ms = 1e3 * s.orchestrator_cpu_seconds / n;
  const double wall_ms = 1e3 * (run_s - base) / n;
  std::printf("  submit               %8.3f s  (%.3f ms per job)\n", submit_s, 1e3 * submit_s / n);
  std::printf("  run                  %8.3f s  = %.1f jobs/s  (%zu done)\n", run_s, n / run_s,
              s.succeeded);
  std::printf("  baseline (bare fork/exec/wait of the same solvers) %.3f s and %.3f s\n",
              base_before, base_after);
  std::printf(
      "  solver processes     %8.3f s wall summed, %.3f s CPU summed (%.2f ms / %.2f ms "
      "per job)\n",
      s.solver_wall_seconds, s.solver_cpu_seconds, 1e3 * s.solver_wall_seconds / n,
      1e3 * s.solver_cpu_seconds / n);
  std::printf(
      "  orchestrator CPU     %8.3f ms per job (this process: claims, spawn, HDF5 check, "
      "SHA-256, records, log)\n",
      cpu_ms);
  std::printf(
      "  orchestrator wall    %8.3f ms per job beyond the baseline ((run - baseline) / "
      "jobs)\n",
      wall_ms);
  report["part1"] = {{"jobs", n},
                     {"workers", workers},
                     {"submit_s", submit_s},
                     {"run_s", run_s},
                     {"jobs_per_s", n / run_s},
                     {"baseline_s", {base_before, base_after}},
                     {"solver_wall_ms_per_job", 1e3 * s.solver_wall_seconds / n},
                     {"solver_cpu_ms_per_job", 1e3 * s.solver_cpu_seconds / n},
                     {"orchestrator_cpu_ms_per_job", cpu_ms},
                     {"orchestrator_wall_ms_per_job_beyond_baseline", wall_ms},
                     {"succeeded", s.succeeded}};
}

void part2(const fs::path& dir, const fs::path& tetragel, int m, int repeat, Json& report) {
  constexpr int kRates = 5;
  std::printf("\npart 2: a store of %d bead jobs (%d rates, synthetic results)\n", m, kRates);
  const fs::path db_path = dir / "part2.db";
  store::Database db = store::open_results_database(db_path);
  store::JobStore store(db);
  const double rates[kRates] = {0.1, 0.3, 0.5, 1.0, 3.0};
  std::vector<store::NewJob> jobs;
  for (int i = 0; i < m; ++i) {
    store::NewJob j;
    j.kind = store::JobKind::kBead;
    const double rate = rates[i % kRates];
    j.seed = static_cast<std::uint64_t>(i / kRates + 1);
    j.config = {{"preset", "paper"}, {"protocol", {{"kind", "monotonic"}, {"rate_mm_s", rate}}}};
    j.rate_mm_s = rate;
    j.protocol = "monotonic";
    j.param_set_id = json::sha256_hex("bench parameters");
    j.solver_version = kSolverVersion;
    j.job_id = json::sha256_hex(j.config.dump() + std::to_string(*j.seed));
    jobs.push_back(std::move(j));
  }
  store::CampaignRecord c;
  c.name = "big";
  c.kind = "rate_sweep";
  c.definition = {{"jobs", m}};
  c.definition_sha256 = json::sha256_hex(c.definition.dump());
  auto t0 = Clock::now();
  store.submit(c, jobs);
  const double submit_s = seconds_since(t0);

  const fs::path file = dir / "result.h5";
  std::ofstream(file) << "synthetic";
  const std::int64_t id = store.find_campaign("big")->id;
  t0 = Clock::now();
  std::size_t recorded = 0;
  for (;;) {
    const auto claims = store.claim(id, store::current_owner(), 500);
    if (claims.empty()) break;
    for (const store::Claim& claim : claims) {
      store::ResultRecord r;
      r.path = file;
      r.sha256 = json::sha256_hex(claim.job_id);
      r.bytes = 9;
      r.solver_version = kSolverVersion;
      const double scale = 1.0 + 0.01 * static_cast<double>(recorded % 37);
      for (int k = 0; k <= 100; ++k) {
        const double e = 0.005 * k;
        r.curve_strain.push_back(e);
        r.curve_force.push_back(scale * 0.023 * std::exp(6.551 * e));
      }
      for (const char* name : {"n_tetrapods", "n_water", "alginate_mass_fraction", "force_at_0.2",
                               "force_at_0.4", "force_at_0.5", "tar30", "poisson_apparent_7_5",
                               "reduced_modulus_apparent_pa", "initial_height_m"}) {
        r.scalars.emplace_back(name, scale);
      }
      store.record_success(claim, r);
      ++recorded;
    }
  }
  const double fill_s = seconds_since(t0);
  t0 = Clock::now();
  stats::aggregate_campaign(db, id);
  const double aggregate_s = seconds_since(t0);
  std::printf(
      "  submit %.3f s; record %zu results %.3f s (%.2f ms each, one transaction per "
      "job); aggregate %.3f s\n",
      submit_s, recorded, fill_s, 1e3 * fill_s / static_cast<double>(recorded), aggregate_s);
  report["part2"] = {{"jobs", m},
                     {"submit_s", submit_s},
                     {"record_s", fill_s},
                     {"aggregate_s", aggregate_s},
                     {"latency_ms", Json::object()}};

  const std::vector<std::pair<std::string, std::vector<std::string>>> commands = {
      {"tetragel status", {"status"}},
      {"tetragel status --campaign big", {"status", "--campaign", "big"}},
      {"tetragel status --campaign big --json", {"status", "--campaign", "big", "--json"}},
      {"tetragel query envelope --rate 0.5", {"query", "envelope", "--rate", "0.5"}},
      {"tetragel query table4", {"query", "table4"}},
      {"tetragel query stats --strains 0.3 --rate 0.5",
       {"query", "stats", "--strains", "0.3", "--rate", "0.5"}},
      {"tetragel --version (process start alone)", {"--version"}},
  };
  for (const auto& [label, args] : commands) {
    std::vector<std::string> argv = {tetragel.string()};
    argv.insert(argv.end(), args.begin(), args.end());
    if (args.front() != "--version") argv.insert(argv.end(), {"--db", db_path.string()});
    std::vector<double> ms;
    int code = 0;
    for (int r = 0; r < repeat; ++r) {
      const auto t = Clock::now();
      code = std::max(code, wait_for(start(argv)));
      ms.push_back(1e3 * seconds_since(t));
    }
    std::printf("  %-48s median %7.1f ms  (min %.1f, max %.1f)%s\n", label.c_str(), median(ms),
                *std::min_element(ms.begin(), ms.end()), *std::max_element(ms.begin(), ms.end()),
                code != 0 ? "  EXIT STATUS NOT 0" : "");
    report["part2"]["latency_ms"][label] = median(ms);
  }
  // The same answers in-process: what the process start does not hide.
  std::vector<double> counts_ms, envelope_ms, current_ms;
  for (int r = 0; r < repeat; ++r) {
    auto t = Clock::now();
    store.counts(id);
    counts_ms.push_back(1e3 * seconds_since(t));
    t = Clock::now();
    stats::aggregates_current(db, id);
    current_ms.push_back(1e3 * seconds_since(t));
    t = Clock::now();
    for (const auto& g : stats::stored_groups(db, id)) {
      if (g.key.rate_mm_s == 0.5) stats::stored_envelope(db, g.id);
    }
    envelope_ms.push_back(1e3 * seconds_since(t));
  }
  std::printf(
      "  in-process: state counts %.2f ms, aggregates-current check %.2f ms, envelope "
      "read %.2f ms (medians)\n",
      median(counts_ms), median(current_ms), median(envelope_ms));
  report["part2"]["in_process_ms"] = {{"counts", median(counts_ms)},
                                      {"aggregates_current", median(current_ms)},
                                      {"envelope", median(envelope_ms)}};
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"tetragel-orch-bench: the orchestrator's overhead per job and its query latency"};
  int jobs = 2000, store_jobs = 10000, repeat = 15;
  std::size_t workers = exec::LocalPool::default_slots();
  std::string dir = "/tmp/tetragel-orch-bench";
  bool keep = false, json_out = false;
  app.add_option("--jobs", jobs, "Tiny scene jobs in part 1 (0: skip)")->capture_default_str();
  app.add_option("--workers", workers, "Solver processes at once")->capture_default_str();
  app.add_option("--store-jobs", store_jobs, "Jobs in the part-2 store (0: skip)")
      ->capture_default_str();
  app.add_option("--repeat", repeat, "Runs per latency measurement")->capture_default_str();
  app.add_option("--dir", dir, "Scratch folder (emptied first)")->capture_default_str();
  app.add_flag("--keep", keep, "Keep the scratch folder");
  app.add_flag("--json", json_out, "Print the numbers as JSON at the end");
  CLI11_PARSE(app, argc, argv);

  const fs::path bin = fs::read_symlink("/proc/self/exe").parent_path();
  const fs::path solver = bin / "tetragel-solver", tetragel = bin / "tetragel";
  for (const fs::path& p : {solver, tetragel}) {
    if (!fs::exists(p)) {
      std::fprintf(stderr, "error: %s not found (build it next to this benchmark)\n", p.c_str());
      return 1;
    }
  }
  fs::remove_all(dir);
  fs::create_directories(dir);
  Json report{{"solver_version", kSolverVersion}, {"build", kSolverBuild}};
  if (jobs > 0) part1(dir, solver, jobs, workers, report);
  if (store_jobs > 0) part2(dir, tetragel, store_jobs, repeat, report);
  if (json_out) std::printf("%s\n", report.dump(2).c_str());
  if (!keep) fs::remove_all(dir);
  return 0;
}
