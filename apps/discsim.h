// discsim: the forward simulator (fly, sweep, merge). Each command is a testable Run function;
// discsim_main.cc only parses options.
#pragma once

#include <Eigen/Core>
#include <functional>
#include <iosfwd>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "apps/common/plot.h"
#include "model/params.h"
#include "model/simulate.h"

namespace disc {

// Model setup shared by every discsim command. Precedence: preset < --coefficients file <
// explicit options (`overrides`).
struct SimSetup {
  std::string preset = "ruellia";
  std::string model = "vector";
  std::string coefficients_file;  // JSON written by discfit (apps/common/coefficients_json.h)
  // The content of such a file instead of coefficients_file (the Python module's dict).
  nlohmann::json coefficients_json;
  bool allow_unconverged = false;  // accept a coefficient file with "converged": false
  // Option name (without "--") to value, in the units the name says: phi-deg, beta-deg,
  // alpha-deg, azimuth-deg, speed, height, spin-hz, mass, radius, thickness, cd, cm, e, rho, g.
  std::map<std::string, double> overrides;
  std::vector<double> normal;  // optional n(0), lab frame, vector model only
  std::string integrator = "rk45";
  double rtol = 1e-8;
  double atol = 0;  // 0: rtol / 100
  double t_max_s = 10;
  long max_steps = 200000;
};

// Throws InvalidArgument / InputError (an unconverged coefficient file without
// allow_unconverged). Remarks for the user (a coefficient file fitted with another model than
// s.model) are appended to `warnings` when given.
FlightSpec BuildSpec(const SimSetup& s, std::vector<std::string>* warnings = nullptr);
IntegratorOptions BuildIntegrator(const SimSetup& s);  // throws InvalidArgument
// Every effective parameter as (key, value) text, for file metadata and JSON.
std::vector<std::pair<std::string, std::string>> DescribeSetup(const SimSetup& s,
                                                               const FlightSpec& spec,
                                                               const IntegratorOptions& io);
// The names accepted in SimSetup::overrides.
const std::vector<std::string>& OverrideNames();

struct TrackTable;
// The same parameters as DescribeSetup as JSON (numbers as numbers): `discsim fly --json`'s
// "parameters".
nlohmann::json SetupJson(const SimSetup& s, const FlightSpec& spec, const IntegratorOptions& io);
// The sampled trajectory of a flight as `discsim fly --trajectory` writes it (track CSV columns
// t_s, x_m, ..., gravity_y_N; no metadata).
TrackTable TrajectoryTable(const FlightResult& r);

struct FlyOptions {
  SimSetup setup;
  bool json = false;
  std::string trajectory_csv;   // write the sampled trajectory here (track CSV format)
  double dt_s = 0.001;          // trajectory sample interval
  std::vector<double> times_s;  // explicit sample times instead of dt_s (ascending)
  std::string plot_prefix;      // figures PREFIX_side.png, ... (issue 4)
  PlotOptions plot;
  std::string command_line;  // recorded in outputs
  // Replay (issue 9): fly this track of the --coefficients file (a number from 1, or its file
  // name) from its fitted launch state to its ground, in the track's own coordinates and clock
  // (--times are track times then). Empty: the preset's or the options' launch.
  std::string track;
};
// Prints a summary (or JSON) on `out`. Returns the exit code: 0 landed or not landed within
// t_max, 1 when the integration failed (message on `err`).
int RunFly(const FlyOptions& o, std::ostream& out, std::ostream& err);

// The parts of RunFly, for callers that print nothing (the Python module).
// A fitted track of a coefficient file, replayed: where its frame and clock lie.
struct FlyReplay {
  bool active = false;
  int index = 0;  // from 1
  std::string file;
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();  // simulation frame -> track coordinates
  double t0_s = 0;                                   // the track's first observation
  double ground_y_m = 0;
  nlohmann::json landing;  // what discfit predicted
};
// The flight RunFly flies: the setup's, or with o.track the replayed track's fitted launch.
struct FlyPlan {
  FlightSpec spec;
  IntegratorOptions io;
  SampleRequest req;      // o.dt_s, o.times_s (on the flight's clock)
  FlyReplay replay;       // active with o.track
  std::string coef_note;  // where the coefficients came from; empty without a coefficient file
};
// RunFly's checks and setup; its warnings go to `err` ("discsim: warning: ..." lines). Throws
// InvalidArgument / InputError as RunFly. (The --dt check of --trajectory is the caller's.)
FlyPlan PlanFly(const FlyOptions& o, std::ostream& err);
// Simulates the plan (sampling the trajectory when `sampled`); a replay's trajectory is moved
// into the track's coordinates and clock.
FlightResult FlyPlanned(const FlyPlan& p, bool sampled);
// `discsim fly --json`'s "track" member of a replay (index, file, t0_s, ground_y_m,
// landing_time_s, landing_point_m, discfit_landing); null when not a replay.
nlohmann::json ReplayJson(const FlyPlan& p, const FlightResult& r);

struct SweepOptions {
  SimSetup setup;
  // Grids: "start:stop:step" (stop included when on the grid, as Mathematica's Range), a
  // comma-separated list, or one value. Empty: the setup's single value.
  std::string phi_deg, beta_deg, spin_hz, height_m, speed_m_s;
  std::string out = "sweep.csv";
  int threads = 0;  // 0: every core
  bool resume = false;
  std::string shard = "1/1";  // K/N: rows with index % N == K-1
  // Integrate each flight alone (model/simulate.h) instead of several side by side in SIMD lanes
  // (model/batch_simulate.h; rk45 only, cvode always runs one by one). Same columns and rules;
  // ranges differ within the integration error.
  bool per_flight = false;
  bool progress = true;
  std::string plot_prefix;  // figures of the finished sweep
  PlotOptions plot;
  std::string command_line;
};
int RunSweep(const SweepOptions& o, std::ostream& out, std::ostream& err);

// The columns of the sweep CSV: index, phi0_deg, ..., status.
std::vector<std::string> SweepColumns();
// The flights of a sweep in memory, computed as RunSweep computes them (the same grid, checks
// and per-flight row), without files: o.out, resume, progress and plots are ignored. Rows are in
// index order. `keep_going(done, total)` is asked on the calling thread about every 20 ms while
// the workers fly; false stops the sweep, which then returns the finished rows with
// interrupted = true. Throws as RunSweep.
struct SweepTable {
  std::vector<std::string> columns;
  std::vector<std::vector<double>> rows;
  bool interrupted = false;
};
SweepTable ComputeSweep(const SweepOptions& o,
                        const std::function<bool(long done, long total)>& keep_going);

struct MergeOptions {
  std::vector<std::string> inputs;
  std::string out = "sweep.csv";
};
int RunMerge(const MergeOptions& o, std::ostream& out, std::ostream& err);

// Figures of a finished or merged sweep file.
struct PlotSweepOptions {
  std::string sweep_csv;
  std::string plot_prefix;
  PlotOptions plot;
};
int RunPlotSweep(const PlotSweepOptions& o, std::ostream& out, std::ostream& err);

// Parses a grid specification; `option` names the option in error messages.
std::vector<double> ParseGrid(const std::string& spec, const std::string& option);

// Path of the best-phi summary beside a sweep file: "runs/s.csv" -> "runs/s_best_phi.csv".
std::string BestPhiPath(const std::string& sweep_csv);

}  // namespace disc
