// discfit: command line. Parses options into DiscfitOptions and calls RunDiscfit (apps/discfit.h).
// Exit 0 on success, 1 on failure (bad input, fit error, unconverged fit), 2 on a usage error.
#include <CLI/CLI.hpp>
#include <iostream>

#include "apps/discfit.h"
#include "core/error.h"

int main(int argc, char** argv) {
  disc::DiscfitOptions o;
  // Numeric options that default to the preset: bound to plain doubles, copied when given.
  double mass = 0, radius = 0, thickness = 0, spin = 0, rho = 0, c_d = 0, c_m = 0, e_value = 0;
  CLI::App app{"discfit: fit C_D, C_M and e to tracked flights by shooting the disc model"};
  app.set_config("--config", "", "TOML file of options (keys = long option names)");
  app.allow_config_extras(CLI::config_extras_mode::error);  // an unknown key is an error
  app.add_option("tracks", o.tracks, "track CSV files (t_s,x_m,y_m[,z_m] or mapped with --columns)")
      ->required();
  app.add_option("-o,--output", o.output,
                 "coefficient JSON to write (read by discsim --coefficients)")
      ->required();
  app.add_option("--residuals-dir", o.residuals_dir,
                 "write per-track residual CSVs (t, observed, predicted, residual) here");
  app.add_option("--plot", o.plot_prefix,
                 "draw figures PREFIX_paths/_residuals/_correlation.png (+ .dat data, .gp script)");
  app.add_option("--plot-format", o.plot.format, "png, svg or pdf")->capture_default_str();
  app.add_option("--plot-width", o.plot.width_px, "figure width (px)")->capture_default_str();
  app.add_option("--plot-height", o.plot.height_px, "figure height (px)")->capture_default_str();
  app.add_option("--columns", o.columns,
                 "column mapping, e.g. t=time,x=x,y=y[,z=z] (default t_s,x_m,y_m[,z_m])");
  app.add_option("--units", o.units, "units of mapped columns: LENGTH[,TIME], m|cm|mm and s|ms");
  app.add_option("--dims", o.dims, "auto (3-D when a z column exists), 2 or 3")
      ->check(CLI::IsMember({"auto", "2", "3"}));
  app.add_option("--model", o.model, "formulation: vector, thesis or thesis-atan2")
      ->check(CLI::IsMember({"vector", "thesis", "thesis-atan2"}));
  app.add_option("--preset", o.preset,
                 "morphology and start values: ruellia, ruellia-notebook, coaster")
      ->check(CLI::IsMember({"ruellia", "ruellia-notebook", "coaster"}));
  auto* o_mass = app.add_option("--mass", mass, "disc mass, kg (overrides the preset)");
  auto* o_radius = app.add_option("--radius", radius, "disc radius, m");
  auto* o_thick = app.add_option("--thickness", thickness, "disc thickness, m");
  auto* o_spin =
      app.add_option("--spin-hz", spin, "spin rate of tracks without '# spin_hz:' metadata, Hz");
  auto* o_rho = app.add_option("--rho", rho, "air density, kg/m^3");
  app.add_option("--fit", o.fit, "coefficients to fit: any of C_D,C_M,e or none (rest fixed)");
  auto* o_cd = app.add_option("--c-d,--cd", c_d, "C_D start (fitted) or value (fixed)");
  auto* o_cm = app.add_option("--c-m,--cm", c_m, "C_M start (fitted) or value (fixed)");
  auto* o_e = app.add_option("--e", e_value, "e start (fitted) or value (fixed), 0 < e <= 1");
  bool no_ballistic = false;
  app.add_flag("--no-ballistic-start", no_ballistic,
               "start fitted C_D, C_M from the preset/options, not the ballistic estimates");
  app.add_option("--orientation", o.orientation, "spin axis n(0): auto (fit in 3-D), fit, fixed")
      ->check(CLI::IsMember({"auto", "fit", "fixed"}));
  app.add_option("--spin-sense", o.spin_sense,
                 "backspin, topspin or both (try both, keep the better)")
      ->check(CLI::IsMember({"backspin", "topspin", "both"}));
  app.add_option("--alpha0-deg", o.alpha0_deg, "initial angle of attack (fixed value or start)");
  auto* phi = app.add_option("--phi0-deg", o.phi0_deg,
                             "initial azimuth of n about v (default 270 backspin, 90 topspin)");
  app.add_flag("--fit-spin", o.fit_spin, "fit each track's spin rate");
  app.add_option("--loss", o.loss, "robust loss: none, huber, cauchy")
      ->check(CLI::IsMember({"none", "huber", "cauchy"}));
  app.add_option("--loss-scale", o.loss_scale_m, "robust loss scale, m")
      ->check(CLI::PositiveNumber);
  app.add_option("--rtol", o.rtol, "integrator relative tolerance")->check(CLI::PositiveNumber);
  app.add_option("--max-iterations", o.max_iterations, "Levenberg-Marquardt iterations")
      ->check(CLI::PositiveNumber);
  app.add_option("--threads", o.threads, "threads for residual evaluation")
      ->check(CLI::PositiveNumber);
  app.add_option("--min-points", o.min_points, "minimum samples per track");
  app.add_option("--max-relative-stderr", o.max_relative_stderr,
                 "flag a coefficient not identifiable above this relative standard error");
  app.add_flag("--allow-mixed-fps", o.allow_mixed_fps, "allow tracks of different frame rates");
  app.add_flag("--keep-unconverged", o.keep_unconverged,
               "write the result (converged: false) and exit 0 even if the fit did not converge");
  app.add_flag("-q,--quiet", o.quiet, "no summary table");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : 2;
  }
  const std::pair<CLI::Option*, std::pair<double, std::optional<double>*>> given[] = {
      {o_mass, {mass, &o.mass_kg}},
      {o_radius, {radius, &o.radius_m}},
      {o_thick, {thickness, &o.thickness_m}},
      {o_spin, {spin, &o.spin_hz}},
      {o_rho, {rho, &o.rho_kg_m3}},
      {o_cd, {c_d, &o.c_d}},
      {o_cm, {c_m, &o.c_m}},
      {o_e, {e_value, &o.e}}};
  for (const auto& [opt, target] : given) {
    if (opt->count() > 0) *target.second = target.first;
  }
  o.phi0_given = phi->count() > 0;
  o.ballistic_start = !no_ballistic;
  for (int i = 0; i < argc; ++i) o.command_line += (i ? " " : "") + std::string(argv[i]);
  try {
    return disc::RunDiscfit(o, std::cout, std::cerr);
  } catch (const std::exception& e) {
    std::cerr << "discfit: error: " << e.what() << "\n";
    return 1;
  }
}
