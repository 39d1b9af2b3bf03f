#include "copterhealth/io/json_input.hpp"

#include <algorithm>
#include <set>
#include <vector>

#include "copterhealth/core/error.hpp"

namespace copterhealth::io {

using nlohmann::json;

namespace {

/// nlohmann::json keeps the last of repeated keys silently; a repeated key is almost always a
/// pasting mistake, so it is refused while parsing.
class RepeatedKeyGuard {
 public:
  explicit RepeatedKeyGuard(const std::string& source) : source_(source) {}
  bool operator()(int, json::parse_event_t event, json& parsed) {
    switch (event) {
      case json::parse_event_t::object_start: keys_.emplace_back(); break;
      case json::parse_event_t::object_end: keys_.pop_back(); break;
      case json::parse_event_t::key:
        if (!keys_.back().insert(parsed.get<std::string>()).second)
          throw InputError(source_, 0, parsed.get<std::string>(), "repeated key");
        break;
      default: break;
    }
    return true;
  }

 private:
  const std::string& source_;
  std::vector<std::set<std::string>> keys_;
};

}  // namespace

json parse_json_document(std::string_view text, const std::string& source) {
  try {
    return json::parse(text, RepeatedKeyGuard(source));
  } catch (const json::parse_error& error) {
    // error.byte counts the bytes read, the offending one included; the line is 1 + the
    // newlines before it.
    const std::size_t before = std::min<std::size_t>(error.byte, text.size() + 1) - (error.byte > 0 ? 1 : 0);
    const long line = 1 + std::count(text.begin(), text.begin() + static_cast<std::ptrdiff_t>(before), '\n');
    std::string detail = error.what();
    if (const auto colon = detail.find(": "); colon != std::string::npos) detail.erase(0, colon + 2);
    throw InputError(source, line, "", "JSON syntax error at byte " + std::to_string(error.byte) + ": " + detail);
  } catch (const json::out_of_range& error) {  // a literal too large for a double, e.g. 1e999
    std::string detail = error.what();
    if (const auto bracket = detail.find("] "); bracket != std::string::npos) detail.erase(0, bracket + 2);
    throw InputError(source, 0, "", "JSON " + detail);
  }
}

}  // namespace copterhealth::io
