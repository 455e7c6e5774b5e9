// sample_tracks/: the committed files are what the generator makes, and discfit returns on them
// what sample_tracks/README.md says.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "../common/test_util.h"
#include "apps/common/track_csv.h"
#include "apps/discfit.h"
#include "fitting/fit.h"

namespace disc {
namespace {

namespace fs = std::filesystem;

std::string Slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string Sample(const std::string& name) {
  return std::string(DISC_SAMPLE_TRACKS_DIR) + "/" + name;
}

TEST(SampleTracks, CommittedFilesAreWhatTheGeneratorMakes) {
  const testing::TempDir tmp;
  const fs::path dir = tmp / "sample_tracks_regen";
  const std::string cmd = std::string(MAKE_SAMPLE_TRACKS_EXE) + " " + dir.string() + " >/dev/null";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  int n = 0;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (!e.is_regular_file()) continue;
    const fs::path rel = fs::relative(e.path(), dir);
    const fs::path committed = fs::path(DISC_SAMPLE_TRACKS_DIR) / rel;
    ++n;
    if (rel.extension() != ".csv") {  // the README table is text
      EXPECT_EQ(Slurp(e.path()), Slurp(committed)) << rel;
      continue;
    }
    // Numbers compared with a tolerance, not byte for byte: another compiler or libm may round
    // the last digit differently. 1e-9 m (or relative) is far below the 0.3 mm noise.
    const TrackTable made = ReadTrackCsv(e.path().string()),
                     kept = ReadTrackCsv(committed.string());
    EXPECT_EQ(made.metadata, kept.metadata) << rel;
    ASSERT_EQ(made.columns, kept.columns) << rel;
    ASSERT_EQ(made.rows.size(), kept.rows.size()) << rel;
    for (std::size_t i = 0; i < made.rows.size(); ++i) {
      for (std::size_t j = 0; j < made.columns.size(); ++j) {
        const double a = made.rows[i][j], b = kept.rows[i][j];
        ASSERT_NEAR(a, b, 1e-9 * std::max(1.0, std::abs(b)))
            << rel << " row " << i << " column " << made.columns[j];
      }
    }
  }
  EXPECT_EQ(n, 9);
}

FitResult Fit(const std::vector<std::string>& files, DiscfitOptions o = DiscfitOptions(),
              SpinSense sense = SpinSense::kBackspin) {
  FitOptions fo;
  fo.spin_sense = sense;
  const FlightSpec p = Preset("ruellia");
  fo.disc = p.model.disc;
  fo.start = p.model.coef;
  fo.loss = ParseLossKind(o.loss);
  fo.loss_scale_m = o.loss_scale_m;
  std::vector<Track> tracks;
  std::vector<std::string> notes;
  for (const auto& f : files)
    tracks.push_back(ReadTrackForFit(Sample(f), o, 1040, fo.disc, &notes));
  EXPECT_TRUE(notes.empty());
  return FitTracks(tracks, fo);
}

// The README's table, to its printed precision.
TEST(SampleTracks, DiscfitReturnsWhatTheReadmeSays) {
  {
    const FitResult r = Fit({"seed_backspin_2d.csv"});
    EXPECT_NEAR(r.c_d.value, 0.3010, 5e-5);
    EXPECT_NEAR(r.c_m.value, 0.0304, 5e-5);
    EXPECT_FALSE(r.e.identifiable);
  }
  {
    DiscfitOptions o;
    o.loss = "huber";
    o.loss_scale_m = 0.001;
    const FitResult r = Fit({"seed_outliers_2d.csv"}, o);
    EXPECT_NEAR(r.c_d.value, 0.3050, 5e-5);
    EXPECT_EQ(r.tracks[0].n_downweighted, 6u);
  }
  {
    DiscfitOptions o;
    o.columns = "t=time,x=x,y=y";
    o.units = "cm,ms";
    const FitResult r = Fit({"seed_tracker_cm_ms.csv"}, o);
    EXPECT_NEAR(r.c_d.value, 0.2972, 5e-5);
  }
  {
    const FitResult r =
        Fit({"batch/seed_batch_01.csv", "batch/seed_batch_02.csv", "batch/seed_batch_03.csv",
             "batch/seed_batch_04.csv", "batch/seed_batch_05.csv"});
    ASSERT_TRUE(r.converged);
    EXPECT_NEAR(r.c_d.value, 0.3026, 5e-5);
    EXPECT_NEAR(r.c_m.value, 0.0302, 5e-5);
    EXPECT_NEAR(r.e.value, 0.520, 5e-4);
    EXPECT_NEAR(r.e.std_error, 0.081, 5e-4);  // includes the formulation difference
    // Truth inside the 95 % intervals.
    EXPECT_LT(r.c_d.ci95_low, 0.301);
    EXPECT_GT(r.c_d.ci95_high, 0.301);
    EXPECT_LT(r.c_m.ci95_low, 0.035);
    EXPECT_GT(r.c_m.ci95_high, 0.035);
    EXPECT_LT(r.e.ci95_low, 0.5);
    EXPECT_GT(r.e.ci95_high, 0.5);
  }
}

// With C_M >= 0 along the sense (issue 10), a track fitted as the wrong sense can only have C_M =
// 0: the sense is decided by whether the Magnus push shows, alone or jointly. All five come out
// backspin, as made, and the joint C_M is the same as with the sense given.
TEST(SampleTracks, SpinSenseTriedBothWaysComesOutAsMade) {
  const FitResult r =
      Fit({"batch/seed_batch_01.csv", "batch/seed_batch_02.csv", "batch/seed_batch_03.csv",
           "batch/seed_batch_04.csv", "batch/seed_batch_05.csv"},
          {}, SpinSense::kBoth);
  ASSERT_TRUE(r.converged);
  for (const TrackFit& t : r.tracks) {
    EXPECT_EQ(t.spin_sense, SpinSense::kBackspin) << t.spin_sense_note;
    EXPECT_NE(t.spin_sense_note.find("tried both"), std::string::npos) << t.spin_sense_note;
  }
  EXPECT_NEAR(r.c_m.value, 0.0302, 5e-5);
  const FitResult planar = Fit({"seed_backspin_2d.csv"}, {}, SpinSense::kBoth);
  EXPECT_EQ(planar.tracks[0].spin_sense, SpinSense::kBackspin) << planar.tracks[0].spin_sense_note;
  EXPECT_NEAR(planar.c_m.value, 0.0304, 5e-5);
}

}  // namespace
}  // namespace disc
