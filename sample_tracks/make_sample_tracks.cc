// Generator of sample_tracks/: seed flights simulated with the model (known coefficients, preset
// ruellia: C_D 0.301, C_M 0.035, e 0.5, 1040 Hz), sampled at 2000 frames/s over 60 ms and
// jittered with 0.3 mm Gaussian noise (fitting/synthetic.h). Deterministic (fixed seeds).
// Usage: make_sample_tracks OUTDIR
#include <cstdio>
#include <exception>
#include <string>

#include "apps/common/track_csv.h"
#include "core/atomic_output.h"
#include "fitting/synthetic.h"
#include "model/params.h"

namespace {

struct Sample {
  std::string file;
  double speed, beta_deg, alpha0_deg, phi0_deg;
  bool has_z;
  unsigned seed;
  double outlier_fraction;
  bool tracker_units;  // columns time,x,y in ms and cm, no metadata beyond a comment
};

void Write(const std::string& dir, const Sample& s) {
  disc::FlightSpec spec = disc::Preset("ruellia");
  spec.launch.speed_m_s = s.speed;
  spec.launch.beta_rad = s.beta_deg * disc::kDegToRad;
  spec.launch.alpha0_rad = s.alpha0_deg * disc::kDegToRad;
  spec.launch.phi0_rad = s.phi0_deg * disc::kDegToRad;
  disc::SyntheticTrackOptions so;
  so.has_z = s.has_z;
  so.seed = s.seed;
  so.outlier_fraction = s.outlier_fraction;
  so.outlier_m = 0.01;
  const disc::Track t = disc::MakeSyntheticTrack(spec, so, s.file);
  disc::TrackTable tab;
  auto num = [](double v) { return disc::FormatDouble(v); };
  tab.SetMeta("tool", "make_sample_tracks (sample_tracks/make_sample_tracks.cc)");
  tab.SetMeta("source", "simulated: model vector, preset ruellia");
  if (!s.tracker_units) {
    tab.SetMeta("fps", "2000");
    tab.SetMeta("spin_hz", num(spec.model.disc.spin_hz));
  }
  tab.SetMeta("true_C_D", num(spec.model.coef.c_d));
  tab.SetMeta("true_C_M", num(spec.model.coef.c_m));
  tab.SetMeta("true_e", num(spec.model.coef.e));
  tab.SetMeta("mass_kg", num(spec.model.disc.mass_kg));
  tab.SetMeta("radius_m", num(spec.model.disc.radius_m));
  tab.SetMeta("thickness_m", num(spec.model.disc.thickness_m));
  tab.SetMeta("speed_m_s", num(s.speed));
  tab.SetMeta("beta_deg", num(s.beta_deg));
  tab.SetMeta("alpha0_deg", num(s.alpha0_deg));
  tab.SetMeta("phi0_deg", num(s.phi0_deg));
  tab.SetMeta("noise_m", num(so.noise_m));
  tab.SetMeta("outlier_fraction", num(s.outlier_fraction));
  tab.SetMeta("rng_seed", std::to_string(s.seed));
  if (s.tracker_units) {
    tab.columns = {"time", "x", "y"};
  } else if (s.has_z) {
    tab.columns = {"t_s", "x_m", "y_m", "z_m"};
  } else {
    tab.columns = {"t_s", "x_m", "y_m"};
  }
  for (std::size_t i = 0; i < t.t_s.size(); ++i) {
    if (s.tracker_units) {
      tab.rows.push_back({t.t_s[i] * 1e3, t.r_m[i].x() * 1e2, t.r_m[i].y() * 1e2});
    } else if (s.has_z) {
      tab.rows.push_back({t.t_s[i], t.r_m[i].x(), t.r_m[i].y(), t.r_m[i].z()});
    } else {
      tab.rows.push_back({t.t_s[i], t.r_m[i].x(), t.r_m[i].y()});
    }
  }
  disc::WriteTrackCsv(dir + "/" + s.file, tab);
  std::printf("wrote %s/%s (%zu samples)\n", dir.c_str(), s.file.c_str(), t.t_s.size());
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: make_sample_tracks OUTDIR\n");
    return 2;
  }
  try {
    const std::string dir = argv[1];
    disc::EnsureDirectory(dir);
    const Sample samples[] = {
        {"seed_backspin_2d.csv", 12.0, 42.0, 0.0, 270.0, false, 1, 0.0, false},
        {"seed_outliers_2d.csv", 12.0, 42.0, 0.0, 270.0, false, 2, 0.05, false},
        {"seed_tracker_cm_ms.csv", 11.0, 45.0, 0.0, 270.0, false, 3, 0.0, true},
        {"seed_tilted_3d.csv", 11.0, 38.0, 4.0, 258.0, true, 4, 0.0, false},
        {"batch/seed_batch_01.csv", 9.0, 25.0, 3.0, 250.0, true, 11, 0.0, false},
        {"batch/seed_batch_02.csv", 10.0, 32.0, 6.0, 255.0, true, 12, 0.0, false},
        {"batch/seed_batch_03.csv", 11.0, 39.0, 9.0, 260.0, true, 13, 0.0, false},
        {"batch/seed_batch_04.csv", 12.0, 46.0, 12.0, 262.0, true, 14, 0.0, false},
        {"batch/seed_batch_05.csv", 13.0, 53.0, 15.0, 265.0, true, 15, 0.0, false},
    };
    disc::EnsureDirectory(dir + "/batch");
    for (const Sample& s : samples) Write(dir, s);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "make_sample_tracks: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
