// The batched integrator (model/batch_simulate.h) against the per-flight one (model/simulate.h).
#include "model/batch_simulate.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "model/batch_dynamics.h"
#include "model/dynamics.h"

namespace disc {
namespace {

// A random flight of the Table 4.4 kind (ruellia-notebook), with a random speed and azimuth.
FlightSpec RandomFlight(std::mt19937& rng, Formulation f) {
  std::uniform_real_distribution<double> u(0, 1);
  FlightSpec s = Preset("ruellia-notebook");
  s.formulation = f;
  s.launch.phi0_rad = (90 + 180 * u(rng)) * kDegToRad;
  s.launch.beta_rad = (65 * u(rng)) * kDegToRad;
  s.launch.alpha0_rad = (0.5 * u(rng)) * kDegToRad;
  s.launch.speed_m_s = 6 + 8 * u(rng);
  s.launch.azimuth_rad = 2 * kPi * u(rng);
  s.launch.height_m = 0.3 + u(rng);
  s.model.disc.spin_hz = 200 + 3800 * u(rng);
  return s;
}

const Formulation kAll[] = {Formulation::kThesis, Formulation::kThesisAtan2, Formulation::kVector};

// The lane right-hand sides are dynamics.h's in other variables: compare at random states.
TEST(BatchDynamics, LaneRhsEqualsTheScalarRhs) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  const FlightSpec spec = Preset("ruellia-notebook");
  const ModelConstants<double> k = MakeConstants(spec.model);
  for (bool atan2_revision : {false, true}) {
    ThesisLaneRhs<4> lanes;
    for (int i = 0; i < 4; ++i) lanes.k.Set(i, k);
    lanes.atan2_revision = atan2_revision;
    const ThesisRhs<double> scalar{k, atan2_revision};
    for (int trial = 0; trial < 50; ++trial) {
      Lanes<4> s[10], d[10];
      ThesisRhs<double>::State ref[4];
      for (int i = 0; i < 4; ++i) {
        ThesisRhs<double>::State x;
        for (int c = 0; c < 8; ++c) x[c] = 10 * u(rng);
        ref[i] = x;
        const double radius = 0.5 + std::abs(u(rng));  // any radius: normalised where read
        s[0][i] = radius * std::sin(x[0]);
        s[1][i] = radius * std::cos(x[0]);
        s[2][i] = std::sin(x[1]) / radius;
        s[3][i] = std::cos(x[1]) / radius;
        for (int c = 2; c < 8; ++c) s[c + 2][i] = x[c];
      }
      int bad[4] = {0, 0, 0, 0};
      lanes(s, d, bad);
      for (int i = 0; i < 4; ++i) {
        ASSERT_EQ(bad[i], kLaneOk);
        const ThesisRhs<double>::State want = scalar(ref[i]);
        // d(sin α)/dt = cos α α': recover α' and φ' from the normalised points.
        const double ra = std::hypot(s[0][i], s[1][i]), rp = std::hypot(s[2][i], s[3][i]);
        const double dalpha = (s[1][i] * d[0][i] - s[0][i] * d[1][i]) / ra;
        const double dphi = (s[3][i] * d[2][i] - s[2][i] * d[3][i]) / rp;
        EXPECT_NEAR(dalpha, want[0], 1e-10 * (1 + std::abs(want[0])));
        EXPECT_NEAR(dphi, want[1], 1e-10 * (1 + std::abs(want[1])));
        // The radius is a constant of the motion.
        EXPECT_NEAR(s[0][i] * d[0][i] + s[1][i] * d[1][i], 0, 1e-9 * (1 + std::abs(want[0])));
        for (int c = 2; c < 8; ++c) {
          EXPECT_NEAR(d[c + 2][i], want[c], 1e-10 * (1 + std::abs(want[c]))) << c;
        }
      }
    }
  }
  VectorLaneRhs<2> lanes;
  for (int i = 0; i < 2; ++i) lanes.k.Set(i, k);
  const VectorRhs<double> scalar{k};
  for (int trial = 0; trial < 100; ++trial) {
    Lanes<2> s[9], d[9];
    VectorRhs<double>::State ref[2];
    for (int i = 0; i < 2; ++i) {
      for (int c = 0; c < 9; ++c) ref[i][c] = s[c][i] = 10 * u(rng);
    }
    if (trial == 0) {  // at rest: no aerodynamics
      for (int c = 3; c < 6; ++c) ref[0][c] = s[c][0] = 0;
    }
    lanes(s, d, nullptr);
    for (int i = 0; i < 2; ++i) {
      const VectorRhs<double>::State want = scalar(ref[i]);
      for (int c = 0; c < 9; ++c) {
        EXPECT_NEAR(d[c][i], want[c], 1e-10 * (1 + std::abs(want[c]))) << c;
      }
    }
  }
}

TEST(BatchDynamics, BrokenThesisFramesAreFlaggedPerLane) {
  const ModelConstants<double> k = MakeConstants(Preset("ruellia-notebook").model);
  ThesisLaneRhs<2> lanes;
  for (int i = 0; i < 2; ++i) lanes.k.Set(i, k);
  Lanes<2> s[10], d[10];
  for (int c = 0; c < 10; ++c) s[c] = Lanes<2>(0.5);
  s[7][1] = 0;  // lane 1: vertical velocity (vx = vz = 0)
  s[9][1] = 0;
  int bad[2] = {0, 0};
  lanes(s, d, bad);
  EXPECT_EQ(bad[0], kLaneOk);
  EXPECT_EQ(bad[1], kBadVertical);
  for (int c = 0; c < 10; ++c) EXPECT_TRUE(std::isfinite(d[c][0]) && std::isfinite(d[c][1]));
}

// Random flights of every formulation: the batched ranges, times and apexes agree with the
// per-flight integrator at the same tolerance, to within the integration error.
TEST(SimulateBatch, AgreesWithTheScalarIntegratorOnRandomFlights) {
  std::mt19937 rng(2024);
  IntegratorOptions opt;
  opt.rtol = 1e-6;
  opt.atol = 1e-8;
  IntegratorOptions tight;
  tight.rtol = 1e-11;
  tight.atol = 1e-13;
  for (Formulation f : kAll) {
    std::vector<FlightSpec> specs;
    for (int i = 0; i < 61; ++i) specs.push_back(RandomFlight(rng, f));
    BatchStats stats;
    const std::vector<FlightResult> batch = SimulateBatch(specs, opt, &stats);
    ASSERT_EQ(batch.size(), specs.size());
    EXPECT_EQ(stats.flights, 61);
    double worst = 0;
    int landed = 0;
    for (std::size_t i = 0; i < specs.size(); ++i) {
      const FlightResult ref = Simulate(specs[i], tight);
      ASSERT_EQ(batch[i].landed, ref.landed) << i << " " << batch[i].status << " / " << ref.status;
      if (!ref.landed) continue;
      ++landed;
      // Measured worst range error at rtol 1e-6 over these flights is ~2e-5 m (thesis forms:
      // ranges ~5-15 m); 1e-4 m leaves room for other seeds without hiding a wrong event.
      EXPECT_NEAR(batch[i].range_m, ref.range_m, 1e-4) << FormulationName(f) << " " << i;
      // Flights of the atan2 revision last up to ~5 s; their landing times differ by up to
      // 7.4e-5 s (measured), the landing velocity by 1.2e-4 m/s.
      EXPECT_NEAR(batch[i].flight_time_s, ref.flight_time_s, 2e-4);
      EXPECT_NEAR(batch[i].downrange_m, ref.downrange_m, 1e-4);
      EXPECT_NEAR(batch[i].lateral_m, ref.lateral_m, 1e-4);
      EXPECT_NEAR(batch[i].apex_height_m, ref.apex_height_m, 1e-5);
      EXPECT_NEAR(batch[i].apex_time_s, ref.apex_time_s, 1e-4);
      EXPECT_NEAR((batch[i].landing_velocity - ref.landing_velocity).norm(), 0, 5e-4);
      EXPECT_GT(batch[i].steps, 5);
      worst = std::max(worst, std::abs(batch[i].range_m - ref.range_m));
    }
    EXPECT_GT(landed, 50) << FormulationName(f);
    std::printf("  %s: %d flights, worst range difference %.2e m, %.0f RHS/flight\n",
                FormulationName(f).c_str(), landed, worst,
                static_cast<double>(stats.rhs_evals) / stats.flights);
  }
}

// Lanes that fail, never land or land at once, mixed with ones that land: each flight ends as it
// does alone, and alone it ends bit for bit as in the mix.
TEST(SimulateBatch, FailingAndNonLandingLanesMixWithLandingOnes) {
  std::mt19937 rng(5);
  IntegratorOptions opt;
  opt.rtol = 1e-6;
  opt.atol = 1e-8;
  opt.t_max_s = 8.0;
  std::vector<FlightSpec> specs;
  std::vector<int> kind;  // 0 lands, 1 no landing, 2 fails, 3 lands at once
  for (int i = 0; i < 40; ++i) {
    FlightSpec s = RandomFlight(rng, i % 3 == 0 ? Formulation::kThesis : Formulation::kVector);
    int k = 0;
    if (i % 5 == 1) {  // too high to land in 8 s
      s.launch.height_m = 500;
      k = 1;
    } else if (i % 7 == 2) {  // thesis straight up: the frame breaks at once
      s.formulation = Formulation::kThesis;
      s.launch.beta_rad = 90 * kDegToRad;
      k = 2;
    } else if (i % 11 == 3) {
      s.launch.height_m = 0;
      s.launch.beta_rad = -10 * kDegToRad;
      k = 3;
    }
    specs.push_back(s);
    kind.push_back(k);
  }
  const std::vector<FlightResult> mixed = SimulateBatch(specs, opt);
  for (std::size_t i = 0; i < specs.size(); ++i) {
    const FlightResult ref = Simulate(specs[i], opt);
    const FlightResult alone = SimulateBatch(std::vector<FlightSpec>{specs[i]}, opt).front();
    const FlightResult& r = mixed[i];
    EXPECT_EQ(r.landed, ref.landed) << i;
    EXPECT_EQ(r.status, ref.status) << i;
    EXPECT_EQ(r.landed, kind[i] == 0 || kind[i] == 3) << i;
    if (kind[i] == 1) {
      EXPECT_EQ(r.flight_time_s, 8.0);
    }
    if (kind[i] == 2) {
      EXPECT_NE(r.status.find("vertical velocity"), std::string::npos);
    }
    if (kind[i] == 3) {
      EXPECT_EQ(r.flight_time_s, 0);
      EXPECT_EQ(r.range_m, 0);
    }
    if (kind[i] == 0) {
      EXPECT_NEAR(r.range_m, ref.range_m, 1e-4) << i;
    }
    EXPECT_NEAR(r.apex_height_m, ref.apex_height_m, 1e-5) << i;
    // Independent of the other lanes, bit for bit.
    EXPECT_EQ(alone.landed, r.landed);
    EXPECT_EQ(alone.range_m, r.range_m) << i;
    EXPECT_EQ(alone.flight_time_s, r.flight_time_s) << i;
    EXPECT_EQ(alone.apex_height_m, r.apex_height_m) << i;
    EXPECT_EQ(alone.steps, r.steps) << i;
  }
}

// The AVX2+FMA copy (where the CPU has it) fuses multiply-adds, so it rounds differently from
// the generic copy: the two agree to within the integration error, as the batch and Simulate()
// do in the test above, and on how every flight ends.
TEST(SimulateBatch, InstructionSetsAgreeToTheIntegrationError) {
  if (BatchInstructionSet() == "generic") GTEST_SKIP() << "no AVX2+FMA copy on this CPU";
  std::mt19937 rng(9);
  IntegratorOptions opt;
  opt.rtol = 1e-6;
  opt.atol = 1e-8;
  for (Formulation f : kAll) {
    std::vector<FlightSpec> specs;
    for (int i = 0; i < 20; ++i) specs.push_back(RandomFlight(rng, f));
    BatchOptions generic;
    generic.allow_avx2 = false;
    const auto a = SimulateBatch(specs, opt, nullptr, generic);
    const auto b = SimulateBatch(specs, opt);
    // No test that the copies differ in their bits: at -O1 (the sanitizer build) GCC forms no
    // fused multiply-adds, and the two copies then agree bit for bit (measured: 20 of 20 ranges
    // per formulation); in the -O3 build 54 of the 60 ranges differed.
    for (std::size_t i = 0; i < specs.size(); ++i) {
      EXPECT_EQ(a[i].landed, b[i].landed) << i;
      EXPECT_EQ(a[i].status, b[i].status) << i;
      EXPECT_NEAR(a[i].range_m, b[i].range_m, 1e-4) << FormulationName(f) << " " << i;
      EXPECT_NEAR(a[i].flight_time_s, b[i].flight_time_s, 1e-4) << FormulationName(f) << " " << i;
    }
  }
}

TEST(SimulateBatch, RefusesWhatItCannotRun) {
  IntegratorOptions cv;
  cv.kind = IntegratorKind::kCvode;
  EXPECT_THROW(SimulateBatch({Preset("ruellia")}, cv), InvalidArgument);
  IntegratorOptions opt;
  FlightSpec bad = Preset("ruellia");
  bad.model.disc.radius_m = -1;
  EXPECT_THROW(SimulateBatch({bad}, opt), InvalidArgument);
  auto next = [](FlightSpec* s, long* tag) {
    *s = Preset("ruellia");
    s->formulation = Formulation::kThesis;
    *tag = 0;
    return true;
  };
  EXPECT_THROW(SimulateBatch(Formulation::kVector, opt, next, [](long, FlightResult&&) {}),
               InvalidArgument);
}

}  // namespace
}  // namespace disc
