#include "orchestrator/recordings/recording.h"

#include <stdexcept>
#include <string>

#include "orchestrator/recordings/issues.h"

namespace tetragel::recordings {

void Samples::reserve(std::size_t n) {
  time_s.reserve(n);
  displacement_mm.reserve(n);
  force_n.reserve(n);
}

void Samples::push_back(double time, double displacement, double force) {
  time_s.push_back(time);
  displacement_mm.push_back(displacement);
  force_n.push_back(force);
}

std::string_view to_string(ProtocolKind kind) {
  switch (kind) {
    case ProtocolKind::kMonotonic:
      return "monotonic";
    case ProtocolKind::kCyclic:
      return "cyclic";
    case ProtocolKind::kRelaxation:
      return "relaxation";
  }
  return "monotonic";
}

ProtocolKind protocol_kind_from_string(std::string_view text) {
  if (text == "monotonic") return ProtocolKind::kMonotonic;
  if (text == "cyclic") return ProtocolKind::kCyclic;
  if (text == "relaxation") return ProtocolKind::kRelaxation;
  throw std::invalid_argument("unknown protocol '" + std::string(text) +
                              "' (monotonic, cyclic, relaxation)");
}

std::string_view to_string(DisplacementKind kind) {
  return kind == DisplacementKind::kTravel ? "travel" : "height";
}

DisplacementKind displacement_kind_from_string(std::string_view text) {
  if (text == "travel") return DisplacementKind::kTravel;
  if (text == "height") return DisplacementKind::kHeight;
  throw std::invalid_argument("unknown displacement kind '" + std::string(text) +
                              "' (travel, height)");
}

// ---------------------------------------------------------------------------------------------
std::string format_issue(const Issue& issue) {
  if (issue.file.empty()) return issue.message;
  std::string out = issue.file;
  if (issue.line) {
    out += ':';
    out += std::to_string(*issue.line);
    if (issue.column) {
      out += ':';
      out += std::to_string(*issue.column);
    }
  }
  out += ": ";
  out += issue.message;
  return out;
}

std::string format_issues(const std::vector<Issue>& issues) {
  std::string out;
  for (const Issue& issue : issues) {
    out += format_issue(issue);
    out += '\n';
  }
  return out;
}

namespace {
std::string summary(const std::vector<Issue>& issues) {
  if (issues.empty()) return "invalid input";
  std::string out = format_issues(issues);
  if (!out.empty() && out.back() == '\n') out.pop_back();
  return out;
}
}  // namespace

InvalidInput::InvalidInput(std::vector<Issue> issues)
    : std::runtime_error(summary(issues)), issues_(std::move(issues)) {}

InvalidInput::InvalidInput(const std::string& message)
    : std::runtime_error(message), issues_{Issue{"", std::nullopt, std::nullopt, message}} {}

}  // namespace tetragel::recordings
