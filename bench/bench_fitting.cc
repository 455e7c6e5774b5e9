// Wall time of discfit's shooting fit (issue 3): one track and a 50-track joint fit, with exact
// Jacobians (automatic differentiation through the Dormand-Prince integrator) and with central
// finite differences for comparison. Targets on the project machine: one track < 50 ms,
// 50 tracks < 5 s (issue 3), 50 tracks 3-D <= 1 s on 2 threads (issue 12). Usage: bench_fitting
// [repeats=5] [threads=1] [rtol=1e-8] [atol=1e-10]
//
// Measured 2026-12-17 (session 7, issue 12 part 3), `bench_fitting 1 2`, the session's start
// (de612c9) and this build back to back on a quiet machine in its slow phase (per-flight sweeps
// of bench_model at their slow-phase 21 s), two pairs: 50 tracks 3-D joint 2.21, 2.53, 3.09,
// 2.45 s -> 1.12, 1.27, 1.27, 1.14 s (target 1 s: not met in this phase); 2-D joint 0.78, 0.85
// -> 0.44, 0.51 s. Stages of the 3-D fit, old -> new (s): ballistic starts 0.24 -> 0.11,
// orientation 0.19 -> 0.12, spin sense 0.91 -> 0.34, e probe 0.50 -> 0.12, full fit 0.35 ->
// 0.25, formulation check 0.24 -> 0.20; counted iterations 18 -> 7, same estimates. What
// changed (fitting/fit.cc, model/rk.h, model/dynamics.h, ballistic/ballistic.cc): C_M's bound
// as an active set in the pre-fits (the spin-sense trials of the other sense crawled along it:
// 1555 -> 549 iterations, each trial at the same or a lower cost), stage 1 from the joint
// spin-sense fit and to the pre-fit tolerance, double x Jet products in the integrator and the
// right-hand sides, the ballistic point mass at one RK4 step per frame, and the coefficients'
// covariance from the Jacobian analysis already made.
// Measured 2026-12-17 (session 8, issue 12 part 3): the Jacobian analysis of the e probe and of
// the full fit inverts the arrow-shaped J^T J by blocks (fitting/fit_stages.h) instead of two
// serial 503x503 eigen-decompositions, and the ballistic starts' outlier rounds stop at a chi^2
// change of 1e-3 (ballistic/ballistic.cc). `bench_fitting 1 2`, the session's start (349f387,
// /work/wt/s8start) and this build alternating, three pairs: 50 tracks 3-D joint 1.20 -> 0.82,
// 1.14 -> 0.85, 0.89 -> 0.78 s. The same fit as a whole process (the fit50 driver: 50 tracks made
// and fitted on 2 threads), `farm-bench -n 10` paired, in the machine's slow phase: median 1.161
// -> 0.948 s wall (0.83x pair by pair), cpu 1.98 -> 1.74 s. Stages on 2 threads (s): ballistic
// starts 0.11 -> 0.07-0.09, e probe 0.12 -> 0.05, full fit 0.25 -> 0.13-0.18; the estimates
// the same to the printed digits. Target 1 s: met, with little margin in the slow phase. Tried
// and not kept: -march=native. With Eigen's AVX packets the fit ran 1.4x faster on one thread,
// but Eigen then aligns its heap blocks to 32 bytes with its own allocator, while the prebuilt
// Ceres (libceres.a, 16 bytes, plain malloc) shares Eigen's out-of-line functions at link time:
// discfit freed a block that Ceres's copy of MatrixXd::resize had allocated and crashed
// (valgrind: a read 8 bytes before a malloc block). With Eigen's vectorisation off
// (EIGEN_DONT_VECTORIZE, which keeps the allocation as Ceres's) and -march=native only 1.1x.
// Again at the end of the session (17:04, the machine in its slow phase: the start's figures
// those of session 7's slow phase), three alternating pairs: 1.29 -> 0.80, 1.14 -> 0.85, 1.16 ->
// 0.73 s.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "fitting/fit.h"
#include "fitting/synthetic.h"
#include "model/params.h"

namespace {

using disc::FitOptions;
using disc::FitResult;
using disc::Track;

std::vector<Track> MakeTracks(int n, bool has_z) {
  std::vector<Track> tracks;
  for (int i = 0; i < n; ++i) {
    disc::FlightSpec spec = disc::Preset("ruellia");
    spec.launch.speed_m_s = 9.0 + 6.0 * (i % 11) / 10.0;
    spec.launch.beta_rad = (25.0 + 35.0 * (i % 7) / 6.0) * disc::kDegToRad;
    spec.launch.alpha0_rad = (has_z ? 2.0 + 10.0 * (i % 5) / 4.0 : 0.0) * disc::kDegToRad;
    spec.launch.phi0_rad = (has_z ? 250.0 + 5.0 * (i % 4) : 270.0) * disc::kDegToRad;
    disc::SyntheticTrackOptions so;  // 2000 frames/s, 60 ms, 0.3 mm noise
    so.seed = 100 + i;
    so.has_z = has_z;
    tracks.push_back(disc::MakeSyntheticTrack(spec, so, "bench-" + std::to_string(i)));
  }
  return tracks;
}

struct Timing {
  double median_s = 0, min_s = 0;
  FitResult last;
};

Timing Time(const std::vector<Track>& tracks, const FitOptions& o, int repeats) {
  std::vector<double> t;
  Timing out;
  for (int r = 0; r < repeats; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    out.last = disc::FitTracks(tracks, o);
    t.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  std::sort(t.begin(), t.end());
  out.median_s = t[t.size() / 2];
  out.min_s = t.front();
  return out;
}

void Report(const char* what, const Timing& t, double target_s) {
  const FitResult& r = t.last;
  std::printf(
      "%-44s median %9.4f s  min %9.4f s  target %5.2f s %-4s  C_D %.4f±%.4f  C_M %.4f±%.4f"
      "  e %s  %s, %d it\n",
      what, t.median_s, t.min_s, target_s, t.median_s <= target_s ? "ok" : "SLOW", r.c_d.value,
      r.c_d.std_error, r.c_m.value, r.c_m.std_error,
      r.e.identifiable ? (std::to_string(r.e.value) + "±" + std::to_string(r.e.std_error)).c_str()
                       : "n/i",
      r.converged ? "converged" : "NOT CONVERGED", r.iterations);
  std::printf("%-44s", "  stages (wall s, last run):");
  for (const auto& [stage, sec] : r.stage_time_s) std::printf("  %s %.3f", stage.c_str(), sec);
  std::printf("\n");
}

}  // namespace

int main(int argc, char** argv) {
  const int repeats = argc > 1 ? std::max(1, std::atoi(argv[1])) : 5;
  const int threads = argc > 2 ? std::max(1, std::atoi(argv[2])) : 1;
  FitOptions o;
  const disc::FlightSpec p = disc::Preset("ruellia");
  o.disc = p.model.disc;
  o.air = p.model.air;
  o.start = p.model.coef;
  o.num_threads = threads;
  if (argc > 3) o.rtol = std::atof(argv[3]);
  if (argc > 4) o.atol = std::atof(argv[4]);
  std::printf(
      "bench_fitting: %d repeats, %d thread(s), rtol %g, atol %g; tracks: ruellia seed, 2000 "
      "frames/s, 60 ms, "
      "0.3 mm noise; truth C_D 0.301, C_M 0.035, e 0.5\n",
      repeats, threads, o.rtol, o.atol);
  const std::vector<Track> one2 = MakeTracks(1, false), one3 = MakeTracks(1, true);
  const std::vector<Track> fifty2 = MakeTracks(50, false), fifty3 = MakeTracks(50, true);
  for (bool fd : {false, true}) {
    o.numeric_jacobian = fd;
    const std::string j = fd ? "central differences" : "autodiff";
    Report(("1 track 2-D, " + j).c_str(), Time(one2, o, repeats), 0.05);
    Report(("1 track 3-D (orientation fitted), " + j).c_str(), Time(one3, o, repeats), 0.05);
    Report(("50 tracks 2-D joint, " + j).c_str(), Time(fifty2, o, std::max(1, repeats / 2)), 5.0);
    // Issue 12: a 50-track joint 3-D fit in <= 1 s on 2 cores.
    Report(("50 tracks 3-D joint, " + j).c_str(), Time(fifty3, o, std::max(1, repeats / 2)), 1.0);
  }
  return 0;
}
