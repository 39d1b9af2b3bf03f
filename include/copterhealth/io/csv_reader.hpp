// A streaming reader of numeric CSV with a header row. Every refusal is an InputError naming
// the file, the line and the column: a short or long row, a non-numeric cell, an empty file.
// An empty cell or `nan` (any case) is a missing value and reads as NaN: not an error.
#pragma once

#include <cstddef>
#include <istream>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace copterhealth::io {

class CsvReader {
 public:
  /// The most columns a header may have (ours have at most a few dozen).
  static constexpr std::size_t kMaxColumns = 4096;

  /// Reads the header at once. Columns named in `text_columns` are kept as text, not parsed.
  CsvReader(std::istream& in, std::string source, std::vector<std::string> text_columns = {});

  const std::vector<std::string>& columns() const { return columns_; }
  std::optional<int> find(std::string_view name) const;
  /// The index of a column that must be there; InputError naming it otherwise.
  int require(std::string_view name) const;

  /// Read the next row; false at the end of the input.
  bool next();
  /// The value of a numeric column in the current row; NaN when missing.
  double number(int column) const { return numbers_[static_cast<std::size_t>(column)]; }
  std::string_view text(int column) const { return cells_[static_cast<std::size_t>(column)]; }
  /// 1-based line of the current row in the file.
  long line() const { return line_; }
  long rows_read() const { return rows_; }
  const std::string& source() const { return source_; }

  /// An InputError at the current row and `column`.
  [[noreturn]] void fail(int column, const std::string& message) const;

 private:
  bool read_line(std::string& line);

  std::istream& in_;
  std::string source_;
  std::vector<std::string> columns_;
  std::vector<bool> is_text_;
  std::vector<std::string> cells_;
  std::vector<double> numbers_;
  std::string buffer_;
  long line_ = 0;
  long rows_ = 0;
};

}  // namespace copterhealth::io
