// The test bed of issue 10 (fitting/testbed.h) under every flag set: per case and flag set the
// wall time of the single-track fit, C_D, C_M and e with their 95 % intervals and reliable
// flags, whether the truth is inside; then the worst single-track fit time (target <= 1 s) and
// the coverage tally per flag set (bed cases plus `replicas` replicas each of the tilted and the
// outlier groups). With a path, the real seed track too (its truth unknown: no coverage).
// Usage: bench_fit_testbed [replicas=20] [real_track.csv|-] [threads=every core]
//                          [more_replicas=0]
// (threads: FitOptions::num_threads, as discfit's --threads, whose default is every core;
// more_replicas: replicas of the coaster and thesis groups too; the coaster fits take longest)
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <map>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "apps/common/track_csv.h"
#include "fitting/fit.h"
#include "fitting/testbed.h"
#include "model/params.h"

namespace {

using disc::CoefficientEstimate;
using disc::FitResult;
using disc::TestbedCase;

struct Tally {
  int measured = 0, reliable = 0, holding = 0, unreliable = 0, not_identifiable = 0;
  int confidently_wrong = 0;  // reliable, measured, truth outside the interval
};

struct Worst {
  double seconds = 0;
  std::string what;
  std::vector<std::pair<std::string, double>> stages;  // its stage times (FitResult)
};

std::string Coef(const CoefficientEstimate& c, double truth, bool have_truth) {
  char b[200];
  if (!c.fitted) {
    std::snprintf(b, sizeof b, "%s %.4g fixed", c.name.c_str(), c.value);
  } else if (!c.identifiable || c.std_error <= 0) {
    std::snprintf(b, sizeof b, "%s %.4g n/i%s", c.name.c_str(), c.value,
                  c.reliable ? "" : " UNRELIABLE");
  } else {
    const bool in = c.ci95_low <= truth && truth <= c.ci95_high;
    std::snprintf(b, sizeof b, "%s %.4g [%.4g, %.4g] %s%s", c.name.c_str(), c.value, c.ci95_low,
                  c.ci95_high, c.reliable ? "rel" : "UNRELIABLE",
                  have_truth ? (in ? " in" : " OUT") : "");
  }
  return b;
}

void Count(const CoefficientEstimate& c, double truth, Tally* t) {
  if (!c.fitted) return;
  if (!c.identifiable || c.std_error <= 0) {
    ++t->not_identifiable;
    return;
  }
  ++t->measured;
  if (!c.reliable) {
    ++t->unreliable;
    return;
  }
  ++t->reliable;
  const bool in = c.ci95_low <= truth && truth <= c.ci95_high;
  t->holding += in;
  t->confidently_wrong += !in;
}

int g_threads = 1;

double FitAndPrint(const std::string& name, const disc::Track& track,
                   const disc::FitOptions& options, const std::string& flags,
                   const disc::Coefficients* truth, bool print, FitResult* out, double* cpu_s) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::clock_t c0 = std::clock();
  std::string error;
  FitResult r;
  try {
    disc::FitOptions o = options;
    o.num_threads = g_threads;
    r = disc::FitTracks({track}, o);
  } catch (const std::exception& e) {
    error = e.what();
  }
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  // CPU time beside the wall time: the machine is shared, and a loaded one stretches the wall
  // time of a single-threaded fit without changing its CPU time.
  const double cpu = static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
  if (cpu_s != nullptr) *cpu_s = cpu;
  if (print) {
    if (!error.empty()) {
      std::printf("%-11s %-20s %6.3f s (cpu %6.3f s)  FAILED: %s\n", name.c_str(), flags.c_str(), s,
                  cpu, error.c_str());
    } else {
      const disc::TrackFit& tf = r.tracks.at(0);
      const bool ht = truth != nullptr;
      std::printf(
          "%-11s %-20s %6.3f s (cpu %6.3f s) %3d it %-4s  %s  %s  %s  rms %.3g mm inl %.3g mm dw "
          "%zu %s  a0 "
          "%.1f p0 %.1f\n",
          name.c_str(), flags.c_str(), s, cpu, r.iterations, r.converged ? "conv" : "NOTC",
          Coef(r.c_d, ht ? truth->c_d : 0, ht).c_str(),
          Coef(r.c_m, ht ? truth->c_m : 0, ht).c_str(), Coef(r.e, ht ? truth->e : 0, ht).c_str(),
          tf.rms_residual_m * 1e3, tf.rms_inlier_residual_m * 1e3, tf.n_downweighted,
          tf.model_follows ? "follows" : "MISFIT", tf.alpha0_rad / disc::kDegToRad,
          tf.phi0_rad / disc::kDegToRad);
    }
  }
  if (out != nullptr) *out = error.empty() ? r : FitResult{};
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  const int replicas = argc > 1 ? std::max(0, std::atoi(argv[1])) : 20;
  const std::string real = argc > 2 && std::string(argv[2]) != "-" ? argv[2] : "";
  g_threads = argc > 3 ? std::max(1, std::atoi(argv[3]))
                       : std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  const int more_replicas = argc > 4 ? std::max(0, std::atoi(argv[4])) : 0;
  std::printf(
      "bench_fit_testbed: issue 10 test bed, %d replicas each of tilted and outliers, %d each "
      "of coaster and thesis; %d thread(s) per fit; one single-track fit per line, target <= 1 s\n"
      "columns: case, flag set, wall time, iterations, converged, C_D, C_M, e (value [95 %% "
      "interval] reliable, truth in/OUT), rms, inlier rms, down-weighted points, model follows, "
      "alpha0 and phi0 (deg)\n",
      replicas, more_replicas, g_threads);
  std::vector<TestbedCase> bed = disc::MakeTestbed();
  const std::size_t n_bed = bed.size();
  for (TestbedCase& c : disc::MakeTestbedReplicas(disc::TestbedGroup::kTilted, replicas, 5001)) {
    c.name = "rep-" + c.name;
    bed.push_back(std::move(c));
  }
  for (TestbedCase& c : disc::MakeTestbedReplicas(disc::TestbedGroup::kOutliers, replicas, 6001)) {
    c.name = "rep-" + c.name;
    bed.push_back(std::move(c));
  }
  for (TestbedCase& c :
       disc::MakeTestbedReplicas(disc::TestbedGroup::kCoaster, more_replicas, 7001)) {
    c.name = "rep-" + c.name;
    bed.push_back(std::move(c));
  }
  for (TestbedCase& c :
       disc::MakeTestbedReplicas(disc::TestbedGroup::kThesis, more_replicas, 8001)) {
    c.name = "rep-" + c.name;
    bed.push_back(std::move(c));
  }
  Worst worst, worst_cpu;
  std::map<std::string, std::map<std::string, Tally>> tally;        // flag set -> coefficient
  std::map<std::string, std::map<std::string, Tally>> tally_group;  // group -> coefficient
  std::map<std::string, double> time_sum, time_max;
  int nonconverged = 0, fits = 0;
  for (std::size_t k = 0; k < bed.size(); ++k) {
    const TestbedCase& c = bed[k];
    for (const disc::TestbedFlagSet& fs : disc::TestbedFlagSets(c)) {
      FitResult r;
      double cpu = 0;
      const double s =
          FitAndPrint(c.name, c.track, fs.options, fs.name, &c.spec.model.coef, true, &r, &cpu);
      ++fits;
      if (!r.converged) ++nonconverged;
      time_sum[fs.name] += s;
      time_max[fs.name] = std::max(time_max[fs.name], s);
      if (s > worst.seconds) worst = {s, c.name + " [" + fs.name + "]", r.stage_time_s};
      if (cpu > worst_cpu.seconds) worst_cpu = {cpu, c.name + " [" + fs.name + "]", {}};
      const disc::Coefficients& t = c.spec.model.coef;
      Count(r.c_d, t.c_d, &tally[fs.name]["C_D"]);
      Count(r.c_m, t.c_m, &tally[fs.name]["C_M"]);
      Count(r.e, t.e, &tally[fs.name]["e"]);
      const std::string g = disc::TestbedGroupName(c.group) + (k >= n_bed ? " (replicas)" : "");
      Count(r.c_d, t.c_d, &tally_group[g]["C_D"]);
      Count(r.c_m, t.c_m, &tally_group[g]["C_M"]);
      Count(r.e, t.e, &tally_group[g]["e"]);
    }
  }
  if (!real.empty()) {
    if (!std::ifstream(real)) {
      std::printf("real track %s not found: skipped\n", real.c_str());
    } else {
      const disc::TrackTable table = disc::ReadTrackCsv(real);
      disc::ValidateTrack(table, 10);
      disc::Track t;
      t.name = real;
      const std::vector<double> ts = table.Values("t_s"), x = table.Values("x_m"),
                                y = table.Values("y_m");
      for (std::size_t i = 0; i < ts.size(); ++i) {
        t.t_s.push_back(ts[i]);
        t.r_m.emplace_back(x[i], y[i], 0.0);
      }
      disc::FitOptions o;
      const disc::FlightSpec p = disc::Preset("ruellia");
      o.disc = p.model.disc;
      o.air = p.model.air;
      disc::FitOptions h = o;
      h.loss = disc::LossKind::kHuber;
      disc::FitOptions f = o;
      f.orientation = disc::OrientationMode::kFit;
      for (const auto& [name, opt] : std::vector<std::pair<std::string, disc::FitOptions>>{
               {"defaults", o}, {"loss huber", h}, {"orientation fit", f}}) {
        double cpu = 0;
        const double s = FitAndPrint("real-seed", t, opt, name, nullptr, true, nullptr, &cpu);
        if (s > worst.seconds) worst = {s, "real-seed [" + name + "]", {}};
        if (cpu > worst_cpu.seconds) worst_cpu = {cpu, "real-seed [" + name + "]", {}};
      }
    }
  }
  std::printf("\n%d fits, %d not converged\n", fits, nonconverged);
  for (const auto& [name, sum] : time_sum) {
    std::printf("time %-20s mean %.3f s  max %.3f s\n", name.c_str(),
                sum / static_cast<double>(bed.size()), time_max[name]);
  }
  std::printf("worst single-track fit: %.3f s (%s), target <= 1 s: %s\n", worst.seconds,
              worst.what.c_str(), worst.seconds <= 1.0 ? "ok" : "SLOW");
  if (!worst.stages.empty()) {
    std::printf("  its stages (wall s):");
    for (const auto& [stage, sec] : worst.stages) std::printf("  %s %.3f", stage.c_str(), sec);
    std::printf("\n");
  }
  std::printf("worst single-track fit CPU time: %.3f s (%s), target <= 1 s: %s\n",
              worst_cpu.seconds, worst_cpu.what.c_str(), worst_cpu.seconds <= 1.0 ? "ok" : "SLOW");
  auto print_tally = [](const std::string& label, const std::map<std::string, Tally>& m) {
    for (const char* coef : {"C_D", "C_M", "e"}) {
      const auto it = m.find(coef);
      if (it == m.end()) continue;
      const Tally& t = it->second;
      std::printf(
          "coverage %-22s %-3s: %3d/%-3d reliable intervals hold the truth (%5.1f %%), %d "
          "confidently wrong, %d unreliable, %d not identifiable\n",
          label.c_str(), coef, t.holding, t.reliable,
          t.reliable > 0 ? 100.0 * t.holding / t.reliable : 0.0, t.confidently_wrong, t.unreliable,
          t.not_identifiable);
    }
  };
  for (const auto& [name, m] : tally) print_tally(name, m);
  for (const auto& [name, m] : tally_group) print_tally(name, m);
  return 0;
}
