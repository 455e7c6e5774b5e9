// discsim: forward simulator of the thin spinning disc model. Subcommands fly, sweep, merge.
#include <CLI/CLI.hpp>
#include <cmath>
#include <iostream>
#include <map>
#include <memory>

#include "apps/cli_common.h"
#include "apps/discsim.h"
#ifdef DISC_HAVE_RENDER
#include "apps/render_cli.h"
#endif

namespace {

struct ModelCli {
  std::map<std::string, double> values;
  std::map<std::string, CLI::Option*> options;
  std::string config_file;
};

// Options shared by fly and sweep. Parameters given explicitly (or in --config) override the
// preset and the --coefficients file.
void AddSetupOptions(CLI::App* sub, disc::SimSetup* s, ModelCli* m) {
  sub->add_option("--config", m->config_file,
                  "TOML file with the same keys as the long options (command line wins)");
  sub->add_option("--preset", s->preset, "Parameter preset: coaster, ruellia, ruellia-notebook")
      ->capture_default_str();
  sub->add_option("--model", s->model, "Formulation: vector, thesis, thesis-atan2")
      ->capture_default_str();
  sub->add_option("--coefficients", s->coefficients_file,
                  "Coefficient JSON written by discfit (C_D, C_M, e, disc, spin)");
  const std::pair<const char*, const char*> params[] = {
      {"phi-deg", "Initial azimuth phi0 of the spin axis about V (deg; 270 backspin)"},
      {"beta-deg", "Launch elevation beta0 (deg)"},
      {"alpha-deg", "Initial angle of attack alpha0 (deg)"},
      {"azimuth-deg", "Launch azimuth about +y (deg); outputs are rotated by it"},
      {"speed", "Launch speed (m/s)"},
      {"height", "Launch height (m)"},
      {"spin-hz", "Spin rate (Hz)"},
      {"mass", "Disc mass (kg)"},
      {"radius", "Disc radius (m)"},
      {"thickness", "Disc thickness (m)"},
      {"cd", "Base drag coefficient C_D"},
      {"cm", "Magnus coefficient C_M"},
      {"e", "Induced-drag efficiency e, 0 < e <= 1"},
      {"rho", "Air density (kg/m^3)"},
      {"g", "Gravity (m/s^2)"}};
  for (const auto& [name, help] : params) {
    m->values[name] = std::nan("");
    m->options[name] = sub->add_option(std::string("--") + name, m->values[name], help);
  }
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
  if (!m.config_file.empty()) disc::ApplyConfigFile(sub, m.config_file);
  for (const auto& [name, opt] : m.options) {
    if (opt->count() > 0) s->overrides[name] = m.values.at(name);
  }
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
  app.set_version_flag("--version", DISC_VERSION);
  app.require_subcommand(1);

  disc::FlyOptions fly;
  ModelCli fly_cli;
  CLI::App* fly_cmd = app.add_subcommand("fly", "Simulate one flight");
  AddSetupOptions(fly_cmd, &fly.setup, &fly_cli);
  fly_cmd->add_flag("--json", fly.json, "Print one JSON object instead of the summary");
  fly_cmd->add_option("--trajectory", fly.trajectory_csv,
                      "Write the trajectory (track CSV: positions, velocities, n, angles, forces)");
  fly_cmd->add_option("--dt", fly.dt_s, "Trajectory sample interval (s)")->capture_default_str();
  fly_cmd->add_option("--times", fly.times_s, "Sample the trajectory at these times (s) instead")
      ->delimiter(',');
  AddPlotOptions(fly_cmd, &fly.plot_prefix, &fly.plot);

  disc::SweepOptions sweep;
  // Sweeps default to rtol 1e-6: ranges agree with CVODE at rtol 1e-12 to ~5e-6 m over a sample
  // of the Table 4.4 grid (bench_model), far inside the 1 mm the issue asks, at 2.5x the speed
  // of 1e-8. `discsim fly` keeps 1e-8.
  sweep.setup.rtol = 1e-6;
  ModelCli sweep_cli;
  CLI::App* sweep_cmd = app.add_subcommand(
      "sweep",
      "Simulate a grid of launches. Grids: start:stop:step (stop included when on the grid), "
      "a,b,c, or one value.\nThesis Table 4.4: discsim sweep --preset ruellia-notebook --model "
      "thesis --phi 90:270:2.5 --beta 0:65:2 --spin 200:4000:100 --height 1,0.75,0.5");
  AddSetupOptions(sweep_cmd, &sweep.setup, &sweep_cli);
  sweep_cmd->add_option("--phi", sweep.phi_deg, "Grid of phi0 (deg)");
  sweep_cmd->add_option("--beta", sweep.beta_deg, "Grid of beta0 (deg)");
  sweep_cmd->add_option("--spin", sweep.spin_hz, "Grid of spin rates (Hz)");
  sweep_cmd->add_option("--heights", sweep.height_m, "Grid of launch heights (m)");
  sweep_cmd->add_option("--speeds", sweep.speed_m_s, "Grid of launch speeds (m/s)");
  sweep_cmd->add_option("-o,--out", sweep.out, "Output CSV (rows stream to OUT.partial)")
      ->capture_default_str();
  sweep_cmd->add_option("-j,--threads", sweep.threads, "Worker threads (0: every core)")
      ->capture_default_str();
  sweep_cmd->add_flag("--resume", sweep.resume, "Finish an interrupted sweep (OUT.partial)");
  sweep_cmd->add_option("--shard", sweep.shard, "Compute slice K of N (index % N == K-1)")
      ->capture_default_str();
  bool quiet = false;
  sweep_cmd->add_flag("-q,--quiet", quiet, "No progress bar");
  AddPlotOptions(sweep_cmd, &sweep.plot_prefix, &sweep.plot);

  disc::PlotSweepOptions plot;
  CLI::App* plot_cmd =
      app.add_subcommand("plot", "Figures of a finished or merged sweep file (maps, best phi0)");
  plot_cmd->add_option("sweep", plot.sweep_csv, "Sweep CSV")->required()->check(CLI::ExistingFile);
  AddPlotOptions(plot_cmd, &plot.plot_prefix, &plot.plot);

  disc::MergeOptions merge;
  CLI::App* merge_cmd = app.add_subcommand("merge", "Join the shards of a sweep into one file");
  merge_cmd->add_option("shards", merge.inputs, "Shard files")
      ->required()
      ->check(CLI::ExistingFile);
  merge_cmd->add_option("-o,--out", merge.out, "Output CSV")->capture_default_str();

#ifdef DISC_HAVE_RENDER
  CLI::App* render_cmd = disc::AddRenderCommand(app);
#endif

  const std::string command = disc::JoinArgs(argc, argv);
  return disc::GuardedMain("discsim", app, argc, argv, [&]() -> int {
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
