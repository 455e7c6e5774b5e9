// discfit: command line. Parses options into DiscfitOptions and calls RunDiscfit (apps/discfit.h).
// Exit 0 on success, 1 on failure (bad input, fit error, unconverged fit), 2 on a usage error.
#include <CLI/CLI.hpp>
#include <iostream>

#include "apps/discfit.h"
#include "model/error.h"

int main(int argc, char** argv) {
  disc::DiscfitOptions o;
  CLI::App app{"discfit: fit C_D, C_M and e to tracked flights by shooting the disc model"};
  app.set_config("--config", "", "TOML file of options (keys = long option names)");
  app.add_option("tracks", o.tracks, "track CSV files (t_s,x_m,y_m[,z_m] or mapped with --columns)")
      ->required()
      ->check(CLI::ExistingFile);
  app.add_option("-o,--output", o.output,
                 "coefficient JSON to write (read by discsim --coefficients)")
      ->required();
  app.add_option("--residuals-dir", o.residuals_dir,
                 "write per-track residual CSVs (t, observed, predicted, residual) here");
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
  app.add_option("--mass", o.mass_kg, "disc mass, kg (overrides the preset)");
  app.add_option("--radius", o.radius_m, "disc radius, m");
  app.add_option("--thickness", o.thickness_m, "disc thickness, m");
  app.add_option("--spin-hz", o.spin_hz, "spin rate of tracks without '# spin_hz:' metadata, Hz");
  app.add_option("--rho", o.rho_kg_m3, "air density, kg/m^3");
  app.add_option("--fit", o.fit, "coefficients to fit: any of C_D,C_M,e or none (rest fixed)");
  app.add_option("--c-d", o.c_d, "C_D start (fitted) or value (fixed)");
  auto* cm = app.add_option("--c-m", o.c_m, "C_M start (fitted) or value (fixed)");
  app.add_option("--e", o.e, "e start (fitted) or value (fixed), 0 < e <= 1");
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
  o.c_m_given = cm->count() > 0;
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
