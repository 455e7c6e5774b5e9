// Number formatting and atomic output of core/.
#include "core/format.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>

#include "core/atomic_output.h"
#include "core/error.h"

namespace disc {
namespace {

namespace fs = std::filesystem;

TEST(Format, RoundTripsAndSpellsNonFiniteOneWay) {
  EXPECT_EQ(FormatDouble(0.1), "0.1");
  EXPECT_EQ(std::stod(FormatDouble(1.0 / 3.0)), 1.0 / 3.0);
  EXPECT_EQ(FormatDouble(std::numeric_limits<double>::quiet_NaN()), "nan");
  EXPECT_EQ(FormatSig(-std::numeric_limits<double>::infinity()), "-inf");
  EXPECT_EQ(FormatSig(3.14159265, 3), "3.14");
  EXPECT_EQ(FormatFixed(2.5, 3), "2.500");
  EXPECT_EQ(FormatList({1, 0.5}), "1,0.5");
  EXPECT_EQ(FormatDuration(3725), "1:02:05");
  EXPECT_EQ(FormatDuration(-1), "--:--");
}

class AtomicOutput : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("disc_core_" +
            std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::size_t Entries() const {
    return static_cast<std::size_t>(std::distance(fs::directory_iterator(dir_), {}));
  }
  fs::path dir_;
};

TEST_F(AtomicOutput, UncommittedFileLeavesThePreviousResult) {
  const std::string path = (dir_ / "out.csv").string();
  WriteFileAtomically(path, "old\n");
  {
    AtomicFile f(path);
    f.stream() << "new, half written";
  }  // not committed
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "old");
  EXPECT_EQ(Entries(), 1u);
}

TEST_F(AtomicOutput, PathKeepsTheExtensionAndFoldersMoveIntoPlace) {
  const std::string video = (dir_ / "v.mkv").string();
  {
    AtomicPath p(video);
    EXPECT_EQ(fs::path(p.tmp()).extension(), ".mkv");
    std::ofstream(p.tmp()) << "x";
  }
  EXPECT_FALSE(fs::exists(video));
  EXPECT_EQ(Entries(), 0u);
  {
    AtomicPath p(video);
    EXPECT_THROW(AtomicPath(video).Commit(), InputError);  // nothing written under that name
    std::ofstream(p.tmp()) << "x";
    p.Commit();
  }
  EXPECT_TRUE(fs::exists(video));
  const std::string frames = (dir_ / "frames").string();
  AtomicPath folder(frames, AtomicPath::Kind::kFolder);
  std::ofstream(fs::path(folder.tmp()) / "f_001.png") << "png";
  folder.Commit();
  EXPECT_TRUE(fs::exists(fs::path(frames) / "f_001.png"));
  EXPECT_EQ(Entries(), 2u);
}

}  // namespace
}  // namespace disc
