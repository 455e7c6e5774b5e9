// Writes N synthetic seed tracks for timing `discfit --per-track` (issue 9): preset ruellia
// (C_D 0.301, C_M 0.035, e 0.5, 1040 Hz), launches spread over 9-13 m/s and 25-55 deg from 1 m,
// 2000 frames/s over 60 ms, 0.3 mm noise (fitting/synthetic.h), deterministic seeds. With --3d the
// tracks are 3-D with alpha0 3-15 deg. Each file carries `# launch_height_m: 1` and
// `# group: a|b`.
// Usage: make_bench_tracks OUTDIR [N] [--3d]
//   then: discfit OUTDIR/*.csv --per-track --group-by group --table seeds.csv
#include <cstdio>
#include <exception>
#include <string>

#include "apps/common/track_csv.h"
#include "core/atomic_output.h"
#include "core/format.h"
#include "fitting/synthetic.h"
#include "model/params.h"

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: make_bench_tracks OUTDIR [N] [--3d]\n");
    return 2;
  }
  try {
    const std::string dir = argv[1];
    const int n = argc > 2 && std::string(argv[2]) != "--3d" ? std::stoi(argv[2]) : 80;
    bool three_d = false;
    for (int a = 2; a < argc; ++a) three_d |= std::string(argv[a]) == "--3d";
    disc::EnsureDirectory(dir);
    for (int i = 0; i < n; ++i) {
      disc::FlightSpec spec = disc::Preset("ruellia");
      const double u = (i % 9) / 8.0, w = (i % 7) / 6.0;
      spec.launch.speed_m_s = 9 + 4 * u;
      spec.launch.beta_rad = (25 + 30 * w) * disc::kDegToRad;
      spec.launch.alpha0_rad = three_d ? (3 + 12 * w) * disc::kDegToRad : 0.0;
      spec.launch.phi0_rad = (three_d ? 250 + 15 * u : 270) * disc::kDegToRad;
      spec.launch.height_m = 1.0;
      disc::SyntheticTrackOptions so;
      so.has_z = three_d;
      so.seed = 1000 + i;
      char name[64];
      std::snprintf(name, sizeof name, "/seed_%03d.csv", i + 1);
      const disc::Track t = disc::MakeSyntheticTrack(spec, so, dir + name);
      disc::TrackTable tab;
      tab.SetMeta("tool", "make_bench_tracks (bench/make_bench_tracks.cc)");
      tab.SetMeta("spin_hz", disc::FormatDouble(spec.model.disc.spin_hz));
      tab.SetMeta("launch_height_m", "1");
      tab.SetMeta("group", i % 2 == 0 ? "a" : "b");
      tab.SetMeta("true_speed_m_s", disc::FormatDouble(spec.launch.speed_m_s));
      tab.SetMeta("true_beta_deg", disc::FormatDouble(spec.launch.beta_rad / disc::kDegToRad));
      tab.columns = three_d ? std::vector<std::string>{"t_s", "x_m", "y_m", "z_m"}
                            : std::vector<std::string>{"t_s", "x_m", "y_m"};
      for (std::size_t k = 0; k < t.t_s.size(); ++k) {
        std::vector<double> row = {t.t_s[k], t.r_m[k].x(), t.r_m[k].y()};
        if (three_d) row.push_back(t.r_m[k].z());
        tab.rows.push_back(row);
      }
      disc::WriteTrackCsv(dir + name, tab);
    }
    std::printf("wrote %d tracks to %s\n", n, dir.c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "make_bench_tracks: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
