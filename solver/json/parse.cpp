#include "solver/json/parse.h"

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <unordered_map>

namespace tetragel::json {
namespace {

bool is_continuation_byte(char c) { return (static_cast<unsigned char>(c) & 0xC0) == 0x80; }

TextPosition position_of(std::string_view text, std::size_t offset) {
  TextPosition p;
  for (std::size_t i = 0; i < offset && i < text.size(); ++i) {
    if (text[i] == '\n') {
      ++p.line;
      p.column = 1;
    } else if (!is_continuation_byte(text[i])) {
      ++p.column;
    }
  }
  return p;
}

std::string where(const std::string& source, TextPosition p) {
  return source + ":" + std::to_string(p.line) + ":" + std::to_string(p.column);
}

// Walks text that nlohmann::json has already accepted, so it needs no error handling of its
// own beyond duplicate keys.
class PositionScanner {
 public:
  PositionScanner(std::string_view text, const std::string& source, SourceMap& map)
      : text_(text), source_(source), map_(map) {}

  void scan() {
    if (text_.substr(0, 3) == "\xEF\xBB\xBF") advance(3);
    skip_whitespace();
    value("");
  }

 private:
  void advance(std::size_t n) {
    for (std::size_t i = 0; i < n && pos_ < text_.size(); ++i, ++pos_) {
      if (text_[pos_] == '\n') {
        ++here_.line;
        here_.column = 1;
      } else if (!is_continuation_byte(text_[pos_])) {
        ++here_.column;
      }
    }
  }
  char peek() const { return pos_ < text_.size() ? text_[pos_] : '\0'; }
  void skip_whitespace() {
    while (pos_ < text_.size() &&
           (peek() == ' ' || peek() == '\t' || peek() == '\n' || peek() == '\r')) {
      advance(1);
    }
  }
  // Consumes a string token and returns its decoded value.
  std::string string_token() {
    const std::size_t start = pos_;
    advance(1);  // opening quote
    while (pos_ < text_.size() && peek() != '"') advance(peek() == '\\' ? 2 : 1);
    advance(1);  // closing quote
    return nlohmann::json::parse(text_.substr(start, pos_ - start)).get<std::string>();
  }

  void value(const std::string& pointer) {
    map_.add(pointer, here_);
    const char c = peek();
    if (c == '{') {
      object(pointer);
    } else if (c == '[') {
      array(pointer);
    } else if (c == '"') {
      string_token();
    } else {
      while (pos_ < text_.size() && std::strchr(",}] \t\r\n", peek()) == nullptr) advance(1);
    }
  }

  void object(const std::string& pointer) {
    advance(1);
    skip_whitespace();
    std::unordered_map<std::string, TextPosition> seen;
    while (peek() != '}') {
      const TextPosition key_position = here_;
      std::string key = string_token();
      if (auto [it, inserted] = seen.emplace(key, key_position); !inserted) {
        throw std::runtime_error(where(source_, key_position) + ": duplicate key \"" + key +
                                 "\" in the object at \"" + pointer + "\" (first given at line " +
                                 std::to_string(it->second.line) + ", column " +
                                 std::to_string(it->second.column) + ")");
      }
      skip_whitespace();
      advance(1);  // ':'
      skip_whitespace();
      value(pointer + "/" + escape_pointer_token(key));
      skip_whitespace();
      if (peek() == ',') {
        advance(1);
        skip_whitespace();
      }
    }
    advance(1);
  }

  void array(const std::string& pointer) {
    advance(1);
    skip_whitespace();
    for (std::size_t index = 0; peek() != ']'; ++index) {
      value(pointer + "/" + std::to_string(index));
      skip_whitespace();
      if (peek() == ',') {
        advance(1);
        skip_whitespace();
      }
    }
    advance(1);
  }

  std::string_view text_;
  const std::string& source_;
  SourceMap& map_;
  std::size_t pos_ = 0;
  TextPosition here_;
};

// nlohmann's message starts with "[json.exception.parse_error.101] parse error at line 1,
// column 2: "; the position is printed by us in the usual compiler form instead.
std::string strip_nlohmann_prefix(const std::string& what) {
  const std::size_t column = what.find("column ");
  if (column != std::string::npos) {
    const std::size_t colon = what.find(": ", column);
    if (colon != std::string::npos) return what.substr(colon + 2);
  }
  const std::size_t bracket = what.find("] ");
  return bracket == std::string::npos ? what : what.substr(bracket + 2);
}

}  // namespace

void SourceMap::add(std::string pointer, TextPosition position) {
  positions_.insert_or_assign(std::move(pointer), position);
}

std::optional<TextPosition> SourceMap::locate(const std::string& pointer) const {
  std::string p = pointer;
  while (true) {
    if (auto it = positions_.find(p); it != positions_.end()) return it->second;
    if (p.empty()) return std::nullopt;
    p.erase(p.rfind('/'));
  }
}

std::string escape_pointer_token(std::string_view key) {
  std::string out;
  out.reserve(key.size());
  for (char c : key) {
    if (c == '~') {
      out += "~0";
    } else if (c == '/') {
      out += "~1";
    } else {
      out += c;
    }
  }
  return out;
}

Document parse_document(std::string_view text, const std::string& source) {
  Document doc;
  doc.source = source;
  try {
    doc.value = nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    // e.byte counts from 1 and points at the character that broke the parse.
    const std::size_t offset = e.byte > 0 ? e.byte - 1 : 0;
    throw std::runtime_error(where(source, position_of(text, offset)) + ": " +
                             strip_nlohmann_prefix(e.what()));
  } catch (const nlohmann::json::out_of_range& e) {
    // A number too large for a double ("number overflow parsing '1e999'"): nlohmann gives no
    // position, but parsing is left to right, so the literal's first occurrence is where it
    // stopped.
    const std::string what = e.what();
    std::size_t offset = 0;
    const std::size_t open = what.find('\'');
    const std::size_t close = open == std::string::npos ? open : what.find('\'', open + 1);
    if (close != std::string::npos) {
      const std::size_t at = text.find(what.substr(open + 1, close - open - 1));
      if (at != std::string_view::npos) offset = at;
    }
    throw std::runtime_error(where(source, position_of(text, offset)) + ": " +
                             strip_nlohmann_prefix(what) + " (beyond the range of a double)");
  }
  PositionScanner(text, source, doc.positions).scan();
  return doc;
}

Document load_document(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot open: " + std::strerror(errno));
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw std::runtime_error(path + ": read error");
  return parse_document(text.str(), path);
}

nlohmann::json parse_file(const std::string& path) { return load_document(path).value; }

}  // namespace tetragel::json
