// discsim: forward simulator of the thin spinning disc model. Subcommands fly, sweep, merge.
#include <CLI/CLI.hpp>
#include <cmath>
#include <iostream>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "apps/cli/vocabulary.h"
#include "apps/discsim.h"
#ifdef DISC_HAVE_RENDER
#include "apps/render_cli.h"
#endif

namespace {

namespace cli = disc::cli;

// Launch quantities: one value in fly, a grid in sweep.
const std::vector<std::string> kLaunchGrid = {"phi-deg", "beta-deg", "spin-hz", "height", "speed"};
const std::vector<std::string> kLaunchFixed = {"alpha-deg", "azimuth-deg"};
const std::vector<std::string> kModel = {"mass", "radius", "thickness", "cd",
                                         "cm",   "e",      "rho",       "g"};

struct ModelCli {
  cli::QuantityOptions quantities;
  std::string config_file;
};

// Options shared by fly and sweep. Parameters given explicitly (or in --config) override the
// preset and the --coefficients file. In a sweep the launch quantities of fly take grids.
void AddSetupOptions(CLI::App* sub, disc::SimSetup* s, ModelCli* m, bool grid) {
  cli::AddConfigOption(sub, &m->config_file);
  sub->add_option("--preset", s->preset, "Parameter preset: coaster, ruellia, ruellia-notebook")
      ->capture_default_str();
  sub->add_option("--model", s->model, "Formulation: vector, thesis, thesis-atan2")
      ->capture_default_str();
  sub->add_option("--coefficients", s->coefficients_file,
                  "Coefficient JSON written by discfit (c_d, c_m, e, disc, spin)");
  sub->add_flag("--allow-unconverged", s->allow_unconverged,
                "Accept a coefficient file whose fit did not converge (\"converged\": false)");
  if (!grid) cli::AddQuantities(sub, kLaunchGrid, &m->quantities);
  cli::AddQuantities(sub, kLaunchFixed, &m->quantities);
  cli::AddQuantities(sub, kModel, &m->quantities);
  sub->add_option("--normal", s->normal, "Initial spin axis nx ny nz (lab frame; vector model)")
      ->expected(3);
  sub->add_option("--integrator", s->integrator, "rk45 (fast, default) or cvode (reference)")
      ->capture_default_str();
  sub->add_option("--rtol", s->rtol, "Relative tolerance")->capture_default_str();
  sub->add_option("--atol", s->atol, "Absolute tolerance (default rtol/100)");
  sub->add_option("--t-max", s->t_max_s, "Time limit of a flight (s)")->capture_default_str();
  sub->add_option("--max-steps", s->max_steps, "Step budget of a flight")->capture_default_str();
}

void AddPlotOptions(CLI::App* sub, std::string* prefix, disc::PlotOptions* p) {
  sub->add_option("--plot", *prefix, "Draw figures PREFIX_*.png (+ .dat data and .gp script)");
  sub->add_option("--plot-format", p->format, "png, svg or pdf")->capture_default_str();
  sub->add_option("--plot-width", p->width_px, "Figure width (px)")->capture_default_str();
  sub->add_option("--plot-height", p->height_px, "Figure height (px)")->capture_default_str();
}

void CollectOverrides(CLI::App* sub, const ModelCli& m, disc::SimSetup* s) {
  if (!m.config_file.empty()) cli::ApplyConfigFile(sub, m.config_file);
  for (const auto& [name, v] : m.quantities.Given()) s->overrides[name] = v;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "discsim: forward simulator of a spinning disc in flight (thesis model, MODEL.md).\n"
      "  discsim fly    one flight: summary, --json, --trajectory CSV\n"
      "  discsim sweep  a grid of launches on every core, resumable, shardable\n"
      "  discsim merge  join sweep shards into one file\n"
      "  discsim plot   figures of a sweep file\n"
      "  discsim render a simulated flight as a high-speed camera films it"};
  cli::AddVersionFlag(app);
  app.require_subcommand(1);

  disc::FlyOptions fly;
  ModelCli fly_cli;
  CLI::App* fly_cmd = app.add_subcommand(
      "fly",
      "Simulate one flight.\n"
      "Example: discsim fly --preset ruellia --height 0.05 --beta-deg 35 --t-max 0.06 --dt 1e-4 "
      "--trajectory seed.csv");
  AddSetupOptions(fly_cmd, &fly.setup, &fly_cli, false);
  fly_cmd->add_flag("--json", fly.json, "Print one JSON object instead of the summary");
  fly_cmd->add_option("--trajectory", fly.trajectory_csv,
                      "Write the trajectory (track CSV: positions, velocities, n, angles, forces)");
  fly_cmd->add_option("--dt", fly.dt_s, "Trajectory sample interval (s)")->capture_default_str();
  fly_cmd->add_option("--times", fly.times_s, "Sample the trajectory at these times (s) instead")
      ->delimiter(',');
  AddPlotOptions(fly_cmd, &fly.plot_prefix, &fly.plot);
  fly_cmd->add_option("--track", fly.track,
                      "With --coefficients: replay track K (from 1, or its file name) from its "
                      "fitted launch to its ground, in the track's coordinates and clock");

  disc::SweepOptions sweep;
  // Sweeps default to rtol 1e-6: ranges agree with CVODE at rtol 1e-12 to ~1.5e-5 m over random
  // samples of the Table 4.4 grid (bench_model). 1e-5 needs 0.69x the right-hand sides and passes
  // a 300-flight sample (1.9e-4 m), but over the whole grid some sensitive flights then move by
  // 0.12 m (measured per flight at phi0 137.5, beta0 40, spin 1100 Hz), so it is not the default.
  // `discsim fly` keeps 1e-8.
  sweep.setup.rtol = 1e-6;
  ModelCli sweep_cli;
  CLI::App* sweep_cmd = app.add_subcommand(
      "sweep",
      "Simulate a grid of launches on every core. The launch options of fly take grids here:\n"
      "start:stop:step (stop included when on the grid), a,b,c, or one value.\n"
      "Example: discsim sweep --preset ruellia --phi-deg 90:270:10 --beta-deg 0:60:10 "
      "--spin-hz 500,1500 -o sweep.csv\n"
      "Thesis Table 4.4, 281,853 flights (run slices of it with --shard K/N, join them with "
      "merge):\n"
      "Example (long): discsim sweep --preset ruellia-notebook --model thesis --phi-deg "
      "90:270:2.5 --beta-deg 0:65:2 --spin-hz 200:4000:100 --height 1,0.75,0.5 -o table44.csv");
  AddSetupOptions(sweep_cmd, &sweep.setup, &sweep_cli, true);
  cli::AddQuantityGrid(sweep_cmd, "phi-deg", &sweep.phi_deg);
  cli::AddQuantityGrid(sweep_cmd, "beta-deg", &sweep.beta_deg);
  cli::AddQuantityGrid(sweep_cmd, "spin-hz", &sweep.spin_hz);
  cli::AddQuantityGrid(sweep_cmd, "height", &sweep.height_m);
  cli::AddQuantityGrid(sweep_cmd, "speed", &sweep.speed_m_s);
  cli::AddOutOption(sweep_cmd, &sweep.out, "Output CSV (rows stream to OUT.partial)");
  cli::AddThreadsOption(sweep_cmd, &sweep.threads);
  sweep_cmd->add_flag("--resume", sweep.resume, "Finish an interrupted sweep (OUT.partial)");
  sweep_cmd->add_flag("--per-flight", sweep.per_flight,
                      "Integrate each flight alone (the slower reference path) instead of "
                      "several side by side in SIMD lanes");
  sweep_cmd->add_option("--shard", sweep.shard, "Compute slice K of N (index % N == K-1)")
      ->capture_default_str();
  bool quiet = false;
  sweep_cmd->add_flag("-q,--quiet", quiet, "No progress bar");
  AddPlotOptions(sweep_cmd, &sweep.plot_prefix, &sweep.plot);

  disc::PlotSweepOptions plot;
  CLI::App* plot_cmd =
      app.add_subcommand("plot",
                         "Figures of a finished or merged sweep file (maps, best phi0).\n"
                         "Example: discsim plot sweep.csv --plot sweep");
  plot_cmd->add_option("sweep", plot.sweep_csv, "Sweep CSV")->required()->check(CLI::ExistingFile);
  AddPlotOptions(plot_cmd, &plot.plot_prefix, &plot.plot);

  disc::MergeOptions merge;
  CLI::App* merge_cmd = app.add_subcommand(
      "merge",
      "Join the shards of a sweep into one file.\n"
      "Example: discsim sweep --phi-deg 90:270:10 --beta-deg 0:60:10 --shard 1/2 -o part1.csv\n"
      "Example: discsim sweep --phi-deg 90:270:10 --beta-deg 0:60:10 --shard 2/2 -o part2.csv\n"
      "Example: discsim merge part1.csv part2.csv -o merged.csv");
  merge_cmd->add_option("shards", merge.inputs, "Shard files")
      ->required()
      ->check(CLI::ExistingFile);
  cli::AddOutOption(merge_cmd, &merge.out, "Output CSV");

#ifdef DISC_HAVE_RENDER
  CLI::App* render_cmd = disc::AddRenderCommand(app);
#endif

  const std::string command = cli::JoinArgs(argc, argv);
  return cli::GuardedMain("discsim", app, argc, argv, [&]() -> int {
    if (fly_cmd->parsed()) {
      CollectOverrides(fly_cmd, fly_cli, &fly.setup);
      fly.command_line = command;
      return disc::RunFly(fly, std::cout, std::cerr);
    }
    if (sweep_cmd->parsed()) {
      CollectOverrides(sweep_cmd, sweep_cli, &sweep.setup);
      sweep.command_line = command;
      sweep.progress = !quiet;
      return disc::RunSweep(sweep, std::cout, std::cerr);
    }
    if (plot_cmd->parsed()) return disc::RunPlotSweep(plot, std::cout, std::cerr);
#ifdef DISC_HAVE_RENDER
    if (render_cmd->parsed()) return 0;  // its callback did the work during parsing
#endif
    return disc::RunMerge(merge, std::cout, std::cerr);
  });
}
