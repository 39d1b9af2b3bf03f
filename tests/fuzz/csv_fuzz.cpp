// libFuzzer target: the generic CSV reader (io/csv_reader.hpp) and the z.csv reader of the `imm`
// verb (io/linear_model_json.hpp, parse_measurement_csv) on the same bytes.
#include <algorithm>
#include <cmath>
#include <sstream>

#include "copterhealth/core/error.hpp"
#include "copterhealth/io/csv_reader.hpp"
#include "copterhealth/io/linear_model_json.hpp"
#include "fuzz_support.hpp"

void copterhealth::fuzz::csv(std::string_view text) {
  try {
    std::istringstream in{std::string(text)};
    io::CsvReader reader(in, "fuzz.csv", {"anomaly"});
    const auto columns = static_cast<int>(reader.columns().size());
    while (reader.next()) {
      for (int i = 0; i < columns; ++i) {
        if (reader.columns()[static_cast<std::size_t>(i)] == "anomaly") (void)reader.text(i);
        else check(!std::isinf(reader.number(i)), "a cell reads as infinity");
      }
      check(reader.line() >= reader.rows_read() + 1, "a row before its line");
    }
  } catch (const InputError&) {
  }
  // z.csv wants k plus one column per measurement: take the width from the header.
  const auto first_line = text.substr(0, text.find('\n'));
  const int commas = static_cast<int>(std::count(first_line.begin(), first_line.end(), ','));
  try {
    const auto series = io::parse_measurement_csv(text, "fuzz-z.csv", std::max(commas, 1));
    check(series.steps.size() == series.values.size(), "steps and values differ in length");
    for (const auto& z : series.values) check(z.size() == std::max(commas, 1), "a row of the wrong width");
  } catch (const InputError&) {
  }
}

COPTERHEALTH_FUZZ_ENTRY(copterhealth::fuzz::csv)
