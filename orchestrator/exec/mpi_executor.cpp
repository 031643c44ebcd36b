#include "orchestrator/exec/mpi_executor.h"

#include <mpi.h>
#include <poll.h>
#include <signal.h>

#include <algorithm>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>

#include "orchestrator/exec/local_pool.h"
#include "solver/json/sha256.h"

namespace tetragel::exec {
namespace {

using Json = nlohmann::json;
using Clock = std::chrono::steady_clock;

enum Tag : int {
  kTagTask = 1,
  kTagStop = 2,
  kTagShutdown = 3,
  kTagStarted = 4,
  kTagResult = 5,
  kTagBye = 6,
};

constexpr int kRoot = 0;

class MpiError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

void check(int code, const char* what) {
  if (code == MPI_SUCCESS) return;
  char text[MPI_MAX_ERROR_STRING];
  int length = 0;
  MPI_Error_string(code, text, &length);
  throw MpiError(std::string(what) + ": " + std::string(text, static_cast<std::size_t>(length)));
}

void send(int to, Tag tag, const Json& body) {
  const std::string text = body.dump();
  check(MPI_Send(text.data(), static_cast<int>(text.size()), MPI_CHAR, to, tag, MPI_COMM_WORLD),
        "MPI_Send");
}

struct Message {
  int source = 0;
  int tag = 0;
  Json body;
};

// A message from `source` with `tag` (MPI_ANY_SOURCE / MPI_ANY_TAG allowed) if one is there.
std::optional<Message> try_receive(int source, int tag) {
  int flag = 0;
  MPI_Status status;
  check(MPI_Iprobe(source, tag, MPI_COMM_WORLD, &flag, &status), "MPI_Iprobe");
  if (flag == 0) return std::nullopt;
  int count = 0;
  check(MPI_Get_count(&status, MPI_CHAR, &count), "MPI_Get_count");
  std::string text(static_cast<std::size_t>(count), '\0');
  check(MPI_Recv(text.data(), count, MPI_CHAR, status.MPI_SOURCE, status.MPI_TAG, MPI_COMM_WORLD,
                 MPI_STATUS_IGNORE),
        "MPI_Recv");
  Message m;
  m.source = status.MPI_SOURCE;
  m.tag = status.MPI_TAG;
  m.body = text.empty() ? Json::object() : Json::parse(text);
  return m;
}

// Sleeps that start short (an answer usually comes at once) and grow to `longest`; a signal
// ends one early (poll returns EINTR), which `interrupted` reports.
class Backoff {
 public:
  explicit Backoff(std::chrono::milliseconds longest) : longest_(longest) {}
  // False when a signal interrupted the sleep.
  bool sleep(std::chrono::milliseconds at_most = std::chrono::milliseconds::max()) {
    const auto ms = std::min({current_, longest_, at_most});
    current_ = std::min(current_ * 2, longest_);
    return ::poll(nullptr, 0, static_cast<int>(std::max<std::int64_t>(0, ms.count()))) == 0;
  }
  void reset() { current_ = std::chrono::milliseconds(1); }

 private:
  std::chrono::milliseconds current_{1};
  std::chrono::milliseconds longest_;
};

// Waits (polling) for a message of `tag` from `source`.
Message receive(int source, int tag) {
  Backoff backoff(std::chrono::milliseconds(20));
  for (;;) {
    if (auto m = try_receive(source, tag)) return std::move(*m);
    backoff.sleep();
  }
}

Json to_json(const TaskResult& r) {
  Json j{{"id", r.id},
         {"pid", r.pid},
         {"wall_seconds", r.wall_seconds},
         {"cpu_seconds", r.cpu_seconds},
         {"stopped", r.stopped},
         {"start_error", r.start_error}};
  if (r.exit_status) j["exit_status"] = *r.exit_status;
  if (r.signal) j["signal"] = *r.signal;
  if (r.remote_read) {
    j["remote_read"] = {{"error", r.remote_read->error}};
    if (r.remote_read->sha256) j["remote_read"]["sha256"] = *r.remote_read->sha256;
  }
  return j;
}

TaskResult task_result_of(const Json& j) {
  TaskResult r;
  r.id = j.at("id").get<std::string>();
  r.pid = j.at("pid").get<std::int64_t>();
  r.wall_seconds = j.at("wall_seconds").get<double>();
  r.cpu_seconds = j.at("cpu_seconds").get<double>();
  r.stopped = j.at("stopped").get<bool>();
  r.start_error = j.at("start_error").get<std::string>();
  if (j.contains("exit_status")) r.exit_status = j.at("exit_status").get<int>();
  if (j.contains("signal")) r.signal = j.at("signal").get<int>();
  if (j.contains("remote_read")) {
    const Json& remote = j.at("remote_read");
    RemoteRead read;
    read.error = remote.at("error").get<std::string>();
    if (remote.contains("sha256")) read.sha256 = remote.at("sha256").get<std::string>();
    r.remote_read = std::move(read);
  }
  return r;
}

std::string where_of(int rank, const std::string& host) {
  return "rank " + std::to_string(rank) + " on " + host;
}

RemoteRead read_here(const std::filesystem::path& file) {
  RemoteRead read;
  try {
    read.sha256 = json::sha256_file_hex(file.string());
  } catch (const std::runtime_error& e) {
    read.error = e.what();
  }
  return read;
}

}  // namespace

MpiWorld::MpiWorld() {
  int provided = 0;
  check(MPI_Init_thread(nullptr, nullptr, MPI_THREAD_SINGLE, &provided), "MPI_Init_thread");
  // Errors come back as codes (thrown as MpiError) instead of aborting inside the MPI library,
  // so that rank 0 can still unwind; a dead rank ends the job through the runtime either way.
  MPI_Comm_set_errhandler(MPI_COMM_WORLD, MPI_ERRORS_RETURN);
  MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
  MPI_Comm_size(MPI_COMM_WORLD, &size_);
  char name[MPI_MAX_PROCESSOR_NAME];
  int length = 0;
  MPI_Get_processor_name(name, &length);
  host_.assign(name, static_cast<std::size_t>(length));
}

MpiWorld::~MpiWorld() {
  if (rank_ == kRoot) {
    try {
      shutdown_workers();
    } catch (const std::exception&) {
      // The job is going down; MPI_Finalize (or the runtime) ends the rest.
    }
  }
  MPI_Finalize();
}

void MpiWorld::shutdown_workers() {
  if (rank_ != kRoot || workers_shut_down_) return;
  workers_shut_down_ = true;
  for (int worker = 1; worker < size_; ++worker) send(worker, kTagShutdown, Json::object());
  // Whatever they still had to say (a started or a result in flight) comes before their bye.
  for (int worker = 1; worker < size_; ++worker) {
    while (receive(worker, MPI_ANY_TAG).tag != kTagBye) {
    }
  }
}

MpiExecutor::MpiExecutor(MpiWorld& world) : world_(world) {
  if (world.rank() != kRoot)
    throw std::logic_error("MpiExecutor on rank " + std::to_string(world.rank()));
  if (world.size() < 2) throw std::invalid_argument("MpiExecutor needs at least one worker rank");
}

MpiExecutor::~MpiExecutor() {
  try {
    world_.shutdown_workers();
  } catch (const std::exception&) {
  }
}

std::int64_t MpiExecutor::start(const Task& task) {
  if (task.argv.empty()) throw std::invalid_argument("task " + task.id + " has no argv");
  int worker = 1;
  while (worker < world_.size() && busy_.count(worker) > 0) ++worker;
  if (worker >= world_.size()) {
    throw std::logic_error("MpiExecutor::start with all " + std::to_string(slots()) +
                           " worker ranks busy");
  }
  send(worker, kTagTask,
       {{"id", task.id},
        {"argv", task.argv},
        {"log_file", task.log_file.string()},
        {"result_file", task.result_file.string()}});
  busy_[worker] = Busy{task.id, false};
  const Message started = receive(worker, kTagStarted);
  return started.body.at("pid").get<std::int64_t>();
}

std::vector<TaskResult> MpiExecutor::wait(std::chrono::milliseconds timeout) {
  std::vector<TaskResult> out;
  const auto until = Clock::now() + timeout;
  Backoff backoff(std::chrono::milliseconds(20));
  for (;;) {
    while (auto m = try_receive(MPI_ANY_SOURCE, kTagResult)) {
      TaskResult r = task_result_of(m->body);
      r.where = where_of(m->source, m->body.at("host").get<std::string>());
      busy_.erase(m->source);
      out.push_back(std::move(r));
    }
    if (!out.empty() || busy_.empty()) return out;
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(until - Clock::now());
    if (left.count() <= 0) return out;
    if (!backoff.sleep(left)) return out;  // a signal: the runner looks at it
  }
}

void MpiExecutor::stop_all(std::chrono::milliseconds grace) {
  for (auto& [worker, busy] : busy_) {
    if (busy.stop_sent) continue;
    busy.stop_sent = true;
    send(worker, kTagStop, {{"grace_ms", grace.count()}});
  }
}

namespace {

void serve(MpiWorld& world) {
  struct sigaction ignore {};
  ignore.sa_handler = SIG_IGN;
  sigemptyset(&ignore.sa_mask);
  ::sigaction(SIGINT, &ignore, nullptr);
  ::sigaction(SIGTERM, &ignore, nullptr);

  LocalPool pool(1);
  std::optional<Task> current;
  Backoff idle(std::chrono::milliseconds(20));
  for (;;) {
    if (current) {
      // The pool's poll on the child's pidfd is the sleep; rank 0's messages wait that long.
      std::vector<TaskResult> ended = pool.wait(std::chrono::milliseconds(20));
      if (!ended.empty()) {
        TaskResult r = std::move(ended.front());
        if (!current->result_file.empty()) r.remote_read = read_here(current->result_file);
        Json body = to_json(r);
        body["host"] = world.host();
        send(kRoot, kTagResult, body);
        current.reset();
        idle.reset();
      }
    }
    std::optional<Message> m = try_receive(kRoot, MPI_ANY_TAG);
    if (!m) {
      if (!current) idle.sleep();
      continue;
    }
    switch (m->tag) {
      case kTagTask: {
        if (current) throw MpiError("rank 0 sent a task to a busy worker");
        Task task;
        task.id = m->body.at("id").get<std::string>();
        task.argv = m->body.at("argv").get<std::vector<std::string>>();
        task.log_file = m->body.at("log_file").get<std::string>();
        task.result_file = m->body.at("result_file").get<std::string>();
        std::int64_t pid = 0;
        try {
          pid = pool.start(task);
          current = std::move(task);
        } catch (const std::exception& e) {
          // As a local child that cannot be executed: status 127 with the reason.
          TaskResult r;
          r.id = task.id;
          r.exit_status = 127;
          r.start_error = std::string("cannot start on ") + world.host() + ": " + e.what();
          send(kRoot, kTagStarted, {{"id", task.id}, {"pid", 0}});
          Json body = to_json(r);
          body["host"] = world.host();
          send(kRoot, kTagResult, body);
          break;
        }
        send(kRoot, kTagStarted, {{"id", current->id}, {"pid", pid}});
        break;
      }
      case kTagStop:
        pool.stop_all(std::chrono::milliseconds(m->body.at("grace_ms").get<std::int64_t>()));
        break;
      case kTagShutdown:
        // LocalPool's destructor kills and collects what still runs (after the loop).
        send(kRoot, kTagBye, Json::object());
        return;
      default:
        throw MpiError("unexpected message tag " + std::to_string(m->tag) + " from rank 0");
    }
  }
}

}  // namespace

void serve_tasks(MpiWorld& world) {
  try {
    serve(world);
  } catch (const std::exception& e) {
    // Leaving alone would leave rank 0 waiting for this rank for ever; the store stays
    // consistent (rank 0's running jobs are re-queued by the next run).
    std::fprintf(stderr, "tetragel: %s: %s; aborting the MPI job\n",
                 where_of(world.rank(), world.host()).c_str(), e.what());
    MPI_Abort(MPI_COMM_WORLD, 1);
  }
}

}  // namespace tetragel::exec
