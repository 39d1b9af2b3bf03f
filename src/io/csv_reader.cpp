#include "copterhealth/io/csv_reader.hpp"

#include <unordered_set>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <limits>

#include "copterhealth/core/error.hpp"

namespace copterhealth::io {
namespace {

void split(const std::string& line, std::vector<std::string>& cells) {
  cells.clear();
  std::size_t begin = 0;
  while (true) {
    const std::size_t comma = line.find(',', begin);
    cells.push_back(line.substr(begin, comma == std::string::npos ? std::string::npos : comma - begin));
    if (comma == std::string::npos) break;
    begin = comma + 1;
  }
}

std::string trimmed(std::string_view text) {
  const auto first = text.find_first_not_of(" \t");
  if (first == std::string_view::npos) return {};
  const auto last = text.find_last_not_of(" \t");
  return std::string(text.substr(first, last - first + 1));
}

bool is_missing(std::string_view cell) {
  if (cell.empty()) return true;
  std::string lower(cell);
  std::transform(lower.begin(), lower.end(), lower.begin(), [](unsigned char c) { return std::tolower(c); });
  return lower == "nan";
}

}  // namespace

CsvReader::CsvReader(std::istream& in, std::string source, std::vector<std::string> text_columns)
    : in_(in), source_(std::move(source)) {
  std::string header;
  if (!read_line(header)) throw InputError(source_, 0, "", "empty file: expected a header row");
  if (header.find('\0') != std::string::npos)
    throw InputError(source_, 1, "", "binary data where a CSV header was expected");
  split(header, columns_);
  if (columns_.size() > kMaxColumns)
    throw InputError(source_, 1, "", "the header has " + std::to_string(columns_.size()) + " columns, more than the limit of " +
                                         std::to_string(kMaxColumns));
  for (auto& column : columns_) column = trimmed(column);
  std::unordered_set<std::string_view> seen;
  for (std::size_t i = 0; i < columns_.size(); ++i) {
    if (columns_[i].empty()) throw InputError(source_, 1, "column " + std::to_string(i + 1), "empty column name");
    if (!seen.insert(columns_[i]).second) throw InputError(source_, 1, columns_[i], "duplicate column");
    is_text_.push_back(std::find(text_columns.begin(), text_columns.end(), columns_[i]) != text_columns.end());
  }
  numbers_.assign(columns_.size(), std::numeric_limits<double>::quiet_NaN());
}

std::optional<int> CsvReader::find(std::string_view name) const {
  const auto it = std::find(columns_.begin(), columns_.end(), name);
  if (it == columns_.end()) return std::nullopt;
  return static_cast<int>(it - columns_.begin());
}

int CsvReader::require(std::string_view name) const {
  if (const auto index = find(name)) return *index;
  throw InputError(source_, 1, std::string(name), "required column is missing from the header");
}

bool CsvReader::read_line(std::string& line) {
  if (!std::getline(in_, line)) return false;
  ++line_;
  if (!line.empty() && line.back() == '\r') line.pop_back();
  return true;
}

bool CsvReader::next() {
  do {
    if (!read_line(buffer_)) return false;
  } while (buffer_.empty());  // blank lines (a trailing newline) are not rows
  split(buffer_, cells_);
  if (cells_.size() < columns_.size())  // named after the first column without a cell
    throw InputError(source_, line_, columns_[cells_.size()],
                     "missing: the row has " + std::to_string(cells_.size()) + " cells, the header " +
                         std::to_string(columns_.size()));
  if (cells_.size() > columns_.size())
    throw InputError(source_, line_, "column " + std::to_string(columns_.size() + 1),
                     "unexpected cell: the row has " + std::to_string(cells_.size()) + " cells, the header " +
                         std::to_string(columns_.size()));
  for (std::size_t i = 0; i < cells_.size(); ++i) {
    if (is_text_[i]) continue;
    const std::string cell = trimmed(cells_[i]);
    if (is_missing(cell)) {
      numbers_[i] = std::numeric_limits<double>::quiet_NaN();
      continue;
    }
    // from_chars takes no leading '+'; other tools write one.
    const char* begin = cell.data() + (cell.size() > 1 && cell[0] == '+' ? 1 : 0);
    double value = 0.0;
    const auto [end, error] = std::from_chars(begin, cell.data() + cell.size(), value);
    if (error != std::errc() || end != cell.data() + cell.size() || !std::isfinite(value))
      fail(static_cast<int>(i), "expected a finite number, got '" + cell.substr(0, 40) + "'");
    numbers_[i] = value;
  }
  ++rows_;
  return true;
}

void CsvReader::fail(int column, const std::string& message) const {
  throw InputError(source_, line_, columns_[static_cast<std::size_t>(column)], message);
}

}  // namespace copterhealth::io
