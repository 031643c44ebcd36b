// The orchestrator end to end with real tetragel-solver processes (a two-sphere scene of a few
// steps, milliseconds each), real SQLite files and real HDF5 results: every job runs once, a
// rerun runs none, kill -9 at random moments loses and duplicates nothing, concurrent
// orchestrators share the queue, broken results are re-queued, signals and the failure policy
// leave the store consistent.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spdlog/sinks/basic_file_sink.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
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

using test::Exit;
using test::read_text;
using test::spawn;
using test::wait_for;

class OrchestratorRun : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(fs::exists(kBin / "tetragel-solver") && fs::exists(kBin / "tetragel"))
        << "build the tetragel and tetragel-solver targets first (" << kBin << ")";
    dir_ = fs::temp_directory_path() /
           ("tetragel_orch_run_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    db_path_ = dir_ / "tetragel.db";
    scene_ = json::parse_file(std::string(TETRAGEL_SOURCE_DIR) + "/tests/peer/cases/case_B.json");
    scene_["time"]["steps"] = 40;  // a few steps: the process start is what the test exercises
  }
  void TearDown() override {
    if (!HasFailure()) fs::remove_all(dir_);
  }

  // `n` scene jobs that differ only in their description (so in their ids).
  std::vector<std::string> submit_scenes(const std::string& campaign, int n, int retries = 2,
                                         const std::string& on_failure = "keep_going") {
    store::Database db = store::open_results_database(db_path_);
    store::JobStore store(db);
    std::vector<store::NewJob> jobs;
    std::vector<std::string> ids;
    for (int i = 0; i < n; ++i) {
      Json scene = scene_;
      scene["description"] = "job " + std::to_string(i);
      jobs.push_back(store::scene_job(scene, kSolverVersion));
      ids.push_back(jobs.back().job_id);
    }
    store::CampaignRecord c;
    c.name = campaign;
    c.kind = "scenes";
    c.definition = {{"scenes", n}};
    c.definition_sha256 = json::sha256_hex(c.definition.dump());
    c.retries = retries;
    c.on_failure = on_failure;
    store.submit(c, jobs);
    return ids;
  }

  exec::RunSummary run_here(const std::string& campaign, std::size_t workers = 2,
                            const fs::path& solver = kBin / "tetragel-solver") {
    store::Database db = store::open_results_database(db_path_);
    exec::LocalPool pool(workers);
    exec::RunOptions options;
    options.solver = solver;
    options.results_root = dir_;
    options.handle_signals = false;
    auto sink = std::make_shared<spdlog::sinks::basic_file_sink_mt>(
        (dir_ / (campaign + ".test.log")).string());
    spdlog::logger log("test", sink);
    return exec::run_campaign(db, campaign, pool, options, log);
  }

  std::vector<std::string> cli(const std::string& campaign, std::vector<std::string> extra = {}) {
    std::vector<std::string> argv = {(kBin / "tetragel").string(),
                                     "run",
                                     "--campaign",
                                     campaign,
                                     "--db",
                                     db_path_.string(),
                                     "--quiet"};
    argv.insert(argv.end(), extra.begin(), extra.end());
    return argv;
  }

  Exit run_cli(const std::vector<std::string>& argv, const std::string& tag = "cli") {
    const fs::path out = dir_ / (tag + ".out"), err = dir_ / (tag + ".err");
    Exit e;
    e.code = wait_for(spawn(argv, out, err));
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

  // A shell script standing in for the solver.
  fs::path script(const std::string& name, const std::string& body) {
    return test::shell_script(dir_, name, body);
  }

  // Processes whose command line mentions this test's folder (solvers left behind).
  std::vector<int> processes_of_this_test() { return test::processes_mentioning(dir_.string()); }

  // Every job done exactly once (twice for those in `redone`, whose first result was thrown
  // away), with a valid file that matches its recorded checksum.
  void expect_all_done_once(const std::vector<std::string>& ids,
                            const std::set<std::string>& redone = {}) {
    store::Database db = store::open_results_database(db_path_);
    store::Statement integrity = db.prepare("PRAGMA integrity_check");
    ASSERT_TRUE(integrity.step());
    EXPECT_EQ(integrity.column_text(0), "ok");
    for (const std::string& id : ids) {
      store::Statement q = db.prepare(
          "SELECT j.state, r.path, r.sha256, "
          "(SELECT count(*) FROM attempts a WHERE a.job_id = j.job_id AND "
          "a.outcome = 'succeeded'), "
          "(SELECT count(*) FROM attempts a WHERE a.job_id = j.job_id AND a.outcome = 'running') "
          "FROM jobs j LEFT JOIN results r ON r.job_id = j.job_id WHERE j.job_id = ?1");
      q.bind(1, id);
      ASSERT_TRUE(q.step()) << id;
      EXPECT_EQ(q.column_text(0), "done") << id;
      EXPECT_EQ(q.column_int64(3), redone.count(id) > 0 ? 2 : 1) << id << ": succeeded attempts";
      EXPECT_EQ(q.column_int64(4), 0) << id << ": attempts still marked running";
      const fs::path path = q.column_text(1);
      EXPECT_EQ(path, dir_ / "c" / (id + ".h5"));
      ASSERT_TRUE(fs::exists(path)) << path;
      EXPECT_EQ(json::sha256_file_hex(path.string()), q.column_text(2)) << path;
      const stats::ResultFile file = stats::read_result_file(path);
      EXPECT_EQ(file.kind, "scene");
    }
    EXPECT_EQ(count("SELECT count(*) FROM results"), static_cast<std::int64_t>(ids.size()));
  }

  fs::path dir_, db_path_;
  Json scene_;
};

TEST_F(OrchestratorRun, RunsEveryJobOnceAndARerunRunsNone) {
  const auto ids = submit_scenes("c", 12);
  const exec::RunSummary first = run_here("c");
  EXPECT_EQ(first.started, 12u);
  EXPECT_EQ(first.succeeded, 12u);
  EXPECT_TRUE(first.complete());
  expect_all_done_once(ids);
  // The solver ran what was submitted: the file's config is the job's scene.
  const stats::ResultFile file = stats::read_result_file(dir_ / "c" / (ids[3] + ".h5"));
  EXPECT_EQ(file.config.at("description"), "job 3");

  const exec::RunSummary second = run_here("c");
  EXPECT_EQ(second.started, 0u);
  EXPECT_EQ(second.after.done, 12u);
  EXPECT_EQ(count("SELECT count(*) FROM attempts"), 12);
}

TEST_F(OrchestratorRun, KillNineAtRandomMomentsThenResumeFinishesEverythingOnce) {
  // Jobs of ~0.2 s each, so that 8 rounds of at most 0.4 s cannot finish 40 of them on 2 workers
  // however fast the machine (CI once finished a 40-step campaign before the third kill).
  scene_["time"]["steps"] = 20000;
  const auto ids = submit_scenes("c", 40);
  std::mt19937 random(20240607);  // fixed: a failure can be replayed
  std::uniform_int_distribution<int> delay_ms(20, 400);
  int kills_with_jobs_running = 0;
  for (int round = 0; round < 8; ++round) {
    const pid_t pid = spawn(cli("c", {"--workers", "2"}), dir_ / "kill.out", dir_ / "kill.err");
    std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms(random)));
    ::kill(pid, SIGKILL);
    const int code = wait_for(pid);
    if (code == 0) {
      // The run ended before the kill: legal only if nothing is left to do.
      EXPECT_EQ(count("SELECT count(*) FROM jobs WHERE state <> 'done'"), 0);
      break;
    }
    EXPECT_EQ(code, 128 + SIGKILL);
    if (count("SELECT count(*) FROM jobs WHERE state = 'running'") > 0) ++kills_with_jobs_running;
    // The kernel ends the solvers with their orchestrator (PR_SET_PDEATHSIG).
    std::this_thread::sleep_for(50ms);
    EXPECT_TRUE(processes_of_this_test().empty()) << "solvers outlived the orchestrator";
  }
  const Exit last = run_cli(cli("c", {"--workers", "2"}));
  EXPECT_EQ(last.code, 0) << last.err;
  expect_all_done_once(ids);
  // Killing while jobs ran must have happened for the test to mean anything; their attempts
  // were taken back as lost, not counted as failures.
  EXPECT_GT(kills_with_jobs_running, 0);
  EXPECT_EQ(count("SELECT count(*) FROM attempts WHERE outcome = 'lost'"),
            count("SELECT count(*) FROM attempts") - 40);
  EXPECT_EQ(count("SELECT max(failures) FROM jobs"), 0);
  // Files a killed solver was writing are partial and never results; repair clears them.
  const Exit repair =
      run_cli({(kBin / "tetragel").string(), "repair", "--db", db_path_.string()}, "repair");
  EXPECT_EQ(repair.code, 0) << repair.out << repair.err;
  for (const auto& e : fs::directory_iterator(dir_ / "c")) {
    EXPECT_EQ(e.path().string().find(".tmp."), std::string::npos) << e.path() << "\n" << repair.out;
  }
}

TEST_F(OrchestratorRun, ASolverKilledAfterWritingItsFileIsNotCountedDone) {
  const auto ids = submit_scenes("c", 1, /*retries=*/0);
  // Runs the real solver (which renames its result into place) and then dies by SIGKILL.
  const fs::path killer =
      script("killed_after_write.sh",
             "\"" + (kBin / "tetragel-solver").string() + "\" \"$@\"\nkill -9 $$");
  const exec::RunSummary s = run_here("c", 1, killer);
  EXPECT_EQ(s.succeeded, 0u);
  EXPECT_EQ(s.after.failed, 1u);
  EXPECT_TRUE(fs::exists(dir_ / "c" / (ids[0] + ".h5")));  // the file is there...
  EXPECT_EQ(count("SELECT count(*) FROM results"), 0);     // ... and is not a result
  {
    store::Database db = store::open_results_database(db_path_);
    store::JobStore store(db);
    const auto jobs = store.jobs(store.find_campaign("c")->id);
    EXPECT_NE(jobs.at(0).error.find("SIGKILL"), std::string::npos) << jobs.at(0).error;
    EXPECT_EQ(jobs.at(0).signal, SIGKILL);
  }
  // With a solver that exits properly the job is redone, not taken from the stray file.
  const Exit e = run_cli(cli("c", {"--retry-failed"}));
  EXPECT_EQ(e.code, 0) << e.err;
  expect_all_done_once(ids);
  EXPECT_EQ(count("SELECT count(*) FROM attempts"), 2);
}

TEST_F(OrchestratorRun, TwoConcurrentRunsShareTheQueueAndClaimEachJobOnce) {
  const auto ids = submit_scenes("c", 60);
  const pid_t a = spawn(cli("c", {"--workers", "2"}), dir_ / "a.out", dir_ / "a.err");
  const pid_t b = spawn(cli("c", {"--workers", "2"}), dir_ / "b.out", dir_ / "b.err");
  EXPECT_EQ(wait_for(a), 0) << read_text(dir_ / "a.err");
  EXPECT_EQ(wait_for(b), 0) << read_text(dir_ / "b.err");
  for (const char* err : {"a.err", "b.err"}) {
    EXPECT_EQ(read_text(dir_ / err).find("locked"), std::string::npos) << read_text(dir_ / err);
  }
  expect_all_done_once(ids);
  EXPECT_EQ(count("SELECT count(*) FROM attempts"), 60);
  // Both took part (each claims as soon as it starts; 60 jobs outlast either start-up).
  EXPECT_EQ(count("SELECT count(DISTINCT owner_pid) FROM attempts"), 2);
}

TEST_F(OrchestratorRun, CorruptTruncatedOrMissingResultsAreRequeuedWithTheirReason) {
  const auto ids = submit_scenes("c", 6);
  ASSERT_TRUE(run_here("c").complete());
  const fs::path corrupt = dir_ / "c" / (ids[0] + ".h5");
  const fs::path missing = dir_ / "c" / (ids[1] + ".h5");
  const fs::path truncated = dir_ / "c" / (ids[2] + ".h5");
  {
    std::fstream f(corrupt, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(2000);
    f.write("garbage!", 8);  // same size, other bytes
  }
  fs::last_write_time(corrupt, fs::last_write_time(corrupt) + 2s);
  fs::remove(missing);
  fs::resize_file(truncated, 1000);

  const Exit e = run_cli(cli("c"));
  EXPECT_EQ(e.code, 0) << e.err;
  const std::string log = read_text(dir_ / "c" / "campaign.log");
  EXPECT_NE(log.find("job " + ids[0] + " re-queued: result file " + corrupt.string() +
                     " does not match its recorded checksum"),
            std::string::npos)
      << log;
  EXPECT_NE(
      log.find("job " + ids[1] + " re-queued: result file " + missing.string() + " is missing"),
      std::string::npos);
  EXPECT_NE(log.find("job " + ids[2] + " re-queued: result file " + truncated.string() +
                     " has 1000 bytes"),
            std::string::npos);
  EXPECT_EQ(count("SELECT count(*) FROM attempts"), 9);  // 6 + the 3 redone
  expect_all_done_once(ids, {ids[0], ids[1], ids[2]});
}

TEST_F(OrchestratorRun, SigintStopsTheSolversAndRequeuesTheirJobsUncounted) {
  submit_scenes("c", 4);
  // Not exec: the shell's command line names this test's folder, so a survivor would be seen.
  const fs::path slow = script("slow.sh", "sleep 60");
  const pid_t pid = spawn(cli("c", {"--workers", "2", "--solver", slow.string()}), dir_ / "int.out",
                          dir_ / "int.err");
  for (int i = 0; i < 200 && count("SELECT count(*) FROM attempts WHERE pid IS NOT NULL") < 2;
       ++i) {
    std::this_thread::sleep_for(20ms);
  }
  ASSERT_EQ(count("SELECT count(*) FROM jobs WHERE state = 'running'"), 2);
  ::kill(pid, SIGINT);
  EXPECT_EQ(wait_for(pid), 128 + SIGINT) << read_text(dir_ / "int.err");
  EXPECT_EQ(count("SELECT count(*) FROM jobs WHERE state = 'queued'"), 4);
  EXPECT_EQ(count("SELECT count(*) FROM attempts WHERE outcome = 'interrupted'"), 2);
  EXPECT_EQ(count("SELECT max(failures) FROM jobs"), 0);
  EXPECT_TRUE(processes_of_this_test().empty());
}

TEST_F(OrchestratorRun, FinishOnInterruptLetsTheRunningSolversComplete) {
  const auto ids = submit_scenes("c", 4);
  const fs::path late =
      script("late.sh", "sleep 1\nexec \"" + (kBin / "tetragel-solver").string() + "\" \"$@\"");
  const pid_t pid =
      spawn(cli("c", {"--workers", "2", "--solver", late.string(), "--on-interrupt", "finish"}),
            dir_ / "fin.out", dir_ / "fin.err");
  for (int i = 0; i < 200 && count("SELECT count(*) FROM attempts WHERE pid IS NOT NULL") < 2;
       ++i) {
    std::this_thread::sleep_for(20ms);
  }
  ::kill(pid, SIGINT);
  EXPECT_EQ(wait_for(pid), 128 + SIGINT) << read_text(dir_ / "fin.err");
  EXPECT_EQ(count("SELECT count(*) FROM jobs WHERE state = 'done'"), 2);
  EXPECT_EQ(count("SELECT count(*) FROM jobs WHERE state = 'queued'"), 2);
  EXPECT_EQ(count("SELECT count(*) FROM attempts"), 2);
}

TEST_F(OrchestratorRun, AbortPolicyStopsTheCampaignAtTheFirstFailedJob) {
  submit_scenes("c", 5, /*retries=*/1, "abort");
  const fs::path unstable =
      script("unstable.sh", "echo 'simulation unstable at step 7' >&2\nexit 3");
  const Exit e = run_cli(cli("c", {"--workers", "1", "--solver", unstable.string()}));
  EXPECT_EQ(e.code, 1);
  EXPECT_EQ(count("SELECT count(*) FROM jobs WHERE state = 'failed'"), 1);
  EXPECT_EQ(count("SELECT count(*) FROM jobs WHERE state = 'queued'"), 4);
  // The first job, not retried: a deterministic solver goes unstable the same way again.
  EXPECT_EQ(count("SELECT count(*) FROM attempts"), 1);
  store::Database db = store::open_results_database(db_path_);
  store::Statement q =
      db.prepare("SELECT error, stderr_tail FROM job_status WHERE state = 'failed'");
  ASSERT_TRUE(q.step());
  EXPECT_NE(q.column_text(0).find("status 3 (simulation unstable): simulation unstable at step 7"),
            std::string::npos)
      << q.column_text(0);
  EXPECT_EQ(q.column_text(1), "simulation unstable at step 7\n");
}

TEST_F(OrchestratorRun, RepairRemovesPartialFilesAndReportsOrphans) {
  const auto ids = submit_scenes("c", 2);
  ASSERT_TRUE(run_here("c").complete());
  // pid 4194304 is beyond any pid_max: its writer cannot be alive.
  const fs::path partial = dir_ / "c" / (ids[0] + ".h5.tmp.4194304");
  const fs::path orphan = dir_ / "c" / (std::string(64, 'a') + ".h5");
  std::ofstream(partial) << "half a file";
  std::ofstream(orphan) << "not ours";
  const std::vector<std::string> repair = {(kBin / "tetragel").string(), "repair", "--db",
                                           db_path_.string()};
  std::vector<std::string> dry = repair;
  dry.push_back("--dry-run");
  const Exit look = run_cli(dry, "dry");
  EXPECT_EQ(look.code, 0) << look.err;
  EXPECT_NE(look.out.find("would remove"), std::string::npos) << look.out;
  EXPECT_TRUE(fs::exists(partial));

  const Exit fix = run_cli(repair, "fix");
  EXPECT_EQ(fix.code, 0) << fix.err;
  EXPECT_NE(fix.out.find("removed"), std::string::npos) << fix.out;
  EXPECT_NE(fix.out.find("orphan"), std::string::npos) << fix.out;
  EXPECT_FALSE(fs::exists(partial));
  EXPECT_TRUE(fs::exists(orphan));  // not ours to delete
  expect_all_done_once(ids);
}

}  // namespace
}  // namespace tetragel
