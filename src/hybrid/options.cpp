#include "copterhealth/hybrid/options.hpp"

#include <array>
#include <utility>

namespace copterhealth::hybrid {
namespace {

constexpr std::array<std::pair<ObservationPolicy, std::string_view>, 3> kPolicies = {{
    {ObservationPolicy::drop, "drop"},
    {ObservationPolicy::inflate, "inflate"},
    {ObservationPolicy::discard, "discard"},
}};
constexpr std::array<std::pair<CovarianceSetting, std::string_view>, 3> kSettings = {{
    {CovarianceSetting::mixed, "mixed"},
    {CovarianceSetting::own, "own"},
    {CovarianceSetting::mixed_no_spread, "mixed-no-spread"},
}};
constexpr std::array<std::pair<TransitionUpdate, std::string_view>, 2> kUpdates = {{
    {TransitionUpdate::none, "none"},
    {TransitionUpdate::relabel, "relabel"},
}};

template <class Enum, std::size_t N>
std::string_view name_of(const std::array<std::pair<Enum, std::string_view>, N>& table, Enum value) {
  for (const auto& [entry, name] : table)
    if (entry == value) return name;
  return "?";
}

template <class Enum, std::size_t N>
bool value_of(const std::array<std::pair<Enum, std::string_view>, N>& table, std::string_view text,
              Enum& value) {
  for (const auto& [entry, name] : table)
    if (name == text) {
      value = entry;
      return true;
    }
  return false;
}

}  // namespace

std::string_view to_string(ObservationPolicy policy) { return name_of(kPolicies, policy); }
std::string_view to_string(CovarianceSetting setting) { return name_of(kSettings, setting); }
std::string_view to_string(TransitionUpdate update) { return name_of(kUpdates, update); }
bool parse(std::string_view text, ObservationPolicy& policy) { return value_of(kPolicies, text, policy); }
bool parse(std::string_view text, CovarianceSetting& setting) { return value_of(kSettings, text, setting); }
bool parse(std::string_view text, TransitionUpdate& update) { return value_of(kUpdates, text, update); }

}  // namespace copterhealth::hybrid
