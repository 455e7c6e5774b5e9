// Per-point weights from a track's sigma_m (issue 14, part 3): equal sigmas give the unweighted
// fit, a noisy stretch with its larger sigma is down-weighted, and discfit says so.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>

#include "../common/test_util.h"
#include "apps/common/track_csv.h"
#include "apps/discfit.h"
#include "core/error.h"
#include "fitting/fit.h"
#include "fitting/synthetic.h"

namespace disc {
namespace {

constexpr double kTrueCd = 0.301, kTrueCm = 0.035;  // preset ruellia
constexpr double kClean = 3e-4, kNoisy = 3e-3;      // m per coordinate

FitOptions Options() {
  FitOptions o;
  const FlightSpec p = Preset("ruellia");
  o.disc = p.model.disc;
  o.air = p.model.air;
  o.start = {0.6, 0.01, 0.5};
  o.fit_e = false;
  return o;
}

// 121 points at 0.3 mm; points 30-89 get ten times that noise on top (a blurred stretch).
Track NoisyStretchTrack(std::vector<double>* sigma) {
  FlightSpec spec = Preset("ruellia");
  spec.launch.speed_m_s = 12;
  spec.launch.beta_rad = 42 * kDegToRad;
  SyntheticTrackOptions so;
  so.seed = 41;
  so.noise_m = kClean;
  Track t = MakeSyntheticTrack(spec, so, "stretch");
  std::mt19937_64 rng(5);
  std::normal_distribution<double> n(0.0, std::sqrt(kNoisy * kNoisy - kClean * kClean));
  sigma->assign(t.t_s.size(), kClean);
  for (std::size_t i = 30; i < 90; ++i) {
    t.r_m[i].x() += n(rng);
    t.r_m[i].y() += n(rng);
    (*sigma)[i] = kNoisy;
  }
  return t;
}

double Error(const FitResult& r) {
  return std::hypot((r.c_d.value - kTrueCd) / kTrueCd, (r.c_m.value - kTrueCm) / kTrueCm);
}

TEST(FitWeights, EqualSigmasGiveTheUnweightedFit) {
  std::vector<double> sigma;
  const Track plain = NoisyStretchTrack(&sigma);
  Track equal = plain;
  equal.sigma_m.assign(plain.t_s.size(), 7e-4);
  const FitResult a = FitTracks({plain}, Options()), b = FitTracks({equal}, Options());
  ASSERT_TRUE(a.converged && b.converged);
  // The same problem up to rounding: same answer, same standard errors and residual scale.
  EXPECT_NEAR(b.c_d.value, a.c_d.value, 1e-9);
  EXPECT_NEAR(b.c_m.value, a.c_m.value, 1e-9);
  EXPECT_NEAR(b.c_d.std_error, a.c_d.std_error, 1e-9);
  EXPECT_NEAR(b.residual_sigma_m, a.residual_sigma_m, 1e-12);
}

TEST(FitWeights, NoisyStretchIsDownWeighted) {
  std::vector<double> sigma;
  const Track plain = NoisyStretchTrack(&sigma);
  Track weighted = plain;
  weighted.sigma_m = sigma;
  const FitResult a = FitTracks({plain}, Options()), b = FitTracks({weighted}, Options());
  ASSERT_TRUE(a.converged && b.converged);
  std::printf(
      "noisy stretch: unweighted C_D %.4f +- %.4f C_M %.4f +- %.4f; weighted C_D %.4f +- "
      "%.4f C_M %.4f +- %.4f\n",
      a.c_d.value, a.c_d.std_error, a.c_m.value, a.c_m.std_error, b.c_d.value, b.c_d.std_error,
      b.c_m.value, b.c_m.std_error);
  // Weighting by the true sigmas is the efficient estimate: smaller standard errors (for 60 of
  // 121 points at ten times the noise, the weighted errors are about sqrt(121/61) of the
  // clean-only errors), a closer answer, and within three of its standard errors of the truth.
  EXPECT_LT(b.c_d.std_error, 0.8 * a.c_d.std_error);
  EXPECT_LT(b.c_m.std_error, 0.8 * a.c_m.std_error);
  EXPECT_LT(Error(b), Error(a));
  EXPECT_TRUE(testing::WithinStderr(b.c_d.value, kTrueCd, b.c_d.std_error, 0.02));
  EXPECT_TRUE(testing::WithinStderr(b.c_m.value, kTrueCm, b.c_m.std_error, 0.02));
}

TEST(FitWeights, BadSigmaIsRejected) {
  std::vector<double> sigma;
  Track t = NoisyStretchTrack(&sigma);
  t.sigma_m = sigma;
  t.sigma_m[3] = 0;
  EXPECT_THROW(FitTracks({t}, Options()), InvalidArgument);
  t.sigma_m.pop_back();
  EXPECT_THROW(FitTracks({t}, Options()), InvalidArgument);
}

TEST(FitWeights, DiscfitReadsTheSigmaColumnAndSaysSo) {
  testing::TempDir dir;
  std::vector<double> sigma;
  const Track t = NoisyStretchTrack(&sigma);
  TrackTable tab;
  tab.SetMeta("spin_hz", "1040");
  tab.columns = {"t_s", "x_m", "y_m", "sigma_m"};
  for (std::size_t i = 0; i < t.t_s.size(); ++i)
    tab.rows.push_back({t.t_s[i], t.r_m[i].x(), t.r_m[i].y(), sigma[i]});
  const std::string path = (dir / "track.csv").string();
  WriteTrackCsv(path, tab);
  DiscfitOptions o;
  o.tracks = {path};
  o.fit = "C_D,C_M";
  o.output = (dir / "coef.json").string();
  std::ostringstream out, err;
  ASSERT_EQ(RunDiscfit(o, out, err), 0) << out.str() << err.str();
  EXPECT_NE(out.str().find("note: points weighted by 1/sigma_m"), std::string::npos) << out.str();
  std::ifstream in(o.output);
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_NE(j.dump().find("points weighted by 1/sigma_m"), std::string::npos) << j.dump(1);
  // The same answer as the library's weighted fit.
  Track w = t;
  w.sigma_m = sigma;
  const FitResult b = FitTracks({w}, Options());
  EXPECT_NEAR(j["coefficients"]["c_d"]["value"].get<double>(), b.c_d.value, 1e-3);

  // A bad sigma names the file and line.
  tab.rows[5][3] = -1;
  WriteTrackCsv(path, tab);
  std::ostringstream out2, err2;
  EXPECT_THROW(RunDiscfit(o, out2, err2), InputError);
}

}  // namespace
}  // namespace disc
