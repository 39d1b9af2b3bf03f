// Replays, in the normal test suite, every input the fuzz targets keep: the seed corpora
// (tests/fuzz/corpus/<name>/) and the inputs that once crashed a parser (tests/data/<name>/
// crashes/), through the same functions the libFuzzer targets call (tests/fuzz/*_fuzz.cpp).
// Each must parse or be refused with an InputError; any other exception, a failed check of what
// the parser promises, or (under scripts/sanitize.sh) a sanitizer report fails the test.
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "fuzz/fuzz_support.hpp"
#include "support/cli.hpp"

namespace copterhealth {
namespace {

struct Target {
  const char* name;
  std::function<void(std::string_view)> run;
};

const std::vector<Target>& targets() {
  static const std::vector<Target> all = {
      {"ulog", fuzz::ulog},           {"csv", fuzz::csv},
      {"recorded_flight", fuzz::recorded_flight}, {"scenario", fuzz::scenario},
      {"model_json", fuzz::model_json}, {"mixture_json", fuzz::mixture_json},
      {"dataflash", fuzz::dataflash}};
  return all;
}

/// The regular files in `dir` (none if it does not exist), README.md excepted.
std::vector<std::filesystem::path> files_in(const std::filesystem::path& dir) {
  std::vector<std::filesystem::path> files;
  if (!std::filesystem::is_directory(dir)) return files;
  for (const auto& entry : std::filesystem::directory_iterator(dir))
    if (entry.is_regular_file() && entry.path().filename() != "README.md") files.push_back(entry.path());
  return files;
}

void replay(const Target& target, const std::filesystem::path& dir) {
  for (const auto& file : files_in(dir)) {
    SCOPED_TRACE(file.string());
    const std::string bytes = testing::read_file(file.string());
    EXPECT_NO_THROW(target.run(bytes)) << target.name << " target on " << file;
  }
}

TEST(FuzzRegression, EverySeedOfEveryTargetParsesOrIsRefused) {
  std::size_t seeds = 0;
  for (const auto& target : targets()) {
    const std::filesystem::path dir = std::filesystem::path(COPTERHEALTH_TEST_DATA_DIR) / ".." / "fuzz" / "corpus" / target.name;
    EXPECT_FALSE(files_in(dir).empty()) << "no seeds for " << target.name << " in " << dir;
    seeds += files_in(dir).size();
    replay(target, dir);
  }
  EXPECT_GE(seeds, 7u);
}

TEST(FuzzRegression, EveryCrashInputOfEveryTargetParsesOrIsRefused) {
  for (const auto& target : targets())
    replay(target, std::filesystem::path(COPTERHEALTH_TEST_DATA_DIR) / target.name / "crashes");
}

}  // namespace
}  // namespace copterhealth
