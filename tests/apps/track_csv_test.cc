#include "apps/common/track_csv.h"

#include <gtest/gtest.h>

#include <sstream>

#include "core/error.h"
#include "test_util.h"

namespace disc {
namespace {

TEST(TrackCsv, RoundTripKeepsMetadataAndFullPrecision) {
  TrackTable t;
  t.metadata = {{"tool", "test"}, {"fps", "2000"}};
  t.columns = {"t_s", "x_m", "y_m"};
  t.rows = {{0, 0.1, 1.0 / 3.0}, {0.0005, 0.2000000000000001, -1e-300}};
  const auto dir = testing::TempDir();
  const std::string p = (dir / "t.csv").string();
  WriteTrackCsv(p, t);
  const TrackTable u = ReadTrackCsv(p);
  EXPECT_EQ(u.Meta("fps"), "2000");
  EXPECT_EQ(u.columns, t.columns);
  ASSERT_EQ(u.rows.size(), 2u);
  EXPECT_EQ(u.rows[0][2], 1.0 / 3.0);
  EXPECT_EQ(u.rows[1][1], 0.2000000000000001);
  EXPECT_EQ(u.rows[1][2], -1e-300);
  EXPECT_EQ(u.row_lines[1], 5);
  ValidateTrack(u);
}

void ExpectError(const std::string& text, const std::string& needle) {
  std::istringstream in(text);
  try {
    const TrackTable t = ReadTrackCsv(in, "f.csv");
    ValidateTrack(t, 2);
    ADD_FAILURE() << "no error; expected " << needle;
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

TEST(TrackCsv, BadInputNamesFileAndLine) {
  ExpectError("t_s,x_m,y_m\n0,1,2\n0.1,nan,2\n",
              "f.csv:3: column x_m: expected a finite number, got \"nan\"");
  ExpectError("t_s,x_m,y_m\n0,1,2\n0.1,1.5x,2\n", "f.csv:3: column x_m");
  ExpectError("t_s,x_m,y_m\n0,1,2\n0.1,1\n", "f.csv:3: expected 3 fields, got 2");
  ExpectError("t_s,x_m,y_m\n0,1,2\n0,1,2\n", "f.csv:3: t_s must increase strictly");
  ExpectError("t_s,x_m\n0,1\n1,2\n", "missing column y_m");
  ExpectError("t_s,x_m,y_m\n0,1,2\n", "too few points: 1");
  ExpectError("", "no header row");
  ExpectError("t_s,x_m,x_m\n", "duplicate column x_m");
  ExpectError("t_s,x_m,y_m\n0,1,inf\n1,2,3\n", "f.csv:2: column y_m");
}

// Issue 13, rows 8 and 9: a UTF-8 byte-order mark (spreadsheet exports) and "key:value"
// metadata without the space.
TEST(TrackCsv, ReadsABomAndMetadataWithoutASpace) {
  std::istringstream in(
      "\xEF\xBB\xBF# spin_hz:500\n# fps: 2000\n#note: a: b\n# a comment\nt_s,x_m,y_m\n0,1,2\n"
      "0.1,2,3\n");
  const TrackTable t = ReadTrackCsv(in, "bom.csv");
  EXPECT_EQ(t.Meta("spin_hz"), "500");
  EXPECT_EQ(t.Meta("fps"), "2000");
  EXPECT_EQ(t.Meta("note"), "a: b");
  EXPECT_EQ(t.metadata.size(), 3u);  // "a comment" is no metadata
  EXPECT_EQ(t.columns, (std::vector<std::string>{"t_s", "x_m", "y_m"}));
  ValidateTrack(t);
  std::istringstream header_first("\xEF\xBB\xBFt_s,x_m,y_m\n0,1,2\n0.1,2,3\n");
  EXPECT_EQ(ReadTrackCsv(header_first, "bom2.csv").Column("t_s"), 0);
}

TEST(TrackCsv, ReadsTheRealSeedTrack) {
  if (std::string(DISC_SHARED_DATA_DIR).empty()) GTEST_SKIP() << "shared data not found";
  const TrackTable t =
      ReadTrackCsv(std::string(DISC_SHARED_DATA_DIR) + "/ruellia_seed_track_2000fps.csv");
  ValidateTrack(t, 10);
  EXPECT_EQ(t.rows.size(), 119u);  // 121 lines: one metadata line, the header
  EXPECT_EQ(t.columns.size(), 3u);
}

// OSP Tracker's data export: a name line, then a tab- or comma-separated table (issue 9, part 7).
TEST(TrackCsv, ReadsTrackerExportsWithANameLineAndTabsOrCommas) {
  for (const char* text : {"mass A\nt\tx\ty\n0.0000\t0.000\t0.000\n0.0015\t-0.397\t-0.178\n",
                           "mass A\r\nt,x,y\r\n0.0000,0.000,0.000\r\n0.0015,-0.397,-0.178\r\n"}) {
    std::istringstream in(text);
    const TrackTable t = ReadTrackCsv(in, "export.txt");
    EXPECT_EQ(t.Meta("track_name"), "mass A");
    EXPECT_EQ(t.columns, (std::vector<std::string>{"t", "x", "y"}));
    ASSERT_EQ(t.rows.size(), 2u);
    EXPECT_EQ(t.rows[1][1], -0.397);
    EXPECT_EQ(t.row_lines[1], 4);
  }
  // A one-column table is still a header and rows, not a name line.
  std::istringstream one("t_s\n0\n0.5\n");
  const TrackTable u = ReadTrackCsv(one, "one.csv");
  EXPECT_EQ(u.columns, std::vector<std::string>{"t_s"});
  EXPECT_EQ(u.rows.size(), 2u);
  EXPECT_EQ(u.Meta("track_name"), "");
  // A row with the wrong separator count names the separator it expected.
  ExpectError("mass A\nt\tx\ty\n0\t1\t2\n0.1,1,2\n", "f.csv:4: expected 3 fields, got 1 (tab");
  // fuzz_tracker_export: a comma in a tab-separated header's name could not be written back.
  ExpectError("mass A\nt\tx,y\n0\t1\n", "f.csv:2: column name \"x,y\" holds a comma");
  // fuzz_tracker_export: a BOM before a header after blank lines is not part of its first name.
  std::istringstream bom("\n\xEF\xBB\xBFt_s,x_m\n0,1\n");
  EXPECT_EQ(ReadTrackCsv(bom, "bom.csv").columns, (std::vector<std::string>{"t_s", "x_m"}));
}

TEST(TrackCsv, ReadsTheRealTrackerExport) {
  if (std::string(DISC_SHARED_DATA_DIR).empty()) GTEST_SKIP() << "shared data not found";
  const TrackTable t =
      ReadTrackCsv(std::string(DISC_SHARED_DATA_DIR) + "/tracker_export_example.txt");
  EXPECT_EQ(t.Meta("track_name"), "mass A");
  EXPECT_EQ(t.columns, (std::vector<std::string>{"t", "x", "y"}));
  EXPECT_EQ(t.rows.size(), 119u);  // 121 lines: the name line, the header
  EXPECT_EQ(t.rows[1][0], 0.0015);
  EXPECT_EQ(t.rows[1][1], -0.397);
}

TEST(TrackCsv, LocaleIndependentNumbers) {
  double v;
  EXPECT_TRUE(ParseFiniteDouble("1.5e-3", &v));
  EXPECT_EQ(v, 1.5e-3);
  EXPECT_TRUE(ParseFiniteDouble("+2", &v));
  EXPECT_FALSE(ParseFiniteDouble("1,5", &v));
  EXPECT_FALSE(ParseFiniteDouble("", &v));
  EXPECT_FALSE(ParseFiniteDouble("nan", &v));
  EXPECT_FALSE(ParseFiniteDouble("1e400", &v));
}

}  // namespace
}  // namespace disc
