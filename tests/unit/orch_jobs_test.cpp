// The job store against a real SQLite file: idempotent submission, atomic claims under
// concurrency, the retry policy, reaping of dead owners by exactly one reaper, claims that were
// taken back, and done jobs checked against their files.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <thread>

#include "orchestrator/store/jobs.h"
#include "orchestrator/store/migrations.h"
#include "solver/json/sha256.h"

namespace tetragel::store {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;

class JobStoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("tetragel_jobs_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    db_path_ = dir_ / "t.db";
  }
  void TearDown() override { fs::remove_all(dir_); }

  Database open() { return open_results_database(db_path_); }

  static CampaignRecord campaign(const std::string& name, int retries = 2,
                                 const std::string& definition = "{}") {
    CampaignRecord c;
    c.name = name;
    c.kind = "scenes";
    c.definition = Json::parse(definition);
    c.definition_sha256 = json::sha256_hex(definition);
    c.retries = retries;
    return c;
  }
  static std::vector<NewJob> scenes(int first, int count) {
    std::vector<NewJob> jobs;
    for (int i = first; i < first + count; ++i) {
      jobs.push_back(scene_job(Json{{"description", "scene " + std::to_string(i)}}, "test"));
    }
    return jobs;
  }
  static std::int64_t count_rows(Database& db, const std::string& sql) {
    Statement q = db.prepare(sql);
    q.step();
    return q.column_int64(0);
  }
  static std::string state_of(Database& db, const std::string& job) {
    Statement q = db.prepare("SELECT state FROM jobs WHERE job_id = ?1");
    q.bind(1, job);
    return q.step() ? q.column_text(0) : "(none)";
  }
  // A result file with known bytes, and its record.
  ResultRecord result_file(const std::string& name, const std::string& bytes) {
    const fs::path path = dir_ / name;
    std::ofstream(path, std::ios::binary) << bytes;
    ResultRecord r;
    r.path = path;
    r.sha256 = json::sha256_hex(bytes);
    r.bytes = static_cast<std::int64_t>(bytes.size());
    struct stat st {};
    ::stat(path.c_str(), &st);
    r.mtime_ns = static_cast<std::int64_t>(st.st_mtim.tv_sec) * 1'000'000'000 + st.st_mtim.tv_nsec;
    r.solver_version = "test";
    return r;
  }
  // An owner on this host that has exited: a real child process, collected.
  static Owner dead_owner() {
    const pid_t pid = ::fork();
    if (pid == 0) {
      ::pause();
      ::_exit(0);
    }
    Owner o = current_owner();
    o.pid = pid;
    // Read the start time while it runs, as the owner would have recorded it.
    std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
    std::string text;
    std::getline(stat, text);
    std::istringstream fields(text.substr(text.rfind(')') + 1));
    std::string field;
    for (int i = 3; i <= 22; ++i) fields >> field;
    o.start_ticks = std::stoll(field);
    ::kill(pid, SIGKILL);
    ::waitpid(pid, nullptr, 0);
    return o;
  }

  fs::path dir_, db_path_;
};

TEST_F(JobStoreTest, SubmittingTwiceAddsNothing) {
  Database db = open();
  JobStore store(db);
  const SubmitReport first = store.submit(campaign("c"), scenes(0, 5));
  EXPECT_TRUE(first.campaign_created);
  EXPECT_EQ(first.added, 5u);
  const SubmitReport second = store.submit(campaign("c"), scenes(0, 5));
  EXPECT_FALSE(second.campaign_created);
  EXPECT_FALSE(second.definition_changed);
  EXPECT_EQ(second.added, 0u);
  EXPECT_EQ(second.already_known, 5u);
  EXPECT_EQ(count_rows(db, "SELECT count(*) FROM jobs"), 5);
  EXPECT_EQ(count_rows(db, "SELECT count(*) FROM campaign_jobs"), 5);
}

TEST_F(JobStoreTest, AChangedCampaignAddsOnlyItsNewJobsAndKeepsTheOldOnes) {
  Database db = open();
  JobStore store(db);
  store.submit(campaign("c", 2, R"({"v": 1})"), scenes(0, 4));
  const SubmitReport r = store.submit(campaign("c", 2, R"({"v": 2})"), scenes(2, 4));
  EXPECT_TRUE(r.definition_changed);
  EXPECT_EQ(r.added, 2u);                                     // scenes 4 and 5
  EXPECT_EQ(r.already_known, 2u);                             // scenes 2 and 3
  EXPECT_EQ(r.dropped, 2u);                                   // scenes 0 and 1 left the campaign...
  EXPECT_EQ(count_rows(db, "SELECT count(*) FROM jobs"), 6);  // ... but not the store
  EXPECT_EQ(store.counts(store.find_campaign("c")->id).total(), 4u);
}

TEST_F(JobStoreTest, TwoCampaignsShareARealisation) {
  Database db = open();
  JobStore store(db);
  store.submit(campaign("a"), scenes(0, 3));
  const SubmitReport r = store.submit(campaign("b"), scenes(2, 2));
  EXPECT_EQ(r.added, 1u);
  EXPECT_EQ(r.already_known, 1u);
  EXPECT_EQ(count_rows(db, "SELECT count(*) FROM jobs"), 4);
}

TEST_F(JobStoreTest, ClaimsInCampaignOrderAndNeverTwice) {
  Database db = open();
  JobStore store(db);
  const auto jobs = scenes(0, 5);
  store.submit(campaign("c"), jobs);
  const std::int64_t id = store.find_campaign("c")->id;
  const auto first = store.claim(id, current_owner(), 2);
  ASSERT_EQ(first.size(), 2u);
  EXPECT_EQ(first[0].job_id, jobs[0].job_id);
  EXPECT_EQ(first[1].job_id, jobs[1].job_id);
  EXPECT_EQ(first[0].attempt, 1);
  EXPECT_EQ(first[0].config, jobs[0].config);
  EXPECT_EQ(store.claim(id, current_owner(), 10).size(), 3u);
  EXPECT_TRUE(store.claim(id, current_owner(), 10).empty());
  const StateCounts c = store.counts(id);
  EXPECT_EQ(c.running, 5u);
  EXPECT_EQ(c.queued, 0u);
}

TEST_F(JobStoreTest, AJobPutBackComesNextAndOneRequeuedElsewhereAfterTheQueueAhead) {
  Database db = open();
  JobStore store(db);
  const auto jobs = scenes(0, 6);
  store.submit(campaign("c"), jobs);
  const std::int64_t id = store.find_campaign("c")->id;
  const auto first = store.claim(id, current_owner(), 3);  // jobs 0, 1, 2
  ASSERT_EQ(first.size(), 3u);
  // This store puts job 1 back: it is claimed next, before 3.
  ASSERT_TRUE(store.release(first[1], "stopped"));
  EXPECT_EQ(store.claim(id, current_owner(), 1).at(0).job_id, jobs[1].job_id);
  // Another connection (another orchestrator) puts job 0 back: this store finds it once the
  // jobs ahead of its cursor (3, 4, 5) are claimed, and in the same claim if there is room.
  {
    Database other = open();
    JobStore elsewhere(other);
    ASSERT_TRUE(elsewhere.release(first[0], "stopped elsewhere"));
  }
  const auto rest = store.claim(id, current_owner(), 10);
  ASSERT_EQ(rest.size(), 4u);
  EXPECT_EQ(rest[0].job_id, jobs[3].job_id);
  EXPECT_EQ(rest[2].job_id, jobs[5].job_id);
  EXPECT_EQ(rest[3].job_id, jobs[0].job_id);
  EXPECT_EQ(rest[3].attempt, 2);
  EXPECT_TRUE(store.claim(id, current_owner(), 10).empty());
}

TEST_F(JobStoreTest, DoneNeedsARecordedResult) {
  Database db = open();
  JobStore store(db);
  store.submit(campaign("c"), scenes(0, 1));
  const std::int64_t id = store.find_campaign("c")->id;
  const Claim claim = store.claim(id, current_owner(), 1).at(0);
  // The trigger refuses a done job without a results row, whoever writes the SQL.
  EXPECT_THROW(db.execute("UPDATE jobs SET state = 'done'"), Error);
  ASSERT_TRUE(store.record_success(claim, result_file("r.h5", "result bytes")));
  EXPECT_EQ(state_of(db, claim.job_id), "done");
  Statement q = db.prepare("SELECT path, sha256, bytes FROM results WHERE job_id = ?1");
  q.bind(1, claim.job_id);
  ASSERT_TRUE(q.step());
  EXPECT_EQ(q.column_text(0), (dir_ / "r.h5").string());
  EXPECT_EQ(q.column_text(1), json::sha256_hex("result bytes"));
  EXPECT_EQ(q.column_int64(2), 12);
}

TEST_F(JobStoreTest, FailuresAreRetriedThenFailWithTheirReason) {
  Database db = open();
  JobStore store(db);
  store.submit(campaign("c", /*retries=*/1), scenes(0, 2));
  const std::int64_t id = store.find_campaign("c")->id;
  AttemptFailure crash;
  crash.exit_status = 3;
  crash.error = "solver exited with status 3 (simulation unstable)";

  Claim a = store.claim(id, current_owner(), 1).at(0);
  EXPECT_EQ(store.record_failure(a, crash, 1), FailureOutcome::kRequeued);
  a = store.claim(id, current_owner(), 1).at(0);
  EXPECT_EQ(a.attempt, 2);
  EXPECT_EQ(store.record_failure(a, crash, 1), FailureOutcome::kFailed);
  EXPECT_EQ(state_of(db, a.job_id), "failed");
  const auto failed = store.jobs(id, JobState::kFailed);
  ASSERT_EQ(failed.size(), 1u);
  EXPECT_NE(failed[0].error.find("status 3"), std::string::npos) << failed[0].error;
  EXPECT_EQ(failed[0].failures, 2);

  // Invalid input fails the same way every time: no retry.
  AttemptFailure invalid;
  invalid.exit_status = 2;
  invalid.error = "solver exited with status 2 (invalid input)";
  invalid.retriable = false;
  const Claim b = store.claim(id, current_owner(), 1).at(0);
  EXPECT_EQ(store.record_failure(b, invalid, 1), FailureOutcome::kFailed);

  EXPECT_EQ(store.requeue_failed(id), 2u);
  EXPECT_EQ(store.counts(id).queued, 2u);
  EXPECT_EQ(store.jobs(id).front().failures, 0);
}

TEST_F(JobStoreTest, AnUnstableBeadJobIsClaimedWithOneHalvingPerUnstableAttempt) {
  Database db = open();
  JobStore store(db);
  CampaignRecord c =
      campaign("c", /*retries=*/0, R"({"failure_policy": {"unstable_step_halvings": 2}})");
  c.kind = "ensemble";
  NewJob bead;
  bead.job_id = std::string(64, 'b');
  bead.config = Json::object();
  bead.seed = 1;
  bead.param_set_id = "p";
  bead.rate_mm_s = 1.0;
  bead.protocol = "monotonic";
  bead.solver_version = "test";
  store.submit(c, {bead});
  const std::int64_t id = store.find_campaign("c")->id;
  EXPECT_EQ(store.find_campaign("c")->record.unstable_step_halvings, 2);
  AttemptFailure unstable;
  unstable.exit_status = 3;
  unstable.error = "solver exited with status 3 (simulation unstable)";
  unstable.retriable = false;
  unstable.smaller_step = true;
  const auto factor_of = [&](int number) {
    Statement q = db.prepare("SELECT time_step_factor FROM attempts WHERE number = ?1");
    q.bind(1, number);
    EXPECT_TRUE(q.step());
    return q.column_optional_double(0);
  };

  Claim a = store.claim(id, current_owner(), 1).at(0);
  EXPECT_EQ(a.step_halvings, 0);
  EXPECT_EQ(a.max_step_halvings, 2);
  EXPECT_EQ(factor_of(1), std::nullopt);  // the job's own step
  // Re-queued although the retry budget is 0, and not counted as a failure.
  EXPECT_EQ(store.record_failure(a, unstable, 0), FailureOutcome::kRequeued);
  EXPECT_EQ(store.jobs(id).front().failures, 0);
  EXPECT_NE(store.jobs(id).front().error.find("time step x 0.5, halving 1 of 2"), std::string::npos)
      << store.jobs(id).front().error;
  a = store.claim(id, current_owner(), 1).at(0);
  EXPECT_EQ(a.step_halvings, 1);
  EXPECT_DOUBLE_EQ(a.time_step_factor(), 0.5);
  EXPECT_EQ(factor_of(2), 0.5);
  EXPECT_EQ(store.record_failure(a, unstable, 0), FailureOutcome::kRequeued);
  a = store.claim(id, current_owner(), 1).at(0);
  EXPECT_EQ(a.step_halvings, 2);
  EXPECT_EQ(factor_of(3), 0.25);
  // The last halving spent (the runner no longer sets smaller_step): the job fails for good.
  unstable.smaller_step = false;
  EXPECT_EQ(store.record_failure(a, unstable, 0), FailureOutcome::kFailed);
  // Retried by hand, it keeps the smallest step it was allowed: more unstable attempts than
  // halvings do not take it further.
  EXPECT_EQ(store.requeue_failed(id), 1u);
  a = store.claim(id, current_owner(), 1).at(0);
  EXPECT_EQ(a.step_halvings, 2);
}

TEST_F(JobStoreTest, ReleasedJobsGoBackWithoutCountingAFailure) {
  Database db = open();
  JobStore store(db);
  store.submit(campaign("c", 0), scenes(0, 1));
  const std::int64_t id = store.find_campaign("c")->id;
  const Claim a = store.claim(id, current_owner(), 1).at(0);
  EXPECT_TRUE(store.release(a, "stopped by the orchestrator on SIGINT"));
  EXPECT_EQ(state_of(db, a.job_id), "queued");
  EXPECT_EQ(store.jobs(id).front().failures, 0);
  EXPECT_EQ(count_rows(db, "SELECT count(*) FROM attempts WHERE outcome = 'interrupted'"), 1);
}

TEST_F(JobStoreTest, JobsOfADeadOwnerAreReapedAndItsLateResultIsRefused) {
  Database db = open();
  JobStore store(db);
  store.submit(campaign("c"), scenes(0, 3));
  const std::int64_t id = store.find_campaign("c")->id;
  const Owner dead = dead_owner();
  const auto claims = store.claim(id, dead, 2);
  store.claim(id, current_owner(), 1);  // ours: alive, never reaped

  const auto reaped = store.reap();  // the real /proc check
  ASSERT_EQ(reaped.size(), 2u);
  EXPECT_NE(reaped[0].reason.find("is gone"), std::string::npos) << reaped[0].reason;
  EXPECT_EQ(store.counts(id).queued, 2u);
  EXPECT_EQ(store.counts(id).running, 1u);
  EXPECT_EQ(count_rows(db, "SELECT count(*) FROM attempts WHERE outcome = 'lost'"), 2);
  // Lost attempts do not use up the retry budget.
  for (const JobRow& j : store.jobs(id)) EXPECT_EQ(j.failures, 0);

  // The first owner's claims are void: a result it reports now is not recorded, not even after
  // the job was claimed again.
  const Claim again = store.claim(id, current_owner(), 1).at(0);
  EXPECT_EQ(again.job_id, claims[0].job_id);
  EXPECT_EQ(again.attempt, 2);
  EXPECT_FALSE(store.record_success(claims[0], result_file("late.h5", "late")));
  EXPECT_EQ(store.record_failure(claims[1], AttemptFailure{}, 2), FailureOutcome::kLost);
  EXPECT_EQ(count_rows(db, "SELECT count(*) FROM results"), 0);
  EXPECT_TRUE(store.record_success(again, result_file("ok.h5", "ok")));
}

TEST_F(JobStoreTest, SilentOwnersElsewhereAreReapedAfterTheGrace) {
  Database db = open();
  JobStore store(db);
  store.submit(campaign("c"), scenes(0, 2));
  const std::int64_t id = store.find_campaign("c")->id;
  const Owner elsewhere{"another-host", 4242, 1};
  store.claim(id, elsewhere, 2);
  ReapOptions options;
  options.grace = std::chrono::seconds(60);
  EXPECT_TRUE(store.reap(options).empty());  // fresh heartbeats; the pid is not ours to check
  db.execute(
      "UPDATE attempts SET heartbeat_at = strftime('%Y-%m-%dT%H:%M:%fZ', 'now', '-61 seconds') "
      "WHERE id = (SELECT min(id) FROM attempts)");
  const auto reaped = store.reap(options);
  ASSERT_EQ(reaped.size(), 1u);
  EXPECT_NE(reaped[0].reason.find("no heartbeat"), std::string::npos) << reaped[0].reason;
  // A heartbeat keeps the other one.
  store.heartbeat(elsewhere);
  EXPECT_TRUE(store.reap(options).empty());
}

TEST_F(JobStoreTest, TwoReapersLookingAtOnceTakeEachJobOnce) {
  {
    Database db = open();
    JobStore store(db);
    store.submit(campaign("c"), scenes(0, 50));
    store.claim(store.find_campaign("c")->id, dead_owner(), 50);
  }
  std::mutex mutex;
  std::vector<std::string> reaped;
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&] {
      Database db = open();
      JobStore store(db);
      for (const Requeue& r : store.reap()) {
        std::lock_guard lock(mutex);
        reaped.push_back(r.job_id);
      }
    });
  }
  for (auto& t : threads) t.join();
  EXPECT_EQ(reaped.size(), 50u);
  EXPECT_EQ(std::set<std::string>(reaped.begin(), reaped.end()).size(), 50u);
  Database db = open();
  EXPECT_EQ(count_rows(db, "SELECT count(*) FROM attempts WHERE outcome = 'lost'"), 50);
}

TEST_F(JobStoreTest, ManyWorkersClaimingAtOnceClaimEachJobExactlyOnce) {
  constexpr int kJobs = 400, kWorkers = 8;
  {
    Database db = open();
    JobStore(db).submit(campaign("c"), scenes(0, kJobs));
  }
  std::mutex mutex;
  std::map<std::string, int> claimed;
  std::atomic<int> errors{0};
  std::vector<std::thread> threads;
  for (int w = 0; w < kWorkers; ++w) {
    threads.emplace_back([&, w] {
      try {
        Database db = open();
        JobStore store(db);
        const std::int64_t id = store.find_campaign("c")->id;
        for (;;) {
          const auto claims = store.claim(id, current_owner(), 1 + w % 3);
          if (claims.empty()) break;
          std::lock_guard lock(mutex);
          for (const Claim& c : claims) ++claimed[c.job_id];
        }
      } catch (const std::exception& e) {
        ADD_FAILURE() << "worker " << w << ": " << e.what();
        ++errors;
      }
    });
  }
  for (auto& t : threads) t.join();
  EXPECT_EQ(errors.load(), 0);  // no "database is locked" escapes
  EXPECT_EQ(claimed.size(), static_cast<std::size_t>(kJobs));
  for (const auto& [job, n] : claimed) EXPECT_EQ(n, 1) << job;
  Database db = open();
  EXPECT_EQ(count_rows(db, "SELECT count(*) FROM attempts"), kJobs);
  EXPECT_EQ(count_rows(db, "SELECT count(*) FROM jobs WHERE state = 'running'"), kJobs);
}

TEST_F(JobStoreTest, DoneJobsWhoseFilesChangedOrVanishedAreRequeued) {
  Database db = open();
  JobStore store(db);
  store.submit(campaign("c"), scenes(0, 4));
  const std::int64_t id = store.find_campaign("c")->id;
  const auto claims = store.claim(id, current_owner(), 4);
  for (std::size_t i = 0; i < claims.size(); ++i) {
    // Appending, not "r" + std::to_string(i): GCC 12 warns falsely (-Wrestrict) on the latter.
    std::string name = "r", bytes = "content ";
    name.append(std::to_string(i)).append(".h5");
    bytes.append(std::to_string(i));
    ASSERT_TRUE(store.record_success(claims[i], result_file(name, bytes)));
  }
  fs::remove(dir_ / "r0.h5");                                      // missing
  std::ofstream(dir_ / "r1.h5", std::ios::binary) << "content X";  // same size, other bytes
  std::ofstream(dir_ / "r2.h5", std::ios::binary) << "content 2 and more";  // other size
  std::ofstream(dir_ / "r3.h5", std::ios::binary) << "content 3";           // rewritten, same bytes
  // File times tick coarsely (a few ms): make the rewrites visible as they would be later on.
  for (const char* name : {"r1.h5", "r2.h5", "r3.h5"}) {
    fs::last_write_time(dir_ / name, fs::last_write_time(dir_ / name) + std::chrono::seconds(2));
  }

  const auto requeued = store.verify_done(id, VerifyMode::kChanged);
  std::map<std::string, std::string> reasons;
  for (const Requeue& r : requeued) reasons[r.job_id] = r.reason;
  ASSERT_EQ(reasons.size(), 3u);
  EXPECT_NE(reasons[claims[0].job_id].find("missing"), std::string::npos);
  EXPECT_NE(reasons[claims[1].job_id].find("checksum"), std::string::npos);
  EXPECT_NE(reasons[claims[2].job_id].find("bytes"), std::string::npos);
  EXPECT_EQ(state_of(db, claims[3].job_id), "done");
  EXPECT_EQ(store.counts(id).queued, 3u);
  EXPECT_EQ(count_rows(db, "SELECT count(*) FROM results"), 1);
  // The re-queued reason stays on the job for status to show.
  EXPECT_NE(store.jobs(id, JobState::kQueued).front().error.find("re-queued"), std::string::npos);
  // Nothing more to find the second time.
  EXPECT_TRUE(store.verify_done(id, VerifyMode::kFull).empty());
}

TEST_F(JobStoreTest, CurvesAndScalarsAreStoredAsRows) {
  Database db = open();
  JobStore store(db);
  NewJob job = scene_job(Json{{"description", "bead-like"}}, "test");
  store.submit(campaign("c"), {job});
  const Claim claim = store.claim(store.find_campaign("c")->id, current_owner(), 1).at(0);
  ResultRecord r = result_file("b.h5", "bead");
  r.curve_strain = {0.0, 0.005, 0.01};
  r.curve_force = {0.0, 1e-3, std::numeric_limits<double>::quiet_NaN()};
  r.scalars = {{"force_at_0.2", 0.09}, {"tar30", std::numeric_limits<double>::quiet_NaN()}};
  ASSERT_TRUE(store.record_success(claim, r));
  EXPECT_EQ(count_rows(db, "SELECT count(*) FROM result_curve"), 3);
  EXPECT_EQ(count_rows(db, "SELECT count(*) FROM result_curve WHERE force IS NULL"), 1);
  EXPECT_EQ(count_rows(db, "SELECT count(*) FROM result_scalars"), 1);  // NaN left out
}

TEST(Seeds, EveryUnsignedSeedSurvivesTheSignedColumn) {
  for (std::uint64_t seed : {std::uint64_t{0}, std::uint64_t{1}, std::uint64_t{1} << 63,
                             ~std::uint64_t{0}, (std::uint64_t{1} << 63) - 1}) {
    EXPECT_EQ(seed_from_sql(seed_to_sql(seed)), seed);
  }
  EXPECT_EQ(seed_to_sql(~std::uint64_t{0}), -1);
  EXPECT_EQ(seed_to_sql(42), 42);
}

TEST(States, NamesRoundTrip) {
  for (JobState s : {JobState::kQueued, JobState::kRunning, JobState::kDone, JobState::kFailed}) {
    EXPECT_EQ(parse_job_state(to_string(s)), s);
  }
  EXPECT_FALSE(parse_job_state("finished").has_value());
}

TEST(Owners, ThisProcessIsAliveAndAPidWithAnotherStartTimeIsNot) {
  const Owner me = current_owner();
  EXPECT_EQ(me.pid, ::getpid());
  EXPECT_GT(me.start_ticks, 0);
  EXPECT_TRUE(owner_alive_on_this_host(me));
  Owner reused = me;
  reused.start_ticks += 1;  // same pid, another process
  EXPECT_FALSE(owner_alive_on_this_host(reused));
}

}  // namespace
}  // namespace tetragel::store
