#include "orchestrator/exec/local_pool.h"

#include <fcntl.h>
#include <poll.h>
#include <pthread.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <thread>

namespace tetragel::exec {
namespace {

using Clock = std::chrono::steady_clock;

int open_pidfd(pid_t pid) {
#ifdef SYS_pidfd_open
  const long fd = ::syscall(SYS_pidfd_open, pid, 0);
  return fd >= 0 ? static_cast<int>(fd) : -1;
#else
  (void)pid;
  return -1;
#endif
}

double seconds_of(const timeval& t) {
  return static_cast<double>(t.tv_sec) + 1e-6 * static_cast<double>(t.tv_usec);
}

// The child of vfork(): it borrows the parent's memory and stack until execv, so it only makes
// system calls on data the parent prepared (no allocation, no stdio, no return). vfork rather
// than fork: copying the orchestrator's page tables and then taking copy-on-write faults in it
// cost more than all the rest of a job's bookkeeping (several ms per job on a virtual machine).
[[noreturn]] void exec_child(pid_t parent, const char* log_file, char* const* argv) {
  // Die with the orchestrator; if it already died before this line, its pid is no longer our
  // parent and the signal would never come.
  ::prctl(PR_SET_PDEATHSIG, SIGKILL);
  if (::getppid() != parent) ::_exit(127);
  ::setpgid(0, 0);
  struct sigaction defaults {};
  defaults.sa_handler = SIG_DFL;
  sigemptyset(&defaults.sa_mask);
  for (int sig : {SIGINT, SIGTERM, SIGHUP, SIGQUIT, SIGPIPE, SIGCHLD}) {
    ::sigaction(sig, &defaults, nullptr);
  }
  sigset_t none;
  sigemptyset(&none);
  ::sigprocmask(SIG_SETMASK, &none, nullptr);
  const int log = ::open(log_file, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (log < 0) ::_exit(127);
  ::dup2(log, STDOUT_FILENO);
  ::dup2(log, STDERR_FILENO);
  const int in = ::open("/dev/null", O_RDONLY | O_CLOEXEC);
  if (in >= 0) ::dup2(in, STDIN_FILENO);
  ::execv(argv[0], argv);
  constexpr char kMessage[] = "tetragel: cannot execute ";
  [[maybe_unused]] auto w1 = ::write(STDERR_FILENO, kMessage, sizeof kMessage - 1);
  [[maybe_unused]] auto w2 = ::write(STDERR_FILENO, argv[0], std::strlen(argv[0]));
  [[maybe_unused]] auto w3 = ::write(STDERR_FILENO, "\n", 1);
  ::_exit(127);
}

}  // namespace

LocalPool::LocalPool(std::size_t slots) : slots_(std::max<std::size_t>(slots, 1)) {}

LocalPool::~LocalPool() {
  for (auto& [pid, child] : children_) {
    ::kill(-pid, SIGKILL);
    ::kill(pid, SIGKILL);
    ::waitpid(pid, nullptr, 0);
    if (child.pidfd >= 0) ::close(child.pidfd);
  }
}

std::size_t LocalPool::default_slots() { return std::max(1u, std::thread::hardware_concurrency()); }

std::int64_t LocalPool::start(const Task& task) {
  if (children_.size() >= slots_) {
    throw std::logic_error("LocalPool::start with all " + std::to_string(slots_) + " slots busy");
  }
  if (task.argv.empty()) throw std::invalid_argument("task " + task.id + " has no argv");
  std::vector<char*> argv;
  for (const std::string& arg : task.argv) argv.push_back(const_cast<char*>(arg.c_str()));
  argv.push_back(nullptr);
  const std::string log = task.log_file.string();
  const pid_t parent = ::getpid();

  // Signals stay blocked across vfork so that the child cannot run the orchestrator's handlers
  // (on the shared memory) before it has reset them.
  sigset_t all, previous;
  sigfillset(&all);
  ::pthread_sigmask(SIG_SETMASK, &all, &previous);
  const pid_t pid = ::vfork();
  if (pid == 0) exec_child(parent, log.c_str(), argv.data());
  const int fork_errno = errno;
  ::pthread_sigmask(SIG_SETMASK, &previous, nullptr);
  if (pid < 0) {
    throw std::runtime_error("cannot start " + task.argv[0] +
                             ": vfork: " + std::strerror(fork_errno));
  }
  // Also here, so that the group exists before stop_all() can signal it (EACCES once the child
  // has exec'd is harmless: it did it itself).
  ::setpgid(pid, pid);
  Child child;
  child.id = task.id;
  child.pidfd = open_pidfd(pid);
  child.started = Clock::now();
  children_.emplace(pid, child);
  return pid;
}

bool LocalPool::collect(int pid, Child& child, std::vector<TaskResult>& out) {
  int status = 0;
  struct rusage usage {};
  const pid_t r = ::wait4(pid, &status, WNOHANG, &usage);
  if (r == 0) return false;
  TaskResult result;
  result.id = child.id;
  result.pid = pid;
  result.stopped = child.stopped;
  result.wall_seconds = std::chrono::duration<double>(Clock::now() - child.started).count();
  if (r < 0) {
    // Collected by someone else (a SIGCHLD handler of the embedding program): how it ended is
    // unknown, which the runner treats as a failure.
    result.start_error = std::string("lost track of process: ") + std::strerror(errno);
  } else {
    if (WIFEXITED(status)) result.exit_status = WEXITSTATUS(status);
    if (WIFSIGNALED(status)) result.signal = WTERMSIG(status);
    result.cpu_seconds = seconds_of(usage.ru_utime) + seconds_of(usage.ru_stime);
  }
  if (child.pidfd >= 0) ::close(child.pidfd);
  out.push_back(std::move(result));
  return true;
}

void LocalPool::escalate() {
  const auto now = Clock::now();
  for (auto& [pid, child] : children_) {
    if (child.stopped && now >= child.kill_at) {
      ::kill(-pid, SIGKILL);
      ::kill(pid, SIGKILL);
    }
  }
}

std::vector<TaskResult> LocalPool::wait(std::chrono::milliseconds timeout) {
  std::vector<TaskResult> out;
  auto sweep = [&] {
    for (auto it = children_.begin(); it != children_.end();) {
      it = collect(it->first, it->second, out) ? children_.erase(it) : std::next(it);
    }
  };
  escalate();
  sweep();
  if (!out.empty() || children_.empty()) return out;

  std::vector<pollfd> fds;
  bool unpollable = false;
  auto until = Clock::now() + timeout;
  for (const auto& [pid, child] : children_) {
    if (child.pidfd >= 0) {
      fds.push_back({child.pidfd, POLLIN, 0});
    } else {
      unpollable = true;
    }
    if (child.stopped) until = std::min(until, child.kill_at);
  }
  auto wait_ms = std::chrono::duration_cast<std::chrono::milliseconds>(until - Clock::now());
  // Without pidfds the children are polled every 5 ms.
  if (unpollable) wait_ms = std::min(wait_ms, std::chrono::milliseconds(5));
  const int ms = static_cast<int>(std::max<std::int64_t>(0, wait_ms.count()));
  ::poll(fds.data(), fds.size(), ms);  // EINTR (a signal) just returns early
  escalate();
  sweep();
  return out;
}

void LocalPool::stop_all(std::chrono::milliseconds grace) {
  const auto kill_at = Clock::now() + grace;
  for (auto& [pid, child] : children_) {
    if (child.stopped) continue;
    child.stopped = true;
    child.kill_at = kill_at;
    ::kill(-pid, SIGTERM);
    ::kill(pid, SIGTERM);
  }
}

}  // namespace tetragel::exec
