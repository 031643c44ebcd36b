// `tetragel run --mpi` under a real `mpirun --oversubscribe -n 3` (Open MPI): real worker ranks,
// real tetragel-solver processes (two-sphere scenes of a few steps, and tiny seeded beads), real
// SQLite and HDF5 files. Every job runs once on a worker rank; failures on a worker are
// reported and retried; a worker rank killed by SIGKILL ends the MPI job and a rerun (local pool)
// finishes everything exactly once; a campaign begun with the local pool ends under MPI; the
// same seeds give the same result files as the local pool; one rank is a usage error. The
// runner's check of a remote host's checksum is exercised with an executor that reports one.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <hdf5.h>
#include <signal.h>
#include <spdlog/sinks/basic_file_sink.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <thread>

#include "orchestrator/exec/local_pool.h"
#include "orchestrator/exec/runner.h"
#include "orchestrator/stats/result_reader.h"
#include "orchestrator/store/jobs.h"
#include "orchestrator/store/migrations.h"
#include "solver/json/parse.h"
#include "solver/json/sha256.h"
#include "solver/version.h"
#include "tests/support/process.h"

namespace tetragel {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;
using namespace std::chrono_literals;

const fs::path kBin = fs::path(TETRAGEL_BINARY_DIR) / "bin";
const fs::path kMpirun = "/usr/bin/mpirun";

using test::Exit;
using test::read_text;
using test::spawn;
using test::wait_for;

int exit_code_of(int status) {
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  return 128 + WTERMSIG(status);
}

// Waits at most `limit` for `pid`; kills it (and says so) if it takes longer, so that a hang
// fails the test instead of blocking it.
int wait_for(pid_t pid, std::chrono::seconds limit) {
  const auto until = std::chrono::steady_clock::now() + limit;
  int status = 0;
  while (::waitpid(pid, &status, WNOHANG) == 0) {
    if (std::chrono::steady_clock::now() > until) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, &status, 0);
      ADD_FAILURE() << "process " << pid << " did not end within " << limit.count() << " s";
      return -1;
    }
    std::this_thread::sleep_for(20ms);
  }
  return exit_code_of(status);
}

std::size_t occurrences(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

// ---- The contents of a result file that are physics: every dataset's values and every
// attribute, by path; JSON attributes without their timings ("wall_seconds").

void drop_timings(Json& j) {
  if (j.is_object()) {
    j.erase("wall_seconds");
    for (auto& [key, value] : j.items()) drop_timings(value);
  } else if (j.is_array()) {
    for (Json& value : j) drop_timings(value);
  }
}

std::string attribute_text(hid_t attribute) {
  const hid_t type = H5Aget_type(attribute);
  const hid_t space = H5Aget_space(attribute);
  std::string out;
  if (H5Tget_class(type) == H5T_STRING && H5Tis_variable_str(type) > 0) {
    char* value = nullptr;
    const hid_t memory = H5Tcopy(H5T_C_S1);
    H5Tset_size(memory, H5T_VARIABLE);
    if (H5Aread(attribute, memory, &value) >= 0 && value != nullptr) out = value;
    H5free_memory(value);
    H5Tclose(memory);
  } else if (H5Tget_class(type) == H5T_STRING) {
    std::string buffer(H5Tget_size(type), '\0');
    H5Aread(attribute, type, buffer.data());
    out = buffer.substr(0, buffer.find('\0'));
  } else {
    const hid_t native = H5Tget_native_type(type, H5T_DIR_ASCEND);
    const auto n = static_cast<std::size_t>(H5Sget_simple_extent_npoints(space));
    std::string buffer(n * H5Tget_size(native), '\0');
    H5Aread(attribute, native, buffer.data());
    out = "bytes:" + buffer;
    H5Tclose(native);
  }
  H5Sclose(space);
  H5Tclose(type);
  if (!out.empty() && (out.front() == '{' || out.front() == '[')) {
    Json j = Json::parse(out, nullptr, /*allow_exceptions=*/false);
    if (!j.is_discarded()) {
      drop_timings(j);
      return j.dump();
    }
  }
  return out;
}

struct Contents {
  std::map<std::string, std::string> entries;  // "path" (dataset bytes), "path@name" (attribute)
};

herr_t collect_attribute(hid_t object, const char* name, const H5A_info_t*, void* data) {
  auto& [contents, path] = *static_cast<std::pair<Contents*, std::string>*>(data);
  const hid_t attribute = H5Aopen(object, name, H5P_DEFAULT);
  contents->entries[path + "@" + name] = attribute_text(attribute);
  H5Aclose(attribute);
  return 0;
}

herr_t collect_object(hid_t root, const char* name, const H5O_info_t* info, void* data) {
  auto* contents = static_cast<Contents*>(data);
  const hid_t object = H5Oopen(root, name, H5P_DEFAULT);
  const std::string path = std::string(name) == "." ? "" : name;  // the root group is "."
  std::pair<Contents*, std::string> where{contents, path};
  H5Aiterate2(object, H5_INDEX_NAME, H5_ITER_NATIVE, nullptr, collect_attribute, &where);
  if (info->type == H5O_TYPE_DATASET) {
    const hid_t type = H5Dget_type(object);
    const hid_t native = H5Tget_native_type(type, H5T_DIR_ASCEND);
    const hid_t space = H5Dget_space(object);
    const auto n = static_cast<std::size_t>(H5Sget_simple_extent_npoints(space));
    std::string buffer(n * H5Tget_size(native), '\0');
    H5Dread(object, native, H5S_ALL, H5S_ALL, H5P_DEFAULT, buffer.data());
    contents->entries[path] = buffer;
    H5Sclose(space);
    H5Tclose(native);
    H5Tclose(type);
  }
  H5Oclose(object);
  return 0;
}

Contents physics_contents(const fs::path& path) {
  Contents contents;
  const hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  EXPECT_GE(file, 0) << path;
  if (file < 0) return contents;
  H5Ovisit(file, H5_INDEX_NAME, H5_ITER_NATIVE, collect_object, &contents);
  H5Fclose(file);
  return contents;
}

// The entries that differ (or exist in one only).
std::set<std::string> differences(const Contents& a, const Contents& b) {
  std::set<std::string> out;
  for (const auto& [key, value] : a.entries) {
    const auto it = b.entries.find(key);
    if (it == b.entries.end() || it->second != value) out.insert(key);
  }
  for (const auto& [key, value] : b.entries) {
    if (a.entries.count(key) == 0) out.insert(key);
  }
  return out;
}

class OrchestratorMpi : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(fs::exists(kBin / "tetragel-solver") && fs::exists(kBin / "tetragel"))
        << "build the tetragel and tetragel-solver targets first (" << kBin << ")";
    ASSERT_TRUE(fs::exists(kMpirun)) << "Open MPI's mpirun is missing (scripts/deps.sh)";
    dir_ = fs::temp_directory_path() /
           ("tetragel_orch_mpi_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    db_path_ = dir_ / "tetragel.db";
    scene_ = json::parse_file(std::string(TETRAGEL_SOURCE_DIR) + "/tests/peer/cases/case_B.json");
    scene_["time"]["steps"] = 40;
  }
  void TearDown() override {
    if (!HasFailure()) fs::remove_all(dir_);
  }

  // `n` scene jobs that differ only in their description; `invalid` of them (the last ones) fail
  // the solver's schema (exit status 2).
  std::vector<std::string> submit_scenes(const std::string& campaign, int n, int invalid = 0,
                                         int retries = 2) {
    store::Database db = store::open_results_database(db_path_);
    store::JobStore store(db);
    std::vector<store::NewJob> jobs;
    std::vector<std::string> ids;
    for (int i = 0; i < n; ++i) {
      Json scene = scene_;
      scene["description"] = campaign + " job " + std::to_string(i);
      if (i >= n - invalid) scene["time"]["dt"] = -1.0;
      jobs.push_back(store::scene_job(scene, kSolverVersion));
      ids.push_back(jobs.back().job_id);
    }
    store::CampaignRecord c;
    c.name = campaign;
    c.kind = "scenes";
    c.definition = {{"scenes", n}, {"invalid", invalid}};
    c.definition_sha256 = json::sha256_hex(c.definition.dump());
    c.retries = retries;
    c.on_failure = "keep_going";
    store.submit(c, jobs);
    return ids;
  }

  // mpirun as the tests need it: more ranks than cores, as root in CI, no binding, no
  // single-copy shared memory (ptrace is often not allowed in containers).
  std::vector<std::string> mpirun(int ranks, const std::vector<std::string>& tetragel_args,
                                  const std::vector<std::string>& mpirun_options = {}) {
    std::vector<std::string> argv = {kMpirun.string(),
                                     "--oversubscribe",
                                     "-n",
                                     std::to_string(ranks),
                                     "--bind-to",
                                     "none",
                                     "--mca",
                                     "btl_vader_single_copy_mechanism",
                                     "none"};
    if (::geteuid() == 0) argv.push_back("--allow-run-as-root");
    argv.insert(argv.end(), mpirun_options.begin(), mpirun_options.end());
    argv.push_back((kBin / "tetragel").string());
    argv.insert(argv.end(), tetragel_args.begin(), tetragel_args.end());
    return argv;
  }

  std::vector<std::string> run_args(const std::string& campaign,
                                    std::vector<std::string> extra = {}) {
    std::vector<std::string> args = {"run",         "--campaign",      campaign,
                                     "--db",        db_path_.string(), "--results",
                                     dir_.string(), "--quiet"};
    args.insert(args.end(), extra.begin(), extra.end());
    return args;
  }

  std::vector<std::string> local(const std::vector<std::string>& tetragel_args) {
    std::vector<std::string> argv = {(kBin / "tetragel").string()};
    argv.insert(argv.end(), tetragel_args.begin(), tetragel_args.end());
    return argv;
  }

  Exit run(const std::vector<std::string>& argv, const std::string& tag,
           std::chrono::seconds limit = 60s) {
    const fs::path out = dir_ / (tag + ".out"), err = dir_ / (tag + ".err");
    Exit e;
    e.code = wait_for(spawn(argv, out, err), limit);
    e.out = read_text(out);
    e.err = read_text(err);
    return e;
  }

  std::int64_t count(const std::string& sql) {
    store::Database db = store::open_results_database(db_path_);
    store::Statement q = db.prepare(sql);
    q.step();
    return q.column_int64(0);
  }

  fs::path script(const std::string& name, const std::string& body) {
    return test::shell_script(dir_, name, body);
  }

  // Processes whose command line mentions this test's folder (ranks and solvers left behind).
  std::vector<int> processes_of_this_test() { return test::processes_mentioning(dir_.string()); }

  // The pid of the process of MPI rank `rank` of this test's tetragel run, if it runs.
  std::optional<int> rank_process(int rank) {
    for (int pid : processes_of_this_test()) {
      const fs::path proc = fs::path("/proc") / std::to_string(pid);
      std::string cmdline = read_text(proc / "cmdline");
      if (cmdline.find("--mpi") == std::string::npos ||
          cmdline.find("mpirun") != std::string::npos) {
        continue;
      }
      std::string environ = read_text(proc / "environ");
      std::replace(environ.begin(), environ.end(), '\0', '\n');
      if (environ.find("\nOMPI_COMM_WORLD_RANK=" + std::to_string(rank) + "\n") !=
          std::string::npos) {
        return pid;
      }
    }
    return std::nullopt;
  }

  // Every done job has exactly one succeeded attempt, a results row and a file that matches it.
  void expect_done_jobs_verified(const std::string& campaign) {
    store::Database db = store::open_results_database(db_path_);
    store::Statement q = db.prepare(
        "SELECT j.job_id, r.path, r.sha256, "
        "(SELECT count(*) FROM attempts a WHERE a.job_id = j.job_id AND a.outcome = 'succeeded') "
        "FROM jobs j JOIN campaign_jobs cj ON cj.job_id = j.job_id "
        "JOIN campaigns c ON c.id = cj.campaign_id "
        "LEFT JOIN results r ON r.job_id = j.job_id WHERE c.name = ?1 AND j.state = 'done'");
    q.bind(1, campaign);
    while (q.step()) {
      const std::string id = q.column_text(0);
      EXPECT_EQ(q.column_int64(3), 1) << id << ": succeeded attempts";
      const fs::path path = q.column_text(1);
      ASSERT_TRUE(fs::exists(path)) << path;
      EXPECT_EQ(json::sha256_file_hex(path.string()), q.column_text(2)) << path;
      EXPECT_EQ(path, dir_ / campaign / (id + ".h5"));
    }
  }

  void expect_all_done_once(const std::string& campaign, const std::vector<std::string>& ids) {
    for (const std::string& id : ids) {
      store::Database db = store::open_results_database(db_path_);
      store::Statement q = db.prepare("SELECT state FROM jobs WHERE job_id = ?1");
      q.bind(1, id);
      ASSERT_TRUE(q.step()) << id;
      EXPECT_EQ(q.column_text(0), "done") << id;
    }
    expect_done_jobs_verified(campaign);
    EXPECT_EQ(count("SELECT count(*) FROM results"), static_cast<std::int64_t>(ids.size()));
    EXPECT_EQ(count("SELECT count(*) FROM attempts WHERE outcome = 'running'"), 0);
  }

  fs::path dir_, db_path_;
  Json scene_;
};

TEST_F(OrchestratorMpi, RunsEveryJobOnceOnTheWorkerRanks) {
  const auto ids = submit_scenes("c", 10);
  const Exit e = run(mpirun(3, run_args("c", {"--mpi"})), "mpi");
  ASSERT_EQ(e.code, 0) << e.out << e.err;
  expect_all_done_once("c", ids);
  EXPECT_EQ(count("SELECT count(*) FROM attempts"), 10);
  // One orchestrator (rank 0) owned every attempt; both worker ranks ran realisations.
  EXPECT_EQ(count("SELECT count(DISTINCT owner_pid) FROM attempts"), 1);
  EXPECT_EQ(count("SELECT count(*) FROM attempts WHERE pid IS NULL OR pid <= 0"), 0);
  const std::string log = read_text(dir_ / "c" / "campaign.log");
  EXPECT_EQ(occurrences(log, " done (attempt 1, "), 10u) << log;
  EXPECT_GT(occurrences(log, " s, rank 1 on "), 0u) << log;
  EXPECT_GT(occurrences(log, " s, rank 2 on "), 0u) << log;
  EXPECT_NE(log.find(": 2 slots, "), std::string::npos) << log;
  EXPECT_TRUE(processes_of_this_test().empty());

  // A rerun under MPI finds everything done and starts nothing.
  const Exit again = run(mpirun(3, run_args("c", {"--mpi", "--format", "json"})), "again");
  ASSERT_EQ(again.code, 0) << again.err;
  const Json summary = Json::parse(again.out);
  EXPECT_EQ(summary.at("started"), 0);
  EXPECT_EQ(summary.at("done"), 10);
  EXPECT_EQ(count("SELECT count(*) FROM attempts"), 10);
}

TEST_F(OrchestratorMpi, FailuresOnAWorkerAreReportedAndRetriedAsWithTheLocalPool) {
  // 4 valid scenes and 1 invalid one; every job's first attempt is killed by SIGKILL.
  const auto ids = submit_scenes("c", 5, /*invalid=*/1, /*retries=*/2);
  const fs::path flaky = script("flaky.sh",
                                "marker=\"$3.first\"\n"  // $3: the config file, one per job
                                "if [ ! -e \"$marker\" ]; then : > \"$marker\"; kill -9 $$; fi\n"
                                "exec \"" +
                                    (kBin / "tetragel-solver").string() + "\" \"$@\"");
  const Exit e = run(
      mpirun(3, run_args("c", {"--mpi", "--solver", flaky.string(), "--format", "json"})), "mpi");
  EXPECT_EQ(e.code, 1) << e.out << e.err;  // the campaign ends with a failed job
  const Json summary = Json::parse(e.out);
  EXPECT_EQ(summary.at("done"), 4);
  EXPECT_EQ(summary.at("failed"), 1);
  EXPECT_EQ(summary.at("failed_attempts"), 6);  // 5 killed + the invalid one's exit 2

  store::Database db = store::open_results_database(db_path_);
  store::JobStore store(db);
  for (const store::JobRow& job : store.jobs(store.find_campaign("c")->id)) {
    EXPECT_EQ(job.attempts, 2) << job.job_id;  // status 2 (invalid input) is not retried
    if (job.job_id == ids.back()) {
      EXPECT_EQ(job.state, store::JobState::kFailed);
      EXPECT_EQ(job.exit_status, 2);
      EXPECT_NE(job.error.find("status 2 (invalid input)"), std::string::npos) << job.error;
      EXPECT_NE(job.error.find("/time/dt"), std::string::npos) << job.error;  // the log's tail
    } else {
      EXPECT_EQ(job.state, store::JobState::kDone) << job.job_id;
    }
  }
  store::Statement killed = db.prepare(
      "SELECT count(*) FROM attempts WHERE number = 1 AND term_signal = 9 AND "
      "error LIKE '%killed by SIGKILL%'");
  ASSERT_TRUE(killed.step());
  EXPECT_EQ(killed.column_int64(0), 5);
  expect_done_jobs_verified("c");
  const std::string log = read_text(dir_ / "c" / "campaign.log");
  EXPECT_NE(log.find("failed, will retry: solver killed by SIGKILL"), std::string::npos) << log;
  EXPECT_NE(log.find("failed for good after attempt 2 (rank "), std::string::npos) << log;
}

TEST_F(OrchestratorMpi, AKilledWorkerRankEndsTheJobAndARerunFinishesEverythingOnce) {
  const auto ids = submit_scenes("c", 12);
  // Slow enough that the worker is surely in the middle of one when it is killed.
  const fs::path slow =
      script("slow.sh", "sleep 0.4\nexec \"" + (kBin / "tetragel-solver").string() + "\" \"$@\"");
  const pid_t mpi = spawn(mpirun(3, run_args("c", {"--mpi", "--solver", slow.string()})),
                          dir_ / "mpi.out", dir_ / "mpi.err");
  for (int i = 0; i < 1000 && count("SELECT count(*) FROM jobs WHERE state = 'done'") < 2; ++i) {
    std::this_thread::sleep_for(20ms);
  }
  ASSERT_GE(count("SELECT count(*) FROM jobs WHERE state = 'done'"), 2)
      << read_text(dir_ / "mpi.err");
  const std::optional<int> worker = rank_process(1);
  ASSERT_TRUE(worker.has_value()) << "no process of rank 1 found";
  ASSERT_EQ(::kill(*worker, SIGKILL), 0);
  const int code = wait_for(mpi, 30s);
  const std::string err = read_text(dir_ / "mpi.err");
  // Open MPI ends the whole job when a rank dies: mpirun fails, no rank and no solver is left.
  EXPECT_NE(code, 0) << err;
  EXPECT_NE(err.find("exited on signal 9"), std::string::npos) << err;
  std::this_thread::sleep_for(100ms);
  EXPECT_TRUE(processes_of_this_test().empty()) << "ranks or solvers outlived the MPI job";
  // Nothing was counted done without its verified file; what ran is not done.
  expect_done_jobs_verified("c");
  const std::int64_t done_before = count("SELECT count(*) FROM jobs WHERE state = 'done'");
  const std::int64_t running = count("SELECT count(*) FROM jobs WHERE state = 'running'");
  const std::int64_t released =
      count("SELECT count(*) FROM attempts WHERE outcome = 'interrupted'");
  EXPECT_LT(done_before, 12);
  EXPECT_GT(running + released, 0) << "the killed worker's job was neither left running nor "
                                      "released";
  std::cout << "after killing rank 1: mpirun exit " << code << ", " << done_before << " done, "
            << running << " left running, " << released << " released by rank 0\n";

  // The next run (here the local pool) takes the dead run's jobs back and finishes.
  const Exit resume = run(local(run_args("c", {"--workers", "2", "--format", "json"})), "resume");
  ASSERT_EQ(resume.code, 0) << resume.err;
  EXPECT_EQ(Json::parse(resume.out).at("reaped"), running);
  expect_all_done_once("c", ids);
  EXPECT_EQ(count("SELECT max(failures) FROM jobs"), 0);  // lost work is not a failure
  EXPECT_EQ(count("SELECT count(*) FROM attempts WHERE outcome IN ('lost', 'interrupted')"),
            count("SELECT count(*) FROM attempts") - 12);
}

TEST_F(OrchestratorMpi, ACampaignBegunWithTheLocalPoolIsFinishedUnderMpi) {
  const auto ids = submit_scenes("c", 8);
  const fs::path slow =
      script("slow.sh", "sleep 0.2\nexec \"" + (kBin / "tetragel-solver").string() + "\" \"$@\"");
  const pid_t pool = spawn(local(run_args("c", {"--workers", "1", "--solver", slow.string()})),
                           dir_ / "local.out", dir_ / "local.err");
  for (int i = 0; i < 1000 && count("SELECT count(*) FROM jobs WHERE state = 'done'") < 2; ++i) {
    std::this_thread::sleep_for(20ms);
  }
  ::kill(pool, SIGINT);
  EXPECT_EQ(wait_for(pool, 30s), 128 + SIGINT) << read_text(dir_ / "local.err");
  const std::int64_t done_locally = count("SELECT count(*) FROM jobs WHERE state = 'done'");
  ASSERT_GE(done_locally, 2);
  ASSERT_LT(done_locally, 8);

  const Exit e = run(mpirun(3, run_args("c", {"--mpi", "--format", "json"})), "mpi");
  ASSERT_EQ(e.code, 0) << e.out << e.err;
  EXPECT_EQ(Json::parse(e.out).at("started"), 8 - done_locally);
  expect_all_done_once("c", ids);
  EXPECT_EQ(count("SELECT count(DISTINCT owner_pid) FROM attempts WHERE outcome = 'succeeded'"), 2);
}

TEST_F(OrchestratorMpi, SigtermToMpirunStopsCleanlyAndTheLocalPoolFinishes) {
  const auto ids = submit_scenes("c", 10);
  const fs::path slow =
      script("slow.sh", "sleep 0.3\nexec \"" + (kBin / "tetragel-solver").string() + "\" \"$@\"");
  const pid_t mpi = spawn(mpirun(3, run_args("c", {"--mpi", "--solver", slow.string()})),
                          dir_ / "mpi.out", dir_ / "mpi.err");
  for (int i = 0; i < 1000 && count("SELECT count(*) FROM jobs WHERE state = 'done'") < 2; ++i) {
    std::this_thread::sleep_for(20ms);
  }
  ASSERT_GE(count("SELECT count(*) FROM jobs WHERE state = 'done'"), 2);
  // What a batch system does at the end of the allocation (scancel, time limit). Open MPI 4.1's
  // mpirun sends every rank SIGTERM about 1 s later and SIGKILL 1 s after that
  // (odls_base_sigkill_timeout); the workers leave the SIGTERM to rank 0, which stops the solvers
  // through them and puts their jobs back in the queue within that second.
  ::kill(mpi, SIGTERM);
  EXPECT_NE(wait_for(mpi, 30s), 0);
  std::this_thread::sleep_for(100ms);
  EXPECT_TRUE(processes_of_this_test().empty());
  EXPECT_EQ(count("SELECT count(*) FROM jobs WHERE state = 'running'"), 0);
  const std::int64_t interrupted =
      count("SELECT count(*) FROM attempts WHERE outcome = 'interrupted'");
  EXPECT_GT(interrupted, 0);
  EXPECT_EQ(count("SELECT max(failures) FROM jobs"), 0);
  const std::string log = read_text(dir_ / "c" / "campaign.log");
  EXPECT_NE(log.find("stopped by the orchestrator on SIGTERM; re-queued"), std::string::npos)
      << log;
  expect_done_jobs_verified("c");

  const Exit resume = run(local(run_args("c", {"--workers", "2", "--format", "json"})), "resume");
  ASSERT_EQ(resume.code, 0) << resume.err;
  EXPECT_EQ(Json::parse(resume.out).at("reaped"), 0);  // nothing was left running
  expect_all_done_once("c", ids);
  EXPECT_EQ(count("SELECT count(*) FROM attempts"), 10 + interrupted);
}

// A tiny bead (a few hundred spheres, ~0.1 s): seeds matter, unlike for the scenes.
const char* kTinyEnsemble = R"({
  "name": "tiny", "kind": "ensemble",
  "run": {"preset": "small", "lambda": 2, "diameter_ratio": 0.6,
          "precompaction": {"target_volume_fraction": 0.3},
          "equilibration": {"max_time_s": 0.0002},
          "protocol": {"kind": "monotonic", "rate_mm_s": 1000, "max_strain": 0.02}},
  "seeds": {"count": 3}
})";

TEST_F(OrchestratorMpi, SameSeedsGiveTheSameResultFilesAsTheLocalPool) {
  const fs::path campaign = dir_ / "tiny.json";
  std::ofstream(campaign) << kTinyEnsemble;
  const fs::path local_dir = dir_ / "local", mpi_dir = dir_ / "mpi";
  const Exit a = run(local({"run", campaign.string(), "--db", (local_dir / "t.db").string(),
                            "--results", local_dir.string(), "--quiet", "--workers", "2"}),
                     "local");
  ASSERT_EQ(a.code, 0) << a.err;
  const Exit b =
      run(mpirun(3, {"run", campaign.string(), "--mpi", "--db", (mpi_dir / "t.db").string(),
                     "--results", mpi_dir.string(), "--quiet"}),
          "mpi");
  ASSERT_EQ(b.code, 0) << b.out << b.err;

  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(local_dir / "tiny")) {
    if (e.path().extension() == ".h5") files.push_back(e.path());
  }
  ASSERT_EQ(files.size(), 3u);
  std::sort(files.begin(), files.end());
  std::set<std::uint64_t> seeds;
  for (const fs::path& file : files) {
    const fs::path twin = mpi_dir / "tiny" / file.filename();
    ASSERT_TRUE(fs::exists(twin)) << twin;
    seeds.insert(stats::read_result_file(twin).seed.value());
    const Contents here = physics_contents(file), there = physics_contents(twin);
    EXPECT_GT(here.entries.size(), 10u) << file;
    EXPECT_TRUE(here.entries.count("curve/force") > 0 && here.entries.count("@seed") > 0);
    const std::set<std::string> differ = differences(here, there);
    EXPECT_TRUE(differ.empty()) << file.filename() << ": " << *differ.begin();
  }
  EXPECT_EQ(seeds, (std::set<std::uint64_t>{1, 2, 3}));
  // The comparison can tell realisations apart: another seed differs in the seed, the packing
  // and the curve, and the timings it leaves out did differ between the two runs.
  const std::set<std::string> other =
      differences(physics_contents(files[0]), physics_contents(files[1]));
  EXPECT_TRUE(other.count("@seed") > 0 && other.count("@packing_stats") > 0 &&
              other.count("curve/force") > 0)
      << other.size();
  EXPECT_NE(stats::read_result_file(files[0]).preparation.at("wall_seconds"),
            stats::read_result_file(mpi_dir / "tiny" / files[0].filename())
                .preparation.at("wall_seconds"));
}

// A realisation whose protocol goes unstable on a worker rank is run again there with half the
// protocol's step (failure_policy.unstable_step_halvings): the factor travels in the task's argv.
// The case of tests/integration/orch_unstable_retry_test.cpp: unstable with the full step and
// with half of it, done with a quarter.
TEST_F(OrchestratorMpi, AnUnstableProtocolOnAWorkerRunsAgainWithHalfTheStep) {
  const fs::path campaign = dir_ / "unstable.json";
  std::ofstream(campaign) << R"({
  "name": "unstable", "kind": "ensemble",
  "run": {"preset": "small", "lambda": 2, "diameter_ratio": 0.6,
          "protocol": {"kind": "monotonic", "rate_mm_s": 300, "max_strain": 0.5},
          "overrides": {"dt_rayleigh_fraction": 0.35}},
  "seeds": {"list": [1]},
  "failure_policy": {"retries": 0, "unstable_step_halvings": 2}
})";
  const Exit e = run(mpirun(3, {"run", campaign.string(), "--mpi", "--db", db_path_.string(),
                                "--results", dir_.string(), "--format", "json"}),
                     "mpi");
  ASSERT_EQ(e.code, 0) << e.out << e.err;
  EXPECT_EQ(Json::parse(e.out).at("smaller_step_done"), 1) << e.out;
  EXPECT_EQ(count("SELECT count(*) FROM attempts WHERE exit_status = 3"), 2);
  EXPECT_EQ(count("SELECT count(*) FROM attempts a JOIN results r ON r.attempt_id = a.id "
                  "WHERE a.time_step_factor = 0.25"),
            1);
  const std::string log = read_text(dir_ / "unstable" / "campaign.log");
  EXPECT_NE(log.find("protocol time step x 0.25"), std::string::npos) << log;
  // The unstable attempt names its rank and host, as every attempt under MPI does.
  const std::size_t at =
      log.find(") went unstable, will run again with the protocol's time step x 0.5");
  ASSERT_NE(at, std::string::npos) << log;
  const std::size_t line = log.rfind('\n', at);
  EXPECT_LT(log.find(" (rank ", line == std::string::npos ? 0 : line), at) << log;
}

TEST_F(OrchestratorMpi, OneRankIsAUsageErrorThatTouchesNothing) {
  const fs::path campaign = dir_ / "tiny.json";
  std::ofstream(campaign) << kTinyEnsemble;
  const Exit e = run(
      mpirun(1, {"run", campaign.string(), "--mpi", "--db", db_path_.string(), "--quiet"}), "one");
  EXPECT_EQ(e.code, 2) << e.out << e.err;
  EXPECT_NE(e.err.find("--mpi needs at least 2 MPI ranks"), std::string::npos) << e.err;
  EXPECT_FALSE(fs::exists(db_path_));
  // --workers belongs to the local pool.
  const Exit w = run(
      mpirun(2, {"run", campaign.string(), "--mpi", "--workers", "2", "--db", db_path_.string()}),
      "workers");
  EXPECT_EQ(w.code, 2) << w.err;
  EXPECT_NE(w.err.find("--workers does not apply with --mpi"), std::string::npos) << w.err;
  EXPECT_FALSE(fs::exists(db_path_));
}

// ---- The runner's side of the remote checksum, with real solver processes: an executor that
// runs them locally and reports what "the other host" read of each result file.
class ReportingPool : public exec::Executor {
 public:
  enum class Report { kTrue, kWrong, kUnreadable };
  explicit ReportingPool(Report report) : pool_(2), report_(report) {}
  std::size_t slots() const override { return pool_.slots(); }
  std::size_t running() const override { return pool_.running(); }
  std::int64_t start(const exec::Task& task) override {
    result_files_[task.id] = task.result_file;
    return pool_.start(task);
  }
  std::vector<exec::TaskResult> wait(std::chrono::milliseconds timeout) override {
    std::vector<exec::TaskResult> out = pool_.wait(timeout);
    for (exec::TaskResult& r : out) {
      r.where = "rank 7 on elsewhere";
      exec::RemoteRead read;
      const fs::path file = result_files_.at(r.id);
      switch (report_) {
        case Report::kTrue:
          read.sha256 = json::sha256_file_hex(file.string());
          break;
        case Report::kWrong:
          read.sha256 = std::string(64, '0');
          break;
        case Report::kUnreadable:
          read.error = "cannot open " + file.string();
          break;
      }
      r.remote_read = read;
    }
    return out;
  }
  void stop_all(std::chrono::milliseconds grace) override { pool_.stop_all(grace); }

 private:
  exec::LocalPool pool_;
  Report report_;
  std::map<std::string, fs::path> result_files_;
};

TEST_F(OrchestratorMpi, ARemoteChecksumThatDiffersFromThisHostsReadIsAFailedAttempt) {
  using Report = ReportingPool::Report;
  auto run_with = [&](const std::string& campaign, Report report) {
    store::Database db = store::open_results_database(db_path_);
    ReportingPool pool(report);
    exec::RunOptions options;
    options.solver = kBin / "tetragel-solver";
    options.results_root = dir_;
    options.handle_signals = false;
    auto sink = std::make_shared<spdlog::sinks::basic_file_sink_mt>(
        (dir_ / (campaign + ".test.log")).string());
    spdlog::logger log("test", sink);
    return exec::run_campaign(db, campaign, pool, options, log);
  };
  submit_scenes("wrong", 2, 0, /*retries=*/1);
  const exec::RunSummary wrong = run_with("wrong", Report::kWrong);
  EXPECT_EQ(wrong.succeeded, 0u);
  EXPECT_EQ(wrong.failed_attempts, 4u);  // each job tried twice
  EXPECT_EQ(wrong.after.failed, 2u);
  const std::string log = read_text(dir_ / "wrong.test.log");
  EXPECT_NE(log.find(" here but " + std::string(64, '0') + " on rank 7 on elsewhere"),
            std::string::npos)
      << log;

  submit_scenes("unreadable", 1, 0, /*retries=*/0);
  const exec::RunSummary unreadable = run_with("unreadable", Report::kUnreadable);
  EXPECT_EQ(unreadable.after.failed, 1u);
  EXPECT_NE(read_text(dir_ / "unreadable.test.log")
                .find("rank 7 on elsewhere could not read its result file: cannot open"),
            std::string::npos);

  const auto ids = submit_scenes("true", 3);
  const exec::RunSummary fine = run_with("true", Report::kTrue);
  EXPECT_EQ(fine.succeeded, 3u);
  EXPECT_TRUE(fine.complete());
  expect_done_jobs_verified("true");
}

}  // namespace
}  // namespace tetragel
