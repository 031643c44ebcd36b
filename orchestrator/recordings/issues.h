#pragma once
// Problems found while validating a recording set. Import collects every problem of every file
// before deciding, so that one run tells the user everything that is wrong.
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace tetragel::recordings {

struct Issue {
  std::string file;           // as the user named it (folder-relative for a set)
  std::optional<int> line;    // 1-based
  std::optional<int> column;  // 1-based field number in a CSV, character column in JSON
  std::string message;
};

// "file:line:column: message", leaving out what is unknown.
std::string format_issue(const Issue& issue);
// One issue per line.
std::string format_issues(const std::vector<Issue>& issues);

// Thrown when input is invalid; carries every problem found. The CLI maps it to exit code 2.
class InvalidInput : public std::runtime_error {
 public:
  explicit InvalidInput(std::vector<Issue> issues);
  explicit InvalidInput(const std::string& message);
  const std::vector<Issue>& issues() const { return issues_; }

 private:
  std::vector<Issue> issues_;
};

}  // namespace tetragel::recordings
