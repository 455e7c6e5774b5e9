// Benchmark of the flight model (issues 2 and 12), old and new paths side by side in one run:
//   1. flights/s on one core and RHS evaluations per flight, per formulation, for the per-flight
//      integrator (model/simulate.h) and the batched one (model/batch_simulate.h), at the sweep
//      tolerance, on a random sample of the Table 4.4 grid;
//   2. the floating-point limit: the batched right-hand side alone, timed in its lanes, bounds the
//      flights/s an integrator needing that many evaluations per flight can reach;
//   3. accuracy: the range of every path against CVODE at rtol 1e-12 on a random sample (>= 300
//      flights) of the Table 4.4 grid, per formulation;
//   4. the whole Table 4.4 sweep (281,853 flights) through discsim sweep's own code, per
//      formulation, per-flight and batched.
//
//   bench_model [--quick] [--rtol R] [--threads N] [--sample N] [--no-grid]
//
// Measured 2026-12-17 (session 7, issue 12 part 1) on this 2-core machine while others used it:
// its speed drifted 2-3x within minutes, so old and new binaries ran back to back, alternating.
//   whole Table 4.4 sweep, `discsim sweep ... -j 2` (281,853 flights), best of 3 alternating:
//     thesis 10.91 -> 7.87 s, thesis-atan2 13.86 -> 8.21 s, vector 8.48 -> 5.63 s wall (the
//     old binary at the machine's fast speed: 6.52 / 6.54 / 5.14 s, which scales to about
//     4.7 / 3.9 / 3.4 s; at half speed the 5 s target is missed); best of 2 later, slower still:
//     19.60 -> 8.44, 21.18 -> 10.01, 16.92 -> 8.95 s;
//   `bench_model --threads 2`, new then old (the machine sped up in between): section 3 batched
//     6.09 / 7.76 / 6.18 s new, 5.86 / 6.33 / 4.92 s old, but per-flight / batched in the same
//     run 8.7x / 9.3x / 3.4x new against 6.3x / 5.1x / 2.2x old;
//   section 1, batched flights/s on one core, two alternating pairs (--no-grid): thesis 22k, 25k
//     -> 46k, 52k; thesis-atan2 20k, 21k -> 49k, 47k; vector 23k, 28k -> 41k, 61k; RHS ns per
//     lane thesis 27 -> 13, thesis-atan2 28-31 -> 14, vector 13.5-14.5 -> 10.4-10.9;
//   section 2 unchanged: batched max 1.46e-05 / 1.49e-05 / 1.59e-05 m from CVODE; thesis-atan2
//     lanes still busy only 79 % there (not investigated);
//   instructions (valgrind callgrind) of a 3,774-flight thesis slice: 1.40 G -> 1.09 G, of which
//     0.56 G is discsim's start (dynamic linking of 246 shared libraries, OpenCV's among them);
//   fused multiply-add alone, one-thread sweep of 29,565 thesis flights (--spin-hz
//     200:4000:300), best of 6 alternating: 2.41 s user without, 2.13 s with; ranges move by at
//     most 7e-13 m (2,660 flights per formulation against the old binary's).
// Then on a quiet machine (the lead, after the merge, 13:46-13:49): `bench_model --threads 2`, the
// session's start (de612c9) and this build back to back, per-flight sweeps at their slow-phase
// 20-22 s in both: section 3 batched 6.57 / 7.10 / 5.42 s -> 4.24 / 4.53 / 3.32 s wall (thesis,
// thesis-atan2, vector: target <= 5 s met); section 1 batched 24k / 22k / 30k -> 38k / 36k / 48k
// flights/s/core, 43 / 43 / 35 % of the right-hand-side limit; section 2 unchanged.
// What changed: the lanes' comparisons and selects became bit operations that GCC vectorises
// (the thesis right-hand side had scalar compares and branches: model/lanes.h), the AVX2 copy
// fuses multiply-adds (model/batch_simulate.cc), and the stage sums skip a72 = 0 from a table
// instead of testing every coefficient. In the new thesis sweep the integrator is 85 % of the
// samples (perf), the sweep's rows and files 3-4 %, its start about 0.2 s and the single-threaded
// writing of the files at the end about 0.2 s (strace).
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "apps/discsim.h"
#include "model/batch_simulate.h"
#include "model/simulate.h"

using namespace disc;
using Clock = std::chrono::steady_clock;

namespace {

double Seconds(Clock::time_point a) {
  return std::chrono::duration<double>(Clock::now() - a).count();
}

// Random points of the Table 4.4 grid (ruellia-notebook): phi 90:270:2.5, beta 0:65:2,
// spin 200:4000:100, heights 1, 0.75, 0.5.
std::vector<FlightSpec> Table44Sample(int n, Formulation f, unsigned seed) {
  std::mt19937 rng(seed);
  std::vector<FlightSpec> out;
  for (int i = 0; i < n; ++i) {
    FlightSpec s = Preset("ruellia-notebook");
    s.formulation = f;
    s.launch.phi0_rad = (90 + 2.5 * (rng() % 73)) * kDegToRad;
    s.launch.beta_rad = (2.0 * (rng() % 33)) * kDegToRad;
    s.model.disc.spin_hz = 200 + 100.0 * (rng() % 39);
    const double hs[] = {1, 0.75, 0.5};
    s.launch.height_m = hs[rng() % 3];
    out.push_back(s);
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  bool quick = false, grid = true;
  double rtol = 1e-6;  // the discsim sweep default
  int threads = static_cast<int>(std::thread::hardware_concurrency());
  int sample = 300;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--quick")) {
      quick = true;
    } else if (!std::strcmp(argv[i], "--no-grid")) {
      grid = false;
    } else if (!std::strcmp(argv[i], "--rtol") && i + 1 < argc) {
      rtol = std::atof(argv[++i]);
    } else if (!std::strcmp(argv[i], "--threads") && i + 1 < argc) {
      threads = std::atoi(argv[++i]);
    } else if (!std::strcmp(argv[i], "--sample") && i + 1 < argc) {
      sample = std::atoi(argv[++i]);
    } else {
      std::fprintf(stderr,
                   "usage: bench_model [--quick] [--rtol R] [--threads N] [--sample N] "
                   "[--no-grid]\n");
      return 2;
    }
  }
  if (quick) sample = std::min(sample, 60);
  IntegratorOptions fast;
  fast.rtol = rtol;
  fast.atol = rtol / 100;
  std::printf("bench_model: %u hardware threads, sweep rtol %.0e atol %.0e, %d lanes (%s)\n",
              std::thread::hardware_concurrency(), rtol, fast.atol, BatchLanes(),
              BatchInstructionSet().c_str());
  const Formulation kForms[] = {Formulation::kThesis, Formulation::kThesisAtan2,
                                Formulation::kVector};

  // 1 + 2. Speed on one core, both paths, and the right-hand side alone.
  std::printf(
      "\n1. one core, Table 4.4 sample of 2000 flights (flights/s/core, RHS evaluations/flight)\n");
  std::printf("   %-12s %12s %12s %8s %10s %12s %12s %9s\n", "model", "per-flight", "batched",
              "speedup", "RHS/flt", "RHS ns/lane", "limit flt/s", "of limit");
  for (Formulation f : kForms) {
    const std::vector<FlightSpec> specs = Table44Sample(quick ? 400 : 2000, f, 12);
    long rhs_old = 0;
    auto t0 = Clock::now();
    for (const FlightSpec& s : specs) rhs_old += Simulate(s, fast).rhs_evals;
    const double el_old = Seconds(t0);
    BatchStats st;
    t0 = Clock::now();
    SimulateBatch(specs, fast, &st);
    const double el_new = Seconds(t0);
    const double n = static_cast<double>(specs.size());
    const double rhs_per_flight = static_cast<double>(st.rhs_evals) / st.flights;
    // The limit: a flight costs at least its RHS evaluations, each at the lanes' throughput.
    const double ns = 1e9 * LaneRhsSeconds(f, quick ? 2000000 : 20000000);
    const double limit = 1e9 / (ns * rhs_per_flight);
    std::printf("   %-12s %12.0f %12.0f %7.1fx %5.0f/%-4.0f %12.2f %12.0f %8.0f%%\n",
                FormulationName(f).c_str(), n / el_old, n / el_new, el_old / el_new, rhs_old / n,
                rhs_per_flight, ns, limit, 100 * (n / el_new) / limit);
  }
  std::printf(
      "   (RHS/flt: per-flight/batched. limit = 1 / (RHS ns per lane x batched RHS per flight): "
      "the flights/s if the integrator cost nothing beyond its right-hand sides. Lane efficiency "
      "of the batched runs is in section 3.)\n");

  // 3. Accuracy: both paths at the sweep tolerance against CVODE at rtol 1e-12.
  std::printf("\n2. accuracy on a random sample of %d Table 4.4 flights per formulation:\n",
              sample);
  std::printf("   |range - range CVODE(rtol 1e-12)|, m (target <= 1e-3)\n");
  IntegratorOptions ref;
  ref.kind = IntegratorKind::kCvode;
  ref.rtol = 1e-12;
  ref.atol = 1e-14;
  ref.max_steps = 2000000;
  bool accurate = true;
  for (Formulation f : kForms) {
    const std::vector<FlightSpec> specs = Table44Sample(sample, f, 44);
    BatchStats st;
    const std::vector<FlightResult> batched = SimulateBatch(specs, fast, &st);
    double max_old = 0, max_new = 0, sum_new = 0;
    int compared = 0, disagree = 0;
    for (std::size_t i = 0; i < specs.size(); ++i) {
      const FlightResult a = Simulate(specs[i], fast), b = Simulate(specs[i], ref);
      if (a.landed != b.landed || batched[i].landed != b.landed) ++disagree;
      if (!b.landed || !a.landed || !batched[i].landed) continue;
      max_old = std::max(max_old, std::abs(a.range_m - b.range_m));
      const double d = std::abs(batched[i].range_m - b.range_m);
      max_new = std::max(max_new, d);
      sum_new += d;
      ++compared;
    }
    accurate = accurate && max_new <= 1e-3 && disagree == 0;
    std::printf(
        "   %-12s %d landed: per-flight max %.2e, batched max %.2e mean %.2e; landed/failed "
        "disagreements %d; lanes busy %.0f%%\n",
        FormulationName(f).c_str(), compared, max_old, max_new, sum_new / std::max(1, compared),
        disagree, 100.0 * st.rhs_evals / std::max(1L, st.lane_evals));
  }

  // 4. The whole Table 4.4 sweep through discsim sweep's own code path, both paths.
  int rc = 0;
  if (grid) {
    std::printf("\n3. the Table 4.4 sweep through discsim sweep, %d threads%s:\n", threads,
                quick ? " (quick subset)" : " (281,853 flights)");
    const std::string dir = (std::filesystem::temp_directory_path() / "bench_model_sweep").string();
    std::filesystem::create_directories(dir);
    for (Formulation f : kForms) {
      double wall[2] = {0, 0};
      for (int per_flight = 1; per_flight >= 0; --per_flight) {
        SweepOptions so;
        so.setup.preset = "ruellia-notebook";
        so.setup.model = FormulationName(f);
        so.setup.rtol = rtol;
        so.phi_deg = "90:270:2.5";
        so.beta_deg = quick ? "0:64:8" : "0:65:2";
        so.spin_hz = quick ? "200:4000:500" : "200:4000:100";
        so.height_m = "1,0.75,0.5";
        so.threads = threads;
        so.progress = false;
        so.per_flight = per_flight == 1;
        so.out = dir + "/table44.csv";
        std::filesystem::remove(so.out + ".partial");
        std::filesystem::remove(so.out);
        std::ostringstream out, err;
        const auto t0 = Clock::now();
        const int r = RunSweep(so, out, err);
        wall[per_flight] = Seconds(t0);
        rc = rc ? rc : r;
        if (per_flight == 0) {
          std::printf("   %-12s per-flight %6.2f s, batched %6.2f s wall (%.1fx)\n      %s",
                      FormulationName(f).c_str(), wall[1], wall[0], wall[1] / wall[0],
                      out.str().substr(0, out.str().find('\n') + 1).c_str());
        }
      }
    }
    std::filesystem::remove_all(dir);
  }
  if (!accurate) {
    std::printf("\nFAIL: a batched range is more than 1 mm from CVODE, or landed differently\n");
    return 1;
  }
  return rc;
}
