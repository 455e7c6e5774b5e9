#include "fitting/testbed.h"

#include <algorithm>
#include <cmath>
#include <random>

#include "core/error.h"
#include "fitting/synthetic.h"

namespace disc {

namespace {

constexpr double kSeedNoiseM = 5e-5;     // 0.05 mm per coordinate
constexpr double kCoasterNoiseM = 1e-3;  // 1 mm per coordinate

FitOptions OptionsFor(const FlightSpec& spec) {
  FitOptions o;  // the defaults of issue 10: loss auto, spin sense both, orientation auto
  o.disc = spec.model.disc;
  o.air = spec.model.air;
  return o;
}

// A tilted seed launch drawn from `rng`: 10-14 m/s at 30-50°, alpha0 5-20°, phi0 250-290°.
FlightSpec TiltedSeedSpec(std::mt19937_64& rng, Formulation f) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  FlightSpec s = Preset("ruellia");
  s.model.coef = {0.45, 0.05, 0.5};
  s.formulation = f;
  s.launch.speed_m_s = 10.0 + 4.0 * u(rng);
  s.launch.beta_rad = (30.0 + 20.0 * u(rng)) * kDegToRad;
  s.launch.alpha0_rad = (5.0 + 15.0 * u(rng)) * kDegToRad;
  s.launch.phi0_rad = (250.0 + 40.0 * u(rng)) * kDegToRad;
  return s;
}

Track SeedTrack(const FlightSpec& spec, std::uint64_t seed, const std::string& name) {
  SyntheticTrackOptions so;  // 2000 frames/s over 60 ms
  so.noise_m = kSeedNoiseM;
  so.has_z = false;  // camera plane
  so.seed = seed;
  return MakeSyntheticTrack(spec, so, name);
}

}  // namespace

std::string TestbedGroupName(TestbedGroup g) {
  switch (g) {
    case TestbedGroup::kTilted:
      return "tilted";
    case TestbedGroup::kThesis:
      return "thesis";
    case TestbedGroup::kCoaster:
      return "coaster";
    case TestbedGroup::kOutliers:
      return "outliers";
  }
  return "?";
}

TestbedCase MakeTestbedCase(TestbedGroup group, int index, std::uint64_t seed) {
  if (index < 0) throw InvalidArgument("MakeTestbedCase: index " + std::to_string(index) + " < 0");
  TestbedCase c;
  c.group = group;
  c.name = TestbedGroupName(group) + "-" + std::to_string(index);
  // Launch draws and noise from separate streams, so a case's launch does not depend on how
  // many noise samples its track took.
  std::mt19937_64 rng(seed * 0x9E3779B97F4A7C15ull + 0x51ED270B2Bull);
  switch (group) {
    case TestbedGroup::kTilted:
    case TestbedGroup::kOutliers: {
      c.spec = TiltedSeedSpec(rng, Formulation::kVector);
      c.noise_m = kSeedNoiseM;
      c.track = SeedTrack(c.spec, seed, c.name);
      break;
    }
    case TestbedGroup::kThesis: {
      const Formulation f = index % 2 == 0 ? Formulation::kThesis : Formulation::kThesisAtan2;
      c.spec = TiltedSeedSpec(rng, f);
      c.noise_m = kSeedNoiseM;
      c.track = SeedTrack(c.spec, seed, c.name);
      c.model_matches = false;
      break;
    }
    case TestbedGroup::kCoaster: {
      std::uniform_real_distribution<double> u(0.0, 1.0);
      c.spec = Preset("coaster");  // 7 Hz spin, Table 4.1 coefficients
      c.spec.launch.speed_m_s = 3.0;
      c.spec.launch.beta_rad = (5.0 + 20.0 * u(rng)) * kDegToRad;
      c.spec.launch.azimuth_rad = (-20.0 + 40.0 * u(rng)) * kDegToRad;
      c.spec.launch.height_m =
          3.0;  // no landing within the 0.7 s filmed (2 m: an edge-on one lands)
      c.spec.launch.alpha0_rad = (5.0 + 15.0 * u(rng)) * kDegToRad;
      // Thrown flat and banked (spin axis near the vertical, phi0 near 180°) for even indices,
      // rolling edge-on (phi0 near 270°, the seed's attitude) for odd ones.
      const double phi0_deg = index % 2 == 0 ? 160.0 + 40.0 * u(rng) : 250.0 + 40.0 * u(rng);
      c.spec.launch.phi0_rad = phi0_deg * kDegToRad;
      c.noise_m = kCoasterNoiseM;
      SyntheticTrackOptions so;
      so.fps = 100.0;
      so.duration_s = 0.7;
      so.noise_m = kCoasterNoiseM;
      so.has_z = true;
      so.seed = seed;
      c.track = MakeSyntheticTrack(c.spec, so, c.name);
      const Eigen::Vector3d first = c.track.r_m.front();
      for (Eigen::Vector3d& r : c.track.r_m) r -= first;  // the first point forced to the origin
      c.track.r_m.front().setZero();
      break;
    }
  }
  if (group == TestbedGroup::kOutliers) {
    const std::size_t n = c.track.r_m.size();
    const std::size_t k =
        std::max<std::size_t>(1, static_cast<std::size_t>(std::ceil(0.02 * n - 1e-9)));
    std::vector<std::size_t> idx(n);
    for (std::size_t i = 0; i < n; ++i) idx[i] = i;
    std::shuffle(idx.begin(), idx.end(), rng);
    c.outliers.assign(idx.begin(), idx.begin() + k);
    std::sort(c.outliers.begin(), c.outliers.end());
    std::uniform_real_distribution<double> u(0.0, 1.0);
    std::normal_distribution<double> g(0.0, 1.0);
    for (std::size_t i : c.outliers) {
      Eigen::Vector3d d(g(rng), g(rng), c.track.has_z ? g(rng) : 0.0);
      d.normalize();
      c.track.r_m[i] += (20.0 + 80.0 * u(rng)) * c.noise_m * d;
    }
  }
  c.options = OptionsFor(c.spec);
  return c;
}

std::vector<TestbedCase> MakeTestbedReplicas(TestbedGroup group, int n, std::uint64_t seed0) {
  std::vector<TestbedCase> out;
  for (int i = 0; i < n; ++i) out.push_back(MakeTestbedCase(group, i, seed0 + i));
  return out;
}

std::vector<TestbedCase> MakeTestbed() {
  std::vector<TestbedCase> out;
  auto add = [&out](std::vector<TestbedCase> v) {
    for (TestbedCase& c : v) out.push_back(std::move(c));
  };
  add(MakeTestbedReplicas(TestbedGroup::kTilted, 4, 1001));
  add(MakeTestbedReplicas(TestbedGroup::kThesis, 4, 2001));
  add(MakeTestbedReplicas(TestbedGroup::kCoaster, 3, 3001));
  add(MakeTestbedReplicas(TestbedGroup::kOutliers, 4, 4001));
  return out;
}

std::vector<TestbedFlagSet> TestbedFlagSets(const TestbedCase& c) {
  std::vector<TestbedFlagSet> sets;
  sets.push_back({"defaults", c.options});
  FitOptions o = c.options;
  o.spin_sense = SpinSense::kBoth;
  sets.push_back({"spin-sense both", o});
  o = c.options;
  o.loss = LossKind::kHuber;
  o.loss_scale_m = 3.0 * c.noise_m;
  sets.push_back({"loss huber 3x noise", o});
  o = c.options;
  o.orientation = OrientationMode::kFit;
  sets.push_back({"orientation fit", o});
  return sets;
}

}  // namespace disc
