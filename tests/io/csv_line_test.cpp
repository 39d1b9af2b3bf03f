// CsvLine writes exactly what the cell-by-cell `out << format_number(x)` it replaced wrote.
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <sstream>
#include <string>

#include "copterhealth/io/text_file.hpp"

namespace {

using copterhealth::io::CsvLine;
using copterhealth::io::format_number;

TEST(CsvLine, NumbersAndIntegersAreWhatTheStreamAndFormatNumberWrite) {
  std::mt19937_64 random(20261218);
  std::ostringstream expected, actual;
  {
    CsvLine line(actual);
    const double specials[] = {0.0, -0.0, 1.0, -1.0, 0.1, 1e5, 1e-5, 123456789.0, 1e300, -1e-300,
                               std::numeric_limits<double>::denorm_min(), std::numeric_limits<double>::min(),
                               std::numeric_limits<double>::max(), std::numeric_limits<double>::lowest(),
                               std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()};
    for (double value : specials) {
      expected << format_number(value) << ',';
      line << value << ',';
    }
    for (int i = 0; i < 3000; ++i) {  // random bit patterns: every exponent, subnormals included
      const double value = std::bit_cast<double>(random());
      if (std::isnan(value)) continue;
      expected << format_number(value) << ';';
      line << value << ';';
    }
    for (long long value :
         {0LL, -1LL, 42LL, std::numeric_limits<long long>::min(), std::numeric_limits<long long>::max()}) {
      expected << value << ',';
      line << value << ',';
    }
    expected << std::numeric_limits<std::size_t>::max() << ',' << -7 << '\n';
    line << std::numeric_limits<std::size_t>::max() << ',' << -7 << '\n';
  }
  EXPECT_EQ(actual.str(), expected.str());
}

TEST(CsvLine, ALineLongerThanItsBufferComesOutWholeAndInOrder) {
  std::ostringstream expected, actual;
  const std::string text(10000, 'x');  // longer than the buffer on its own
  {
    CsvLine line(actual);
    for (int i = 0; i < 2000; ++i) {
      expected << ',' << format_number(i / 7.0);
      line << ',' << i / 7.0;
    }
    expected << text << "label";
    line << text << std::string("label");
  }
  EXPECT_EQ(actual.str(), expected.str());
}

TEST(CsvLine, NanIsAnEmptyCellAndTheLineReachesTheStreamOnlyWhenFlushed) {
  std::ostringstream out;
  CsvLine line(out);
  line << 1;
  (line << ',').value_or_empty(std::nan(""));
  (line << ',').value_or_empty(2.5);
  line << '\n';
  EXPECT_EQ(out.str(), "");  // one write per line, not one per cell
  line.flush();
  EXPECT_EQ(out.str(), "1,,2.5\n");
  line << 3;
  line.flush();
  EXPECT_EQ(out.str(), "1,,2.5\n3");
}

}  // namespace
