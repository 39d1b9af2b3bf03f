// Strict JSON input shared by the readers of model.json and mixture.json: syntax errors with
// line and byte offset, repeated keys and out-of-range numbers refused as InputError.
#pragma once

#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

namespace copterhealth::io {

/// Parse `text` (from `source`, named in messages) as one JSON document.
nlohmann::json parse_json_document(std::string_view text, const std::string& source);

}  // namespace copterhealth::io
