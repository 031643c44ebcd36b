#pragma once
// Solver processes on the ranks of an MPI job (`mpirun -n N tetragel run --mpi ...`,
// docs/cluster.md).
//
// Rank 0 runs the campaign (runner.h) with an MpiExecutor: its slots are the N - 1 worker ranks,
// start() hands a task to an idle one, wait() collects their reports. Rank 0 is the only process
// that opens the store. Every other rank runs serve_tasks(): it receives one task at a time, runs
// it as one child process (a LocalPool of one slot: own process group, killed with the rank,
// PR_SET_PDEATHSIG), reads the SHA-256 of the result file the task names on its own host and
// reports how the process ended together with that checksum and its host; rank 0 checks the
// checksum against its own read of the (shared) results directory before it records a result.
//
// Messages are small JSON texts, one per MPI message, on MPI_COMM_WORLD:
//   rank 0 -> worker   task {id, argv, log_file, result_file}
//                      stop {grace_ms}          stop the running process (SIGTERM, then SIGKILL)
//                      shutdown                 kill what runs, answer `bye`, leave serve_tasks
//   worker -> rank 0   started {id, pid}        answer to every task (pid 0: could not start)
//                      result {...}             how the task's process ended
//                      bye
// Everything waits by polling (MPI_Iprobe and short sleeps), never in a blocking MPI call, so
// that an idle rank costs no CPU and rank 0's heartbeats and signal handling keep going.
//
// Signals: mpirun passes SIGTERM/SIGINT on to every rank as SIGTERM. Workers ignore it; rank 0's
// runner stops the solvers with `stop` messages and re-queues their jobs, so a cancelled or
// timed-out job leaves nothing running. A rank that dies (killed, node lost) ends the whole MPI
// job: Open MPI 4.1's runtime sends the others SIGTERM (handled as above) and then SIGKILL; the
// dead rank's job stays `running` under rank 0's process in the store and the next `tetragel run`
// of the campaign (MPI or local) re-queues it (owner gone on this host, or heartbeat too old
// elsewhere). Measured and tested in tests/integration/orch_mpi_test.cpp; docs/cluster.md.
#include <chrono>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "orchestrator/exec/executor.h"

namespace tetragel::exec {

// MPI_Init for the lifetime of the object, MPI_Finalize after it. On rank 0 the destructor first
// shuts the workers down (if no MpiExecutor did), so that an error on rank 0 ends every rank.
class MpiWorld {
 public:
  MpiWorld();
  ~MpiWorld();
  MpiWorld(const MpiWorld&) = delete;
  MpiWorld& operator=(const MpiWorld&) = delete;

  int rank() const { return rank_; }
  int size() const { return size_; }
  const std::string& host() const { return host_; }

  // Rank 0: tells every worker rank to leave serve_tasks() (killing what it runs) and waits for
  // their answers. Idempotent.
  void shutdown_workers();

 private:
  int rank_ = 0;
  int size_ = 1;
  std::string host_;
  bool workers_shut_down_ = false;
};

// Rank 0's view of the worker ranks. One task per worker at a time.
class MpiExecutor : public Executor {
 public:
  // Requires world.rank() == 0 and world.size() >= 2.
  explicit MpiExecutor(MpiWorld& world);
  // Shuts the workers down: what still runs is killed.
  ~MpiExecutor() override;
  MpiExecutor(const MpiExecutor&) = delete;
  MpiExecutor& operator=(const MpiExecutor&) = delete;

  std::size_t slots() const override { return static_cast<std::size_t>(world_.size() - 1); }
  std::size_t running() const override { return busy_.size(); }
  // Sends the task to an idle worker and waits for its answer; returns the pid of the process on
  // the worker's host (0 when it could not be started: its result, exit status 127, follows).
  std::int64_t start(const Task& task) override;
  std::vector<TaskResult> wait(std::chrono::milliseconds timeout) override;
  void stop_all(std::chrono::milliseconds grace) override;

 private:
  struct Busy {
    std::string task_id;
    bool stop_sent = false;
  };
  MpiWorld& world_;
  std::map<int, Busy> busy_;  // by worker rank
};

// Ranks >= 1: runs rank 0's tasks until it sends shutdown. SIGINT and SIGTERM are ignored here
// (rank 0 decides what happens to the running solver); the solver itself gets default handlers.
void serve_tasks(MpiWorld& world);

}  // namespace tetragel::exec
