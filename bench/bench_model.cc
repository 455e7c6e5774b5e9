// Benchmark of the flight model (issue 2): flights per second per core for the ruellia preset
// with both integrators, accuracy of the fast integrator against CVODE at tight tolerance on a
// sample of the Table 4.4 grid, and the wall time of the whole Table 4.4 sweep.
//
//   bench_model [--quick] [--rtol R] [--threads N]
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <random>
#include <sstream>
#include <string>
#include <thread>

#include "apps/discsim.h"
#include "model/simulate.h"

using namespace disc;
using Clock = std::chrono::steady_clock;

static double Seconds(Clock::time_point a) {
  return std::chrono::duration<double>(Clock::now() - a).count();
}

int main(int argc, char** argv) {
  bool quick = false;
  double rtol = 1e-6;  // the discsim sweep default
  int threads = static_cast<int>(std::thread::hardware_concurrency());
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--quick"))
      quick = true;
    else if (!std::strcmp(argv[i], "--rtol") && i + 1 < argc)
      rtol = std::atof(argv[++i]);
    else if (!std::strcmp(argv[i], "--threads") && i + 1 < argc)
      threads = std::atoi(argv[++i]);
    else {
      std::fprintf(stderr, "usage: bench_model [--quick] [--rtol R] [--threads N]\n");
      return 2;
    }
  }
  std::printf("bench_model: %u hardware threads, sweep rtol %.0e\n",
              std::thread::hardware_concurrency(), rtol);

  // 1. Flights per second on one core: ruellia preset, phi0 = 90..270 step 10, both integrators.
  for (const char* model : {"vector", "thesis"}) {
    for (IntegratorKind kind : {IntegratorKind::kRungeKutta, IntegratorKind::kCvode}) {
      FlightSpec s = Preset("ruellia");
      s.formulation = ParseFormulation(model);
      IntegratorOptions o;
      o.kind = kind;
      o.rtol = rtol;
      o.atol = rtol / 100;
      long flights = 0, rhs = 0;
      const auto t0 = Clock::now();
      do {
        for (int phi = 90; phi <= 270; phi += 10) {
          s.launch.phi0_rad = phi * kDegToRad;
          const FlightResult r = Simulate(s, o);
          rhs += r.rhs_evals;
          ++flights;
        }
      } while (Seconds(t0) < (quick ? 0.3 : 1.5));
      const double el = Seconds(t0);
      std::printf("  %-7s %-6s rtol %.0e: %8.0f flights/s/core  (%.1f us/flight, %ld RHS/flight)\n",
                  model, IntegratorName(kind).c_str(), rtol, flights / el, 1e6 * el / flights,
                  rhs / flights);
    }
  }

  // 2. Accuracy on a random sample of the Table 4.4 grid (thesis model, ruellia-notebook):
  //    fast integrator at the sweep tolerance against CVODE at rtol 1e-12.
  {
    std::mt19937 rng(44);
    const int n = quick ? 40 : 300;
    double max_diff = 0, sum_diff = 0;
    int compared = 0;
    for (int i = 0; i < n; ++i) {
      FlightSpec s = Preset("ruellia-notebook");
      s.formulation = Formulation::kThesis;
      s.launch.phi0_rad = (90 + 2.5 * (rng() % 73)) * kDegToRad;
      s.launch.beta_rad = (2.0 * (rng() % 33)) * kDegToRad;
      s.model.disc.spin_hz = 200 + 100.0 * (rng() % 39);
      const double hs[] = {1, 0.75, 0.5};
      s.launch.height_m = hs[rng() % 3];
      IntegratorOptions fast;
      fast.rtol = rtol;
      fast.atol = rtol / 100;
      IntegratorOptions ref;
      ref.kind = IntegratorKind::kCvode;
      ref.rtol = 1e-12;
      ref.atol = 1e-14;
      ref.max_steps = 2000000;
      const FlightResult a = Simulate(s, fast), b = Simulate(s, ref);
      if (!a.landed || !b.landed) continue;
      const double d = std::abs(a.range_m - b.range_m);
      max_diff = std::max(max_diff, d);
      sum_diff += d;
      ++compared;
    }
    std::printf(
        "  accuracy (Table 4.4 sample of %d, thesis model): |range rk45 - range cvode@1e-12| "
        "max %.2e m, mean %.2e m  (target <= 1e-3 m)\n",
        compared, max_diff, sum_diff / std::max(1, compared));
  }

  // 3. The whole Table 4.4 sweep (281,853 flights) through discsim sweep's own code path.
  SweepOptions so;
  so.setup.preset = "ruellia-notebook";
  so.setup.model = "thesis";
  so.setup.rtol = rtol;
  so.phi_deg = "90:270:2.5";
  so.beta_deg = quick ? "0:64:8" : "0:65:2";
  so.spin_hz = quick ? "200:4000:500" : "200:4000:100";
  so.height_m = "1,0.75,0.5";
  so.threads = threads;
  so.progress = false;
  const std::string dir = (std::filesystem::temp_directory_path() / "bench_model_sweep").string();
  std::filesystem::create_directories(dir);
  so.out = dir + "/table44.csv";
  std::filesystem::remove(so.out + ".partial");
  std::ostringstream out, err;
  const auto t0 = Clock::now();
  const int rc = RunSweep(so, out, err);
  const double el = Seconds(t0);
  std::printf("  Table 4.4 sweep%s: rc %d, %.1f s wall on %d threads\n%s",
              quick ? " (quick subset)" : "", rc, el, threads, out.str().c_str());
  std::filesystem::remove_all(dir);
  return rc;
}
