#pragma once
// Solver processes as children of this process, at most `slots` at a time.
//
// Each child runs in its own process group (a Ctrl-C on the terminal reaches the orchestrator
// only, which decides whether the solvers finish or stop) and is killed by the kernel when the
// orchestrator dies, even by SIGKILL (PR_SET_PDEATHSIG): a solver whose orchestrator is gone
// would otherwise keep writing a result that nobody records, and race the attempt that replaces
// it. Ends are detected through pidfds (poll), without a SIGCHLD handler.
#include <chrono>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "orchestrator/exec/executor.h"

namespace tetragel::exec {

class LocalPool : public Executor {
 public:
  explicit LocalPool(std::size_t slots);
  // Kills (SIGKILL) and collects whatever still runs.
  ~LocalPool() override;
  LocalPool(const LocalPool&) = delete;
  LocalPool& operator=(const LocalPool&) = delete;

  std::size_t slots() const override { return slots_; }
  std::size_t running() const override { return children_.size(); }
  std::int64_t start(const Task& task) override;
  std::vector<TaskResult> wait(std::chrono::milliseconds timeout) override;
  void stop_all(std::chrono::milliseconds grace) override;

  // One per core (std::thread::hardware_concurrency, at least 1).
  static std::size_t default_slots();

 private:
  struct Child {
    std::string id;
    int pidfd = -1;  // -1 when the kernel has no pidfd_open: polled instead
    std::chrono::steady_clock::time_point started;
    bool stopped = false;
    std::chrono::steady_clock::time_point kill_at;
  };
  // Collects `pid` if it has ended; appends its result.
  bool collect(int pid, Child& child, std::vector<TaskResult>& out);
  void escalate();

  std::size_t slots_;
  std::map<int, Child> children_;  // by pid
};

}  // namespace tetragel::exec
