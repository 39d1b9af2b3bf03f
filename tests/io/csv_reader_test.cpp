#include "copterhealth/io/csv_reader.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <sstream>

#include "copterhealth/core/error.hpp"

namespace copterhealth::io {
namespace {

InputError refusal(const std::string& text) {
  std::istringstream in(text);
  try {
    CsvReader reader(in, "z.csv");
    while (reader.next()) {
    }
  } catch (const InputError& e) {
    return e;
  }
  ADD_FAILURE() << "accepted: " << text;
  return InputError("not refused");
}

TEST(CsvReader, ReadsNumbersAndMissingCells) {
  std::istringstream in("k,a,label,b\r\n1,2.5,x,\n2,nan,y,+3\n\n3,NaN,z,-1e-3\n");
  CsvReader reader(in, "z.csv", {"label"});
  EXPECT_EQ(reader.columns(), (std::vector<std::string>{"k", "a", "label", "b"}));
  ASSERT_TRUE(reader.next());
  EXPECT_EQ(reader.number(1), 2.5);
  EXPECT_EQ(reader.text(2), "x");
  EXPECT_TRUE(std::isnan(reader.number(3)));
  ASSERT_TRUE(reader.next());
  EXPECT_TRUE(std::isnan(reader.number(1)));
  EXPECT_EQ(reader.number(3), 3.0);
  ASSERT_TRUE(reader.next());
  EXPECT_EQ(reader.line(), 5);  // the blank line 4 is skipped
  EXPECT_EQ(reader.number(3), -1e-3);
  EXPECT_FALSE(reader.next());
  EXPECT_EQ(reader.rows_read(), 3);
}

TEST(CsvReader, RefusalsNameFileLineAndColumn) {
  const auto text = refusal("k,z0\n1,0.5\n2,abc\n");
  EXPECT_EQ(text.file(), "z.csv");
  EXPECT_EQ(text.line(), 3);
  EXPECT_EQ(text.field(), "z0");
  EXPECT_NE(std::string(text.what()).find("abc"), std::string::npos);
  const auto short_row = refusal("k,z0,z1\n1,0.5\n");
  EXPECT_EQ(short_row.line(), 2);
  EXPECT_EQ(short_row.field(), "z1");  // the first column without a cell
  EXPECT_NE(std::string(short_row.what()).find("the row has 2 cells, the header 3"), std::string::npos);
  EXPECT_EQ(refusal("k,z0\n1,0.5,7\n").line(), 2);
  EXPECT_EQ(refusal("k,z0\n1,0.5,7\n").field(), "column 3");
  EXPECT_NE(std::string(refusal("").what()).find("empty file"), std::string::npos);
  EXPECT_NE(std::string(refusal(std::string("k,\0z\n", 6)).what()).find("binary"), std::string::npos);
  EXPECT_EQ(refusal("k,z0\n1,inf\n").field(), "z0");
  EXPECT_EQ(refusal("k,z0\n1,1e999\n").field(), "z0");
  EXPECT_EQ(refusal("k,z0\n1,0x10\n").field(), "z0");
  EXPECT_EQ(refusal("k,k\n").field(), "k");
}

TEST(CsvReader, WideHeadersAreCheckedInLinearTimeUpToALimit) {
  // 4096 distinct columns pass; a duplicate among them is found (the check is a hash set, not
  // a count per column); one more column than the limit is refused naming it.
  std::string header = "c0";
  for (std::size_t i = 1; i < CsvReader::kMaxColumns; ++i) header += ",c" + std::to_string(i);
  std::istringstream wide(header + "\n");
  EXPECT_EQ(CsvReader(wide, "z.csv").columns().size(), CsvReader::kMaxColumns);
  EXPECT_EQ(refusal(header.substr(0, header.rfind(',')) + ",c17\n").field(), "c17");
  const InputError too_wide = refusal(header + ",extra\n");
  EXPECT_EQ(too_wide.line(), 1);
  EXPECT_NE(std::string(too_wide.what()).find("more than the limit of 4096"), std::string::npos) << too_wide.what();
}

TEST(CsvReader, RequiredColumnIsNamed) {
  std::istringstream in("k,z0\n");
  CsvReader reader(in, "z.csv");
  try {
    reader.require("t");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "t");
    EXPECT_EQ(e.line(), 1);
  }
}

}  // namespace
}  // namespace copterhealth::io
