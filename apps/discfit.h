// discfit: fits C_D, C_M and e to tracked flights by shooting the disc model (issue 3).
// discfit_main.cc parses the command line into DiscfitOptions and calls RunDiscfit.
#pragma once

#include <iosfwd>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "apps/common/plot.h"
#include "fitting/fit.h"

namespace disc {

struct DiscfitOptions {
  std::vector<std::string> tracks;  // track CSV paths
  std::string output = "fit.json";  // coefficient JSON
  std::string residuals_dir;        // per-track residual CSVs; empty: none
  std::string plot_prefix;          // figures: paths, residuals, correlation (issue 4)
  PlotOptions plot;
  // Input mapping: logical name -> source column, "t=time,x=x,y=y[,z=z]"; empty: t_s,x_m,y_m(,z_m).
  std::string columns;
  std::string units;          // "LENGTH[,TIME]", LENGTH in m|cm|mm, TIME in s|ms; empty: m,s
  std::string dims = "auto";  // auto (3-D when a z column is present) | 2 | 3
  std::string model = "vector";
  std::string preset = "ruellia";
  // Unset: from the preset.
  std::optional<double> mass_kg, radius_m, thickness_m, spin_hz, rho_kg_m3;
  std::string fit = "C_D,C_M,e";      // coefficients to fit; the rest fixed
  std::optional<double> c_d, c_m, e;  // start (fitted) or value (fixed); unset: the preset's
  bool ballistic_start = true;
  std::string orientation = "auto";  // auto|fit|fixed
  std::string spin_sense = "both";
  double alpha0_deg = 0;
  bool phi0_given = false;
  double phi0_deg = 270;
  bool fit_spin = false;
  std::string loss = "auto";
  double loss_scale_m = 1e-3;
  double rtol = 1e-8;
  int max_iterations = 200;
  int threads = 1;
  std::size_t min_points = 10;
  int thin = 1;                      // keep every thin-th sample of each track (1: all)
  double max_relative_stderr = 0.5;  // i.e. the 95 % interval must not reach zero
  bool allow_mixed_fps = false;
  bool keep_unconverged = false;
  bool quiet = false;  // no summary table
  // Issue 9: per-seed answers.
  bool per_track = false;  // fit every track on its own (in parallel over `threads`)
  std::string group_by;    // per-track: one population summary per value of this metadata key
  std::string table_csv;   // one row per track (coefficients, launch, landing); empty: none
  // Ground this far below each track's first observed point (m); a track's `# launch_height_m:`
  // metadata takes precedence. Neither: no landing prediction for that track.
  std::optional<double> ground_height_m;
  std::string command_line;  // for provenance
};

// Reads the tracks, fits, writes the residual CSVs and the coefficient JSON (atomically, only
// after a successful fit) and prints the summary to `out`. Returns 0 on success, 1 when the fit
// did not converge (then nothing is written unless keep_unconverged). With per_track, every
// track is fitted on its own; tracks whose fit fails or does not converge are reported (warning,
// JSON `tracks[i].error` / `converged`) and left out of the population summary; the return is 1
// only when no track converged (unless keep_unconverged). Throws disc::Error
// (InvalidArgument, InputError with path:line, FitError) on bad input; nothing is written then.
int RunDiscfit(const DiscfitOptions& options, std::ostream& out, std::ostream& err);

// The pieces of RunDiscfit, for callers that hold tracks in memory (the Python module):
// the validated fit options and morphology source RunDiscfit uses (throws InvalidArgument),
// its frame-rate check of the tracks (throws Error), and its fit stage.
struct DiscfitSetup {
  FitOptions fit;
  std::string morph_source;
};
DiscfitSetup BuildDiscfitSetup(const DiscfitOptions& options);
// After the tracks are read: when every track has the same morphology (its own metadata where
// no option gave one), it becomes the run's (setup->fit.disc) and morph_source says where each
// part came from; tracks that differ keep their own, and morph_source says so.
void ResolveMorphology(const std::vector<Track>& tracks, const DiscfitOptions& options,
                       DiscfitSetup* setup);
void CheckTrackFrameRates(const std::vector<Track>& tracks, const DiscfitOptions& options);
// RunDiscfit's fits of `tracks` (joint, or each on its own with options.per_track), each track's
// landing where its ground is known (its metadata launch_height_m, else ground_height_m), and
// the coefficient JSON RunDiscfit writes for them (without residual files). `metadata[i]` is
// track i's `# key: value` lines (empty when it has none); options.tracks names the tracks.
// Warnings go to `err` as RunDiscfit prints them. `accepted` is false where RunDiscfit would
// write nothing and exit 1 (the joint fit, or with per_track every track's fit, did not
// converge, and not keep_unconverged).
nlohmann::json DiscfitFitJson(
    const DiscfitOptions& options, const DiscfitSetup& setup, const std::vector<Track>& tracks,
    const std::vector<std::vector<std::pair<std::string, std::string>>>& metadata,
    std::ostream& err, bool* accepted);

// A track's own morphology from its `# mass_kg:`, `# radius_m:`, `# thickness_m:` metadata, for
// each one whose option (--mass, --radius, --thickness) is not given; a metadata value that
// differs from a given option adds a line to `morphology_notes`. Throws InputError naming `name`
// for a value that is not a number > 0.
void ApplyMetadataMorphology(const std::vector<std::pair<std::string, std::string>>& metadata,
                             const std::string& name, const DiscfitOptions& options,
                             const DiscParams& used_disc, Track* track,
                             std::vector<std::string>* morphology_notes);

// disctrack's quality bits in a track to fit, the same for a track file (ReadTrackForFit) and a
// track given in memory (the Python module): 1 touches the frame edge, 2 several seeds as one
// blob, 4 no ellipse. An edge point's centroid is not the seed's (1.5-3 px off on
// bench_tracking's video, where sigma_px says 0.01-0.05): left out. A merged point is left out
// too, unless the track gives its (larger) sigma_m, which then down-weights it. 4 is kept.
class FlaggedPoints {
 public:
  // Whether a row of quality q (NaN: no value) is fitted; has_sigma: the track has sigma_m.
  bool Keep(double q, bool has_sigma);
  // The track's input note on what was left out or kept ("" when nothing was flagged).
  std::string Note() const;

 private:
  std::size_t edge_ = 0, merged_ = 0, merged_kept_ = 0;
};

// Reads one track CSV into a Track, applying the column mapping and units (exposed for tests).
// `spin_hz_default` is used when the file has no `# spin_hz:` metadata line. Metadata mass_kg,
// radius_m and thickness_m become the track's own morphology unless the option is given; where
// they differ from a given option (`used_disc`), a line goes to `morphology_notes`.
// `metadata`, when given, receives the file's `# key: value` lines.
Track ReadTrackForFit(const std::string& path, const DiscfitOptions& options,
                      double spin_hz_default, const DiscParams& used_disc,
                      std::vector<std::string>* morphology_notes,
                      std::vector<std::pair<std::string, std::string>>* metadata = nullptr);

}  // namespace disc
