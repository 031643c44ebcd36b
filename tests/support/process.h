#pragma once
// Running the project's executables from integration tests: a child process with its stdout and
// stderr in files, its exit status as a shell reports it (128 + signal when killed).
#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace tetragel::test {

struct Exit {
  int code = -1;
  std::string out, err;
};

inline std::string read_text(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// Starts argv (argv[0] a path) with stdout and stderr to the given files; returns its pid.
inline pid_t spawn(std::vector<std::string> argv, const std::filesystem::path& out,
                   const std::filesystem::path& err) {
  std::vector<char*> args;
  for (auto& a : argv) args.push_back(a.data());
  args.push_back(nullptr);
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::dup2(::open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644), 1);
    ::dup2(::open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644), 2);
    ::execv(args[0], args.data());
    ::_exit(127);
  }
  return pid;
}

inline int wait_for(pid_t pid) {
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0) {
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

// Runs argv to its end; its output goes through dir/out.txt and dir/err.txt.
inline Exit run_in(const std::filesystem::path& dir, std::vector<std::string> argv) {
  const std::filesystem::path out = dir / "out.txt", err = dir / "err.txt";
  const int code = wait_for(spawn(std::move(argv), out, err));
  return {code, read_text(out), read_text(err)};
}

// An executable shell script dir/name running `body` (a stand-in for the solver).
inline std::filesystem::path shell_script(const std::filesystem::path& dir, const std::string& name,
                                          const std::string& body) {
  const std::filesystem::path path = dir / name;
  std::ofstream(path) << "#!/bin/sh\n" << body << "\n";
  std::filesystem::permissions(path, std::filesystem::perms::owner_all);
  return path;
}

// The live processes (not zombies, not this one) whose command line contains `text`, such as
// a test's own folder: what a run left behind.
inline std::vector<int> processes_mentioning(const std::string& text) {
  std::vector<int> out;
  for (const auto& e : std::filesystem::directory_iterator("/proc")) {
    const std::string name = e.path().filename().string();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    if (std::stoi(name) == ::getpid()) continue;
    std::string cmdline = read_text(e.path() / "cmdline");
    std::replace(cmdline.begin(), cmdline.end(), '\0', ' ');
    const std::string stat = read_text(e.path() / "stat");
    const bool zombie = stat.size() > stat.rfind(')') + 2 && stat[stat.rfind(')') + 2] == 'Z';
    if (!zombie && cmdline.find(text) != std::string::npos) out.push_back(std::stoi(name));
  }
  return out;
}

}  // namespace tetragel::test
