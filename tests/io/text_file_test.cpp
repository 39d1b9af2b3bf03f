// Output files and directories: a failed write is found as it happens and named; a directory
// is claimed whole and an earlier one replaced only when the new one is complete.
#include "copterhealth/io/text_file.hpp"

#include <gtest/gtest.h>

#include <filesystem>

#include "copterhealth/core/error.hpp"
#include "support/cli.hpp"

namespace copterhealth::io {
namespace {

TEST(AtomicOutputFile, AFailedWriteIsNamedAndNothingIsLeft) {
  testing::TemporaryDirectory dir;
  {
    AtomicOutputFile file(dir.file("out.csv"));
    file.stream() << "a,b\n";
    EXPECT_NO_THROW(file.check());
    file.stream().setstate(std::ios::badbit);  // what a full disk does to the stream
    try {
      file.check();
      ADD_FAILURE() << "a failed stream passed the check";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(dir.file("out.csv") + ": cannot write the output"), std::string::npos) << e.what();
    }
    EXPECT_THROW(file.commit(), InputError);
  }
  EXPECT_TRUE(std::filesystem::is_empty(dir.path()));  // neither the file nor its temporary
}

TEST(OutputDirectory, ReplacesAnEarlierOutputOnlyWhenCommitted) {
  testing::TemporaryDirectory dir;
  const std::filesystem::path out = dir.path() / "a" / "b";
  {
    OutputDirectory first(out);  // makes the missing parents
    testing::write_file((first.path() / "x").string(), "first");
    EXPECT_FALSE(std::filesystem::exists(out));
    first.commit();
  }
  EXPECT_EQ(testing::read_file((out / "x").string()), "first");
  {
    OutputDirectory second(out.string() + "/");  // "b/" is b
    testing::write_file((second.path() / "y").string(), "second");
  }  // not committed: the earlier output stays, the temporary goes
  EXPECT_EQ(testing::read_file((out / "x").string()), "first");
  EXPECT_FALSE(std::filesystem::exists(out / "y"));
  {
    OutputDirectory third(out);
    testing::write_file((third.path() / "y").string(), "third");
    third.commit();
  }
  EXPECT_FALSE(std::filesystem::exists(out / "x"));  // replaced whole
  EXPECT_EQ(testing::read_file((out / "y").string()), "third");
  std::size_t entries = 0;
  for (const auto& entry : std::filesystem::directory_iterator(out.parent_path())) entries += entry.path() == out ? 1 : 100;
  EXPECT_EQ(entries, 1u);  // no temporary or old directory beside it
  {
    OutputDirectory never(dir.path() / "new" / "deeper");
  }
  EXPECT_FALSE(std::filesystem::exists(dir.path() / "new"));  // the parents it made go too
  EXPECT_THROW(OutputDirectory("."), InputError);  // the working directory cannot be renamed
  EXPECT_THROW(OutputDirectory(".."), InputError);
  testing::write_file(dir.file("file"), "");
  EXPECT_THROW(OutputDirectory(dir.file("file")), InputError);
}

TEST(OutputDirectory, IsRefusedToASecondClaimWhileTheFirstHoldsIt) {
  testing::TemporaryDirectory dir;
  const std::filesystem::path out = dir.path() / "out";
  {
    OutputDirectory first(out);
    EXPECT_TRUE(std::filesystem::exists(dir.path() / "out.lock"));
    try {
      OutputDirectory second(out);
      ADD_FAILURE() << "a second claim on one directory was granted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("is being written by another run"), std::string::npos) << e.what();
    }
    testing::write_file((first.path() / "x").string(), "first");
    first.commit();
    EXPECT_FALSE(std::filesystem::exists(dir.path() / "out.lock"));  // let go at the commit
    OutputDirectory third(out);  // the directory is free again
  }
  EXPECT_EQ(testing::read_file((out / "x").string()), "first");
  std::size_t entries = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir.path())) entries += entry.path() == out ? 1 : 100;
  EXPECT_EQ(entries, 1u);  // neither a lock file nor a temporary directory is left
}

}  // namespace
}  // namespace copterhealth::io
