// The test bed of issue 10: tracks the fit was not made on, with their truth, for the tests
// (tests/fitting/testbed_test.cc) and the benchmark (bench/bench_fit_testbed.cc).
//
// Four groups, each case deterministic for its index and seed:
//   tilted   camera-plane (2-D) seeds of the vector model, ruellia morphology, alpha0 5-20°,
//            phi0 250-290°, 10-14 m/s at 30-50°, 2000 frames/s over 60 ms, 0.05 mm noise, truth
//            C_D 0.45, C_M 0.05, e 0.5;
//   thesis   the same kind of seeds flown by the thesis formulations (saved and atan2 revisions),
//            to be fitted with the vector one: the model the fit uses is not the one that made
//            the data;
//   coaster  the coaster preset (Table 4.1, 7 Hz) thrown at 3 m/s, tilted, 3-D, sampled at 100 Hz
//            over 0.7 s (71 points), 1 mm noise, every point shifted by the first noisy point so
//            that the first is exactly the origin (as a digitiser forces it);
//   outliers tilted seeds with ceil(2 %) of their points moved by a gross error of 20 to 100
//            times the noise, in a random direction.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "fitting/fit.h"
#include "model/params.h"

namespace disc {

enum class TestbedGroup { kTilted, kThesis, kCoaster, kOutliers };
std::string TestbedGroupName(TestbedGroup g);  // tilted|thesis|coaster|outliers

struct TestbedCase {
  std::string name;  // "<group>-<index>", also the track's name
  TestbedGroup group = TestbedGroup::kTilted;
  FlightSpec spec;     // the flight that made the track; the truth is spec.model.coef
  double noise_m = 0;  // standard deviation per coordinate
  Track track;
  std::vector<std::size_t> outliers;  // indices of the points given a gross error
  // The default FitOptions with the case's morphology and air (what `--preset` gives a user).
  FitOptions options;
  // True when the track was made by the model the fit uses (vector formulation), so the data
  // hold the answer: the fit should follow the track and call its coefficients reliable.
  bool model_matches = true;
};

// One case of a group. `index` picks the launch (and, for the thesis group, the formulation:
// even thesis, odd thesis-atan2); `seed` the noise and the launch draws. Throws IntegrationError
// if a flight fails, InvalidArgument for a negative index.
TestbedCase MakeTestbedCase(TestbedGroup group, int index, std::uint64_t seed);

// The standard bed: 4 tilted, 4 thesis, 3 coaster and 4 outlier cases, fixed seeds.
std::vector<TestbedCase> MakeTestbed();

// Replicas for coverage: `n` cases of one group with seeds seed0, seed0 + 1, ...
std::vector<TestbedCase> MakeTestbedReplicas(TestbedGroup group, int n, std::uint64_t seed0);

// The flag sets of issue 10 whose answers must agree: defaults, spin sense both, the Huber loss
// at 3 times the case's noise, the orientation fitted. Each set is the case's options changed
// in one field.
struct TestbedFlagSet {
  std::string name;  // "defaults", "spin-sense both", "loss huber 3x noise", "orientation fit"
  FitOptions options;
};
std::vector<TestbedFlagSet> TestbedFlagSets(const TestbedCase& c);

}  // namespace disc
