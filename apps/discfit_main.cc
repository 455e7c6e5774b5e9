// discfit: command line. Parses options into DiscfitOptions and calls RunDiscfit (apps/discfit.h).
// Exit 0 on success, 1 on failure (bad input, fit error, unconverged fit), 2 on a usage error.
#include <glog/logging.h>

#include <CLI/CLI.hpp>
#include <cmath>
#include <iostream>

#include "apps/cli/vocabulary.h"
#include "apps/discfit.h"
#include "core/error.h"

int main(int argc, char** argv) {
  namespace cli = disc::cli;
  // Ceres logs through glog; uninitialised, glog prints "Logging before InitGoogleLogging()"
  // with its warnings. Only the project's messages reach the user: glog keeps to fatal errors.
  FLAGS_minloglevel = google::GLOG_FATAL;
  FLAGS_stderrthreshold = google::GLOG_FATAL;
  FLAGS_logtostderr = true;
  google::InitGoogleLogging(argv[0]);
  disc::DiscfitOptions o;
  o.threads = 0;  // the vocabulary's default: every core
  CLI::App app{
      "discfit: fit C_D, C_M and e to tracked flights by shooting the disc model; writes the "
      "coefficient JSON that discsim --coefficients reads.\n"
      "Example: discfit tracks/track_001.csv --preset ruellia --spin-hz 1040 -o fit.json\n"
      "Per seed, with landing ranges from 1 m and a table:\n"
      "Example: discfit tracks/*.csv --per-track --ground-height 1 --table seeds.csv\n"
      "Then predict the range with the fitted coefficients:\n"
      "Example: discsim fly --coefficients fit.json --json"};
  cli::AddVersionFlag(app);
  std::string config;
  cli::AddConfigOption(&app, &config);
  app.add_option("tracks", o.tracks, "Track CSV files (t_s,x_m,y_m[,z_m] or mapped with --columns)")
      ->required();
  cli::AddOutOption(&app, &o.output, "Coefficient JSON to write (read by discsim --coefficients)",
                    ",--output")
      ->capture_default_str();
  app.add_flag("--per-track", o.per_track,
               "Fit every track on its own (in parallel, -j), with a population summary");
  app.add_option("--group-by", o.group_by,
                 "With --per-track: one summary per value of this track metadata key "
                 "(e.g. group for '# group: spinner')");
  app.add_option("--table", o.table_csv,
                 "Write one CSV row per track: coefficients, launch, landing range");
  double ground_height = std::nan("");
  auto* ground = app.add_option("--ground-height", ground_height,
                                "Predict each seed's landing on ground this far below its first "
                                "observed point (m); '# launch_height_m:' metadata wins");
  app.add_option("--residuals-dir", o.residuals_dir,
                 "Write per-track residual CSVs (t, observed, predicted, residual) here");
  app.add_option("--plot", o.plot_prefix,
                 "Draw figures PREFIX_paths/_residuals/_correlation.png (+ .dat data, .gp script)");
  app.add_option("--plot-format", o.plot.format, "png, svg or pdf")->capture_default_str();
  app.add_option("--plot-width", o.plot.width_px, "Figure width (px)")->capture_default_str();
  app.add_option("--plot-height", o.plot.height_px, "Figure height (px)")->capture_default_str();
  app.add_option("--columns", o.columns,
                 "Column mapping, e.g. t=time,x=x,y=y[,z=z] (default t_s,x_m,y_m[,z_m])");
  app.add_option("--units", o.units, "Units of mapped columns: LENGTH[,TIME], m|cm|mm and s|ms");
  app.add_option("--dims", o.dims, "auto (3-D when a z column exists), 2 or 3")
      ->check(CLI::IsMember({"auto", "2", "3"}))
      ->capture_default_str();
  app.add_option("--model", o.model, "Formulation: vector, thesis or thesis-atan2")
      ->check(CLI::IsMember({"vector", "thesis", "thesis-atan2"}))
      ->capture_default_str();
  app.add_option("--preset", o.preset,
                 "Morphology and start values: ruellia, ruellia-notebook, coaster")
      ->check(CLI::IsMember({"ruellia", "ruellia-notebook", "coaster"}))
      ->capture_default_str();
  // Quantities that default to the preset: NaN until given, copied when given.
  cli::QuantityOptions q;
  cli::AddQuantities(&app, {"mass", "radius", "thickness", "spin-hz", "rho", "cd", "cm", "e"}, &q);
  q.options["spin-hz"]->description("Spin rate of tracks without '# spin_hz:' metadata (Hz)");
  for (const char* k : {"cd", "cm", "e"}) {
    q.options[k]->description(q.options[k]->get_description() +
                              ": start (fitted) or value (fixed); default: the preset's");
  }
  app.add_option("--fit", o.fit, "Coefficients to fit: any of c_d,c_m,e or none (rest fixed)")
      ->capture_default_str();
  bool no_ballistic = false;
  app.add_flag("--no-ballistic-start", no_ballistic,
               "Start fitted C_D, C_M from the preset/options, not the ballistic estimates");
  app.add_option("--orientation", o.orientation,
                 "Spin axis n(0): auto (fitted in 3-D; in 2-D held in the camera plane unless "
                 "fitting it is clearly better), fit, fixed")
      ->check(CLI::IsMember({"auto", "fit", "fixed"}))
      ->capture_default_str();
  app.add_option("--spin-sense", o.spin_sense,
                 "backspin, topspin or both (try both per track, keep the better). C_M >= 0 "
                 "along the sense; a declared sense the data contradict is reported")
      ->check(CLI::IsMember({"backspin", "topspin", "both"}))
      ->capture_default_str();
  cli::AddQuantity(&app, "alpha-deg", &o.alpha0_deg, " (fixed value or start)");
  double phi0_deg = std::nan("");
  auto* phi = cli::AddQuantity(&app, "phi-deg", &phi0_deg);  // default by --spin-sense
  app.add_flag("--fit-spin", o.fit_spin, "Fit each track's spin rate");
  app.add_option(
         "--loss", o.loss,
         "Robust loss per point: auto (Huber, then Cauchy, at 3x each track's tracking-noise "
         "estimate), none (plain least squares), huber, cauchy (at --loss-scale)")
      ->check(CLI::IsMember({"auto", "none", "huber", "cauchy"}))
      ->capture_default_str();
  app.add_option("--loss-scale", o.loss_scale_m, "Robust loss scale (m) of huber and cauchy")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--rtol", o.rtol, "Integrator relative tolerance")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--max-iterations", o.max_iterations, "Levenberg-Marquardt iterations")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cli::AddThreadsOption(&app, &o.threads);
  app.add_option("--min-points", o.min_points, "Minimum samples per track")->capture_default_str();
  app.add_option("--thin", o.thin, "Keep every Nth sample of each track (for very long tracks)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--max-relative-stderr", o.max_relative_stderr,
                 "Flag a coefficient not identifiable above this relative standard error")
      ->capture_default_str();
  app.add_flag("--allow-mixed-fps", o.allow_mixed_fps, "Allow tracks of different frame rates");
  app.add_flag("--keep-unconverged", o.keep_unconverged,
               "Write the result (converged: false) and exit 0 even if the fit did not converge");
  app.add_flag("-q,--quiet", o.quiet, "No summary table");

  return cli::GuardedMain("discfit", app, argc, argv, [&]() -> int {
    if (!config.empty()) cli::ApplyConfigFile(&app, config);
    const std::pair<const char*, std::optional<double>*> given[] = {{"mass", &o.mass_kg},
                                                                    {"radius", &o.radius_m},
                                                                    {"thickness", &o.thickness_m},
                                                                    {"spin-hz", &o.spin_hz},
                                                                    {"rho", &o.rho_kg_m3},
                                                                    {"cd", &o.c_d},
                                                                    {"cm", &o.c_m},
                                                                    {"e", &o.e}};
    const auto values = q.Given();
    for (const auto& [key, target] : given) {
      if (values.count(key)) *target = values.at(key);
    }
    if (ground->count() > 0) {
      if (!std::isfinite(ground_height) || ground_height < 0) {
        throw disc::InvalidArgument("--ground-height = " + std::to_string(ground_height) +
                                    ": must be a finite number >= 0");
      }
      o.ground_height_m = ground_height;
    }
    if (!o.group_by.empty() && !o.per_track) {
      throw disc::InvalidArgument(
          "--group-by needs --per-track (a joint fit has one set of "
          "coefficients)");
    }
    o.phi0_given = phi->count() > 0;
    if (o.phi0_given) o.phi0_deg = phi0_deg;
    o.ballistic_start = !no_ballistic;
    o.threads = cli::ResolveThreads(o.threads);
    o.command_line = cli::JoinArgs(argc, argv);
    return disc::RunDiscfit(o, std::cout, std::cerr);
  });
}
