#pragma once
// Where solver processes run. The campaign runner (runner.h) hands an Executor one task per
// realisation and collects how each ended; it does not know whether the process is a child of
// this one (LocalPool) or runs on another node (MpiExecutor, mpi_executor.h: start() sends the
// task to an idle rank, wait() collects the ranks' reports).
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace tetragel::exec {

struct Task {
  std::string id;                 // the runner's handle (one per attempt)
  std::vector<std::string> argv;  // argv[0] is the executable's path
  // The process's stdout and stderr go here (truncated at start).
  std::filesystem::path log_file;
  // The file the process is expected to write (empty: none). Executors whose processes run on
  // another host read its checksum there (TaskResult::remote_read).
  std::filesystem::path result_file;
};

// What the host that ran a task read of its result file after the process ended.
struct RemoteRead {
  std::optional<std::string> sha256;  // lower-case hex; unset when the file could not be read
  std::string error;                  // why it could not
};

struct TaskResult {
  std::string id;
  std::int64_t pid = 0;
  std::optional<int> exit_status;  // set when the process exited
  std::optional<int> signal;       // set when a signal ended it
  double wall_seconds = 0.0;       // from start() to the end
  double cpu_seconds = 0.0;        // user + system time of the process
  // True when the process was ended by stop_all() rather than on its own.
  bool stopped = false;
  // A task that could not be started at all (exec failed) ends with exit status 127 and this.
  std::string start_error;
  // Where the process ran, for the log (e.g. "rank 3 on node17"); empty for a local child.
  std::string where;
  // Set by executors whose processes run on another host (MPI) for tasks with a result_file:
  // the runner records a result only if it reads the same bytes there.
  std::optional<RemoteRead> remote_read;
};

class Executor {
 public:
  virtual ~Executor() = default;
  // How many tasks may run at once, and how many run now.
  virtual std::size_t slots() const = 0;
  virtual std::size_t running() const = 0;
  // Starts a task; requires running() < slots(). Returns the process id (for the record).
  virtual std::int64_t start(const Task& task) = 0;
  // Waits until at least one task ended or `timeout` passed (or a signal arrived), and returns
  // the tasks that ended, if any.
  virtual std::vector<TaskResult> wait(std::chrono::milliseconds timeout) = 0;
  // Asks every running task to end (SIGTERM for local processes, then SIGKILL after `grace`);
  // their results, marked stopped, come out of later wait() calls.
  virtual void stop_all(std::chrono::milliseconds grace) = 0;
};

}  // namespace tetragel::exec
