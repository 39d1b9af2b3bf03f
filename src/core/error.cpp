#include "copterhealth/core/error.hpp"

namespace copterhealth {
namespace {

std::string compose(const std::string& file, long line, const std::string& field,
                    const std::string& message) {
  std::string text;
  if (!file.empty()) {
    text += file;
    if (line > 0) {
      text += ':';
      text += std::to_string(line);
    }
    text += ": ";
  }
  if (!field.empty()) text += field + ": ";
  return text + message;
}

}  // namespace

InputError::InputError(std::string file, long line, std::string field, const std::string& message)
    : std::runtime_error(compose(file, line, field, message)),
      file_(std::move(file)),
      line_(line),
      field_(std::move(field)) {}

InputError::InputError(const std::string& message) : std::runtime_error(message) {}

}  // namespace copterhealth
