#include "apps/discfit.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <filesystem>
#include <iomanip>
#include <map>
#include <mutex>
#include <optional>
#include <ostream>
#include <set>
#include <sstream>
#include <thread>

#include "apps/common/coefficients_json.h"
#include "apps/common/json_keys.h"
#include "apps/common/track_csv.h"
#include "apps/fit_plots.h"
#include "core/atomic_output.h"
#include "core/error.h"
#include "core/format.h"
#include "core/parallel.h"
#include "core/stats.h"
#include "core/version.h"
#include "fitting/landing.h"

namespace disc {
namespace {

using nlohmann::json;

std::vector<std::string> Split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : s) {
    if (c == sep) {
      out.push_back(cur);
      cur.clear();
    } else if (c != ' ') {
      cur += c;
    }
  }
  out.push_back(cur);
  return out;
}

struct ColumnMap {
  std::string t = "t_s", x = "x_m", y = "y_m", z = "z_m";
  bool z_explicit = false;
};

ColumnMap ParseColumns(const std::string& spec) {
  ColumnMap m;
  if (spec.empty()) return m;
  std::set<std::string> seen;
  for (const std::string& item : Split(spec, ',')) {
    const auto eq = item.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == item.size()) {
      throw InvalidArgument("--columns '" + spec + "': item '" + item +
                            "' must be NAME=COLUMN with NAME one of t, x, y, z");
    }
    const std::string key = item.substr(0, eq), col = item.substr(eq + 1);
    if (!seen.insert(key).second) {
      throw InvalidArgument("--columns '" + spec + "': '" + key + "' given twice");
    }
    if (key == "t") {
      m.t = col;
    } else if (key == "x") {
      m.x = col;
    } else if (key == "y") {
      m.y = col;
    } else if (key == "z") {
      m.z = col;
      m.z_explicit = true;
    } else {
      throw InvalidArgument("--columns '" + spec + "': unknown name '" + key +
                            "' (expected t, x, y or z)");
    }
  }
  return m;
}

void ParseUnits(const std::string& spec, double* length, double* time) {
  *length = 1.0;
  *time = 1.0;
  if (spec.empty()) return;
  bool have_length = false, have_time = false;
  for (std::string item : Split(spec, ',')) {
    const auto eq = item.find('=');
    if (eq != std::string::npos) item = item.substr(eq + 1);  // accept length=cm,time=ms
    const std::map<std::string, double> lengths = {{"m", 1.0}, {"cm", 0.01}, {"mm", 0.001}};
    const std::map<std::string, double> times = {{"s", 1.0}, {"ms", 0.001}};
    if (lengths.count(item) && !have_length) {
      *length = lengths.at(item);
      have_length = true;
    } else if (times.count(item) && !have_time) {
      *time = times.at(item);
      have_time = true;
    } else {
      throw InvalidArgument(
          "--units '" + spec + "': '" + item +
          "' is not a length unit (m, cm, mm) or time unit (s, ms), or repeats one");
    }
  }
}

std::string Stem(const std::string& path) {
  std::string base = path.substr(path.find_last_of('/') + 1);
  const auto dot = base.find_last_of('.');
  if (dot != std::string::npos && dot > 0) base = base.substr(0, dot);
  return base;
}

double MedianDt(const Track& t) {
  std::vector<double> dt;
  for (std::size_t i = 1; i < t.t_s.size(); ++i) dt.push_back(t.t_s[i] - t.t_s[i - 1]);
  std::nth_element(dt.begin(), dt.begin() + dt.size() / 2, dt.end());
  return dt[dt.size() / 2];
}

json Vec(const Eigen::Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); }

json MatrixJson(const Eigen::MatrixXd& m) {
  json a = json::array();
  for (int i = 0; i < m.rows(); ++i) {
    json row = json::array();
    for (int j = 0; j < m.cols(); ++j) row.push_back(m(i, j));
    a.push_back(row);
  }
  return a;
}

json BallisticJson(const BallisticEstimate& b, const FitOptions& fo) {
  json j = {{"valid", b.valid},
            {keys::kKD, b.k_d_per_m},
            {keys::kKM, b.k_m_per_m},
            {keys::kCD, BallisticCoefficient(b.k_d_per_m, fo)},
            {keys::kCM, BallisticCoefficient(b.k_m_per_m, fo)},
            {"points", b.points},
            {"outliers", b.outliers},
            {"rms_residual_m", b.rms_residual_m},
            {"model_follows", b.model_follows}};
  if (b.k_d_stderr_per_m >= 0) j[keys::kKDStderr] = b.k_d_stderr_per_m;
  if (b.k_m_stderr_per_m >= 0) j[keys::kKMStderr] = b.k_m_stderr_per_m;
  if (b.mean_speed_m_s > 0) j["mean_speed_m_s"] = b.mean_speed_m_s;
  if (b.noise_m > 0) j["noise_m"] = b.noise_m;
  if (!b.note.empty()) j["note"] = b.note;
  return j;
}

CoefficientEntry Entry(const CoefficientEstimate& c) {
  CoefficientEntry e;
  e.value = c.value;
  e.std_error = c.identifiable ? c.std_error : -1;
  e.fitted = c.fitted;
  e.identifiable = c.identifiable;
  e.reliable = c.reliable;
  if (e.std_error >= 0) {
    e.has_ci95 = true;
    e.ci95_low = c.ci95_low;
    e.ci95_high = c.ci95_high;
  }
  e.note = c.note;
  return e;
}

// Indices (from 0, among the fitted points: after --thin and left-out flagged points) of the
// points the robust loss down-weighted below 0.5.
std::vector<std::size_t> DownweightedIndices(const TrackFit& t) {
  std::vector<std::size_t> out;
  for (std::size_t k = 0; k < t.weight.size(); ++k) {
    if (t.weight[k] < 0.5) out.push_back(k);
  }
  return out;
}

std::vector<double> DownweightedTimes(const TrackFit& t) {
  std::vector<double> out;
  for (std::size_t k : DownweightedIndices(t)) out.push_back(t.t_s[k]);
  return out;
}

// "point 3 at t = 0.0015 s, ..." for the first `max` down-weighted points.
std::string DownweightedList(const TrackFit& t, std::size_t max) {
  std::string s;
  std::size_t n = 0;
  for (std::size_t k : DownweightedIndices(t)) {
    if (n++ == max) {
      s += ", ...";
      break;
    }
    s += (s.empty() ? "point " : ", ") + std::to_string(k) + " at t = " + FormatSig(t.t_s[k], 5) +
         " s";
  }
  return s;
}

std::string UtcNow() {
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&now, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

// The FitOptions of a run and where its morphology came from.
struct FitSetup {
  FitOptions fo;
  std::string morph_source;
};

// Morphology, air, start values and fit settings from the preset and the options; validated
// (with the figure options), so that bad options stop before anything is read or written.
FitSetup BuildFitOptions(const DiscfitOptions& o) {
  FitSetup setup;
  FitOptions& fo = setup.fo;
  // Morphology, air and start values: the preset, then explicit options.
  FlightSpec preset = Preset(o.preset);
  fo.formulation = ParseFormulation(o.model);
  fo.disc = preset.model.disc;
  fo.air = preset.model.air;
  fo.start = preset.model.coef;
  if (o.mass_kg) fo.disc.mass_kg = *o.mass_kg;
  if (o.radius_m) fo.disc.radius_m = *o.radius_m;
  if (o.thickness_m) fo.disc.thickness_m = *o.thickness_m;
  if (o.spin_hz) fo.disc.spin_hz = *o.spin_hz;
  if (o.rho_kg_m3) fo.air.rho_kg_m3 = *o.rho_kg_m3;
  if (o.c_d) fo.start.c_d = *o.c_d;
  if (o.c_m) fo.start.c_m = *o.c_m;
  if (o.e) fo.start.e = *o.e;
  const int morph_given =
      o.mass_kg.has_value() + o.radius_m.has_value() + o.thickness_m.has_value();
  setup.morph_source = morph_given == 0
                           ? "preset " + o.preset + ": assumed, not measured with the tracks"
                       : morph_given == 3 ? std::string("options")
                                          : "options, the rest from preset " + o.preset;
  if (!o.plot_prefix.empty()) o.plot.Validate();  // bad figure options stop before the fit
  fo.disc.Validate();  // an impossible morphology stops here, before anything is read or written
  fo.air.Validate();
  fo.fit_c_d = fo.fit_c_m = fo.fit_e = false;
  if (o.fit != "none" && !o.fit.empty()) {
    for (const std::string& c : Split(o.fit, ',')) {
      if (c == "C_D" || c == "c_d" || c == "CD") {
        fo.fit_c_d = true;
      } else if (c == "C_M" || c == "c_m" || c == "CM") {
        fo.fit_c_m = true;
      } else if (c == "e") {
        fo.fit_e = true;
      } else {
        throw InvalidArgument("--fit '" + o.fit + "': unknown coefficient '" + c +
                              "' (expected C_D, C_M, e or none)");
      }
    }
  }
  fo.ballistic_start = o.ballistic_start;
  fo.orientation = ParseOrientationMode(o.orientation);
  fo.spin_sense = ParseSpinSense(o.spin_sense);
  fo.alpha0_rad = o.alpha0_deg * kDegToRad;
  fo.phi0_given = o.phi0_given;
  fo.phi0_rad = o.phi0_deg * kDegToRad;
  fo.fit_spin = o.fit_spin;
  fo.loss = ParseLossKind(o.loss);
  fo.loss_scale_m = o.loss_scale_m;
  fo.rtol = o.rtol;
  fo.max_iterations = o.max_iterations;
  fo.num_threads = o.threads;
  fo.min_points = o.min_points;
  fo.max_relative_stderr = o.max_relative_stderr;
  fo.Validate();
  return setup;
}

void CheckFrameRates(const std::vector<Track>& tracks, const DiscfitOptions& o);

// Reads the track files (morphology mismatches of their metadata go to morph_notes) and
// checks that they share a frame rate unless allowed otherwise.
std::vector<Track> ReadTracks(
    const DiscfitOptions& o, const FitOptions& fo, std::vector<std::string>* morph_notes,
    std::vector<std::vector<std::pair<std::string, std::string>>>* metadata) {
  for (std::size_t i = 0; i < o.tracks.size(); ++i) {
    for (std::size_t j = 0; j < i; ++j) {
      std::error_code ec;
      if (o.tracks[i] == o.tracks[j] || std::filesystem::equivalent(o.tracks[i], o.tracks[j], ec)) {
        throw InvalidArgument("track " + o.tracks[i] + " given twice (as " + o.tracks[j] +
                              "): its points would count twice and shrink the standard errors");
      }
    }
  }
  std::vector<Track> tracks;
  for (const std::string& path : o.tracks) {
    metadata->emplace_back();
    Track t = ReadTrackForFit(path, o, fo.disc.spin_hz, fo.disc, morph_notes, &metadata->back());
    if (t.spin_source.empty()) {
      t.spin_source = o.spin_hz ? "option --spin-hz" : "preset " + o.preset;
    }
    tracks.push_back(std::move(t));
  }
  CheckFrameRates(tracks, o);
  return tracks;
}

void CheckFrameRates(const std::vector<Track>& tracks, const DiscfitOptions& o) {
  if (tracks.size() > 1 && !o.allow_mixed_fps) {
    double lo = 1e300, hi = 0;
    std::string lo_name, hi_name;
    for (const Track& t : tracks) {
      const double dt = MedianDt(t);
      if (dt < lo) lo = dt, lo_name = t.name;
      if (dt > hi) hi = dt, hi_name = t.name;
    }
    if (hi > lo * 1.01) {
      throw Error("tracks of different frame rates: " + lo_name + " at " + FormatSig(1.0 / lo, 5) +
                  " frames/s, " + hi_name + " at " + FormatSig(1.0 / hi, 5) +
                  " frames/s; fit them separately or pass --allow-mixed-fps");
    }
  }
}

// Residual file names, decided before the fit so that a clash fails early; empty without
// --residuals-dir.
std::vector<std::string> ResidualPaths(const DiscfitOptions& o, std::size_t num_tracks) {
  std::vector<std::string> res_paths;
  if (!o.residuals_dir.empty()) {
    std::set<std::string> used;
    for (std::size_t i = 0; i < num_tracks; ++i) {
      std::string name = Stem(o.tracks[i]) + "_residuals.csv";
      if (!used.insert(name).second) {
        name = std::to_string(i + 1) + "_" + name;
        used.insert(name);
      }
      res_paths.push_back(o.residuals_dir + "/" + name);
    }
  }
  return res_paths;
}

// The summary table on `out` (nothing with --quiet).
void PrintSummary(const DiscfitOptions& o, const FitOptions& fo, const std::string& morph_source,
                  const std::vector<Track>& tracks, const FitResult& r, std::ostream& out) {
  // ---------------------------------------------------------------- summary on stdout
  if (!o.quiet) {
    out << "discfit " << disc::Version() << ": " << tracks.size() << " track(s), model "
        << FormulationName(fo.formulation) << ", jacobian " << r.jacobian << ", loss "
        << LossKindName(fo.loss) << "\n";
    out << "morphology: mass " << FormatSig(fo.disc.mass_kg) << " kg, radius "
        << FormatSig(fo.disc.radius_m) << " m, thickness " << FormatSig(fo.disc.thickness_m) << " m"
        << " (from " << morph_source << ")"
        << "\n";
    for (const Track& t : tracks) {
      if (t.spin_source.rfind("metadata", 0) != 0 && !fo.fit_spin) {
        out << "note: " << t.name << " has no spin_hz metadata: spin " << FormatSig(t.spin_hz)
            << " Hz assumed (" << t.spin_source << ")\n";
      }
    }
    out << "\n"
        << std::left << std::setw(6) << "coef" << std::right << std::setw(12) << "value"
        << std::setw(12) << "stderr" << std::setw(26) << "95% interval" << std::setw(12)
        << "ballistic" << std::setw(12) << "start"
        << "  status\n";
    const CoefficientEstimate* cs[3] = {&r.c_d, &r.c_m, &r.e};
    const double ball[3] = {BallisticCoefficient(r.ballistic.k_d_per_m, fo),
                            BallisticCoefficient(r.ballistic.k_m_per_m, fo), NAN};
    const double start[3] = {r.start.c_d, r.start.c_m, r.start.e};
    for (int i = 0; i < 3; ++i) {
      const CoefficientEstimate& c = *cs[i];
      const bool se = c.identifiable && c.std_error >= 0;
      out << std::left << std::setw(6) << c.name << std::right << std::setw(12)
          << FormatSig(c.value, 5) << std::setw(12) << (se ? FormatSig(c.std_error, 3) : "-")
          << std::setw(26)
          << (se ? "[" + FormatSig(c.ci95_low, 5) + ", " + FormatSig(c.ci95_high, 5) + "]" : "-")
          << std::setw(12)
          << (std::isfinite(ball[i]) && r.ballistic.valid ? FormatSig(ball[i], 4) : "-")
          << std::setw(12) << FormatSig(start[i], 4) << "  "
          << (!c.fitted         ? "fixed"
              : !c.identifiable ? "NOT IDENTIFIABLE"
              : c.reliable      ? "fitted"
                                : "NOT RELIABLE: the model does not follow the data")
          << "\n";
      if (c.fitted && (!c.identifiable || !c.reliable)) out << "      " << c.note << "\n";
    }
    if (r.cov_names.size() > 1) {
      out << "\ncorrelation:";
      for (const auto& n : r.cov_names) out << std::setw(9) << n;
      out << "\n";
      for (int a = 0; a < r.correlation.rows(); ++a) {
        out << std::setw(12) << r.cov_names[a];
        for (int b = 0; b < r.correlation.cols(); ++b)
          out << std::setw(9) << FormatSig(r.correlation(a, b), 3);
        out << "\n";
      }
    }
    const BallisticEstimate& b = r.ballistic;
    const auto pm = [](double v, double se) {
      return FormatSig(v, 4) + (se >= 0 ? " +- " + FormatSig(se, 2) : std::string());
    };
    out << "\nballistic route (thesis §3.1, A = 2 r d = "
        << FormatSig(EdgeOnArea(fo.disc.radius_m, fo.disc.thickness_m))
        << " m^2): k_D = " << pm(b.k_d_per_m, b.k_d_stderr_per_m)
        << " 1/m, k_M = " << pm(b.k_m_per_m, b.k_m_stderr_per_m)
        << " 1/m -> C_D = " << FormatSig(BallisticCoefficient(b.k_d_per_m, fo), 4)
        << ", C_M = " << FormatSig(BallisticCoefficient(b.k_m_per_m, fo), 4) << " (" << b.points
        << " points, " << b.outliers << " outliers";
    if (b.noise_m > 0) {  // one track; a pool over tracks has no single residual or noise
      out << ", rms " << FormatSig(b.rms_residual_m, 3) << " m, noise " << FormatSig(b.noise_m, 3)
          << " m";
    }
    out << (b.model_follows ? "" : ", THE POINT-MASS MODEL DOES NOT FOLLOW THE TRACK")
        << (b.note.empty() ? "" : "; " + b.note) << ")\n";
    out << "\n"
        << std::left << std::setw(40) << "track" << std::right << std::setw(7) << "points"
        << std::setw(5) << "dim" << std::setw(12) << "rms_m" << std::setw(12) << "max_m"
        << std::setw(9) << "V0_m_s" << std::setw(9) << "elev_deg" << std::setw(10) << "spin_hz"
        << std::setw(10) << "alpha0" << std::setw(9) << "phi0"
        << "  sense\n";
    for (const TrackFit& t : r.tracks) {
      const double elev = std::atan2(t.v0.y(), std::hypot(t.v0.x(), t.v0.z())) / kDegToRad;
      std::string name = t.name.size() > 39 ? "..." + t.name.substr(t.name.size() - 36) : t.name;
      out << std::left << std::setw(40) << name << std::right << std::setw(7) << t.n_points
          << std::setw(5) << t.dims << std::setw(12) << FormatSig(t.rms_residual_m, 3)
          << std::setw(12) << FormatSig(t.max_residual_m, 3) << std::setw(9)
          << FormatSig(t.v0.norm(), 4) << std::setw(9) << FormatSig(elev, 4) << std::setw(10)
          << FormatSig(t.spin_hz, 5) << std::setw(10) << FormatSig(t.alpha0_rad / kDegToRad, 3)
          << std::setw(9) << FormatSig(t.phi0_rad / kDegToRad, 4) << "  "
          << SpinSenseName(t.spin_sense) << (t.orientation_fitted ? "" : " (fixed)") << "\n";
      if (!t.spin_sense_note.empty()) out << "      spin sense: " << t.spin_sense_note << "\n";
      if (!t.start_note.empty()) out << "      start: " << t.start_note << "\n";
      if (!t.input_note.empty()) out << "      input: " << t.input_note << "\n";
      if (!t.model_follows)
        out << "      MODEL DOES NOT FOLLOW THIS TRACK: " << t.misfit_note << "\n";
      if (t.spin_source == "fitted") {
        out << "      spin fitted: " << FormatSig(t.spin_hz, 5) << " +- "
            << (t.spin_stderr_hz >= 0 ? FormatSig(t.spin_stderr_hz, 3) : std::string("?"))
            << " Hz\n";
      } else if (t.spin_source.find("fitting it") != std::string::npos) {
        out << "      spin: " << t.spin_source << "\n";
      }
      out << "      tracking-noise estimate " << FormatSig(t.ballistic.noise_m, 3)
          << " m per coordinate (robust local polynomial fit)";
      if (fo.loss == LossKind::kNone && t.ballistic.noise_m > 0) {
        std::size_t gross = 0;
        for (std::size_t k = 0; k < t.t_s.size(); ++k) {
          gross += (t.predicted[k] - t.observed[k]).norm() >
                   10.0 * t.ballistic.noise_m * std::sqrt(t.dims);
        }
        if (gross > 0) {
          out << "; " << gross << " point(s) off by more than 10x that: consider --loss huber";
        }
      }
      if (fo.loss != LossKind::kNone) {
        out << "; " << t.n_downweighted << " point(s) down-weighted below 0.5";
        if (t.n_downweighted > 0) out << " (" << DownweightedList(t, 10) << ")";
        out << ", RMS of the others " << FormatSig(t.rms_inlier_residual_m, 3) << " m";
      }
      out << "\n";
    }
    out << "\nresidual scale " << FormatSig(r.residual_sigma_m, 3) << " m per coordinate, RMS "
        << FormatSig(r.rms_residual_m, 3) << " m over all tracks; " << r.num_residuals
        << " residuals, " << r.num_parameters << " free parameters; " << r.iterations
        << " iterations, " << FormatSig(r.solve_time_s, 3) << " s\n";
    for (const auto& n : r.notes) out << "note: " << n << "\n";
    out << (r.converged ? "converged: yes" : "converged: NO") << " (" << r.termination << ")\n";
  }
}

// The coefficient JSON, the residual CSVs (when res_paths is not empty) and the figures (with
// --plot); the JSON and CSVs atomically.
// `track_extra[i]` (landing, per-track coefficients, group) joins tracks[i]; `top_extra` (mode,
// summary) joins the top level.
CoefficientFile CoefficientsOf(const DiscfitOptions& o, const FitOptions& fo,
                               const std::string& morph_source,
                               const std::vector<std::string>& res_paths, const FitResult& r,
                               const std::vector<json>& track_extra, const json& top_extra) {
  CoefficientFile cf;
  cf.c_d = Entry(r.c_d);
  cf.c_m = Entry(r.c_m);
  cf.e = Entry(r.e);
  cf.has_disc = true;
  cf.disc = fo.disc;
  if (!r.tracks.empty()) cf.disc.spin_hz = r.tracks.front().spin_hz;
  cf.has_air = true;
  cf.air = fo.air;
  cf.model = FormulationName(fo.formulation);
  cf.converged = r.converged;
  json tracks_json = json::array();
  for (std::size_t i = 0; i < r.tracks.size(); ++i) {
    const TrackFit& t = r.tracks[i];
    json tj = {{"file", t.name},
               {"rms_residual_m", t.rms_residual_m},
               {"max_residual_m", t.max_residual_m},
               {"rms_inlier_residual_m", t.rms_inlier_residual_m},
               {"n_downweighted", t.n_downweighted},
               {"downweighted_t_s", DownweightedTimes(t)},
               {"model_follows", t.model_follows},
               {"residual_autocorrelation", t.residual_autocorrelation},
               {"noise_estimate_m", t.ballistic.noise_m},
               {"n_points", t.n_points},
               {"dims", t.dims},
               {"t0_s", t.t0_s},
               {"r0_m", Vec(t.r0)},
               {"v0_m_s", Vec(t.v0)},
               {keys::kLaunchSpeed, t.v0.norm()},
               {"n0", Vec(t.n0)},
               {keys::kAlpha0, t.alpha0_rad / kDegToRad},
               {keys::kPhi0, t.phi0_rad / kDegToRad},
               {"orientation_fitted", t.orientation_fitted},
               {keys::kSpin, t.spin_hz},
               {"spin_source", t.spin_source},
               {"spin_sense", SpinSenseName(t.spin_sense)},
               {"ballistic", BallisticJson(t.ballistic, fo)}};
    if (t.spin_stderr_hz >= 0) tj["spin_stderr_hz"] = t.spin_stderr_hz;
    if (!t.spin_sense_note.empty()) tj["spin_sense_note"] = t.spin_sense_note;
    if (!t.start_note.empty()) tj["start_note"] = t.start_note;
    if (!t.misfit_note.empty()) tj["misfit_note"] = t.misfit_note;
    if (!t.input_note.empty()) tj["input_note"] = t.input_note;
    if (!t.morphology_source.empty()) {
      tj["disc"] = {{keys::kMass, t.disc.mass_kg},
                    {keys::kRadius, t.disc.radius_m},
                    {keys::kThickness, t.disc.thickness_m}};
      tj["disc_source"] = t.morphology_source;
      FitOptions own = fo;
      own.disc = t.disc;
      tj["ballistic"] = BallisticJson(t.ballistic, own);
    }
    if (!res_paths.empty() && !t.t_s.empty()) tj["residuals_csv"] = res_paths[i];
    if (i < track_extra.size()) {
      for (const auto& [k, v] : track_extra[i].items()) tj[k] = v;
    }
    tracks_json.push_back(tj);
  }
  json extra;
  extra["tracks"] = tracks_json;
  extra["covariance"] = {{"parameters", r.cov_names}, {"matrix", MatrixJson(r.covariance)}};
  extra["correlation"] = {{"parameters", r.cov_names}, {"matrix", MatrixJson(r.correlation)}};
  extra["ballistic"] = BallisticJson(r.ballistic, fo);
  extra["ballistic"]["area_m2"] = EdgeOnArea(fo.disc.radius_m, fo.disc.thickness_m);
  extra["ballistic"]["method"] =
      "thesis §3.1: whole-track fit of a point mass with constant k_D, k_M (k = a/V^2 along/across "
      "v after removing gravity), C = 2 m k / (rho A), A = 2 r d";
  extra["start"] = {{keys::kCD, r.start.c_d},
                    {keys::kCM, r.start.c_m},
                    {keys::kE, r.start.e},
                    {"source", fo.ballistic_start ? "ballistic estimates for fitted C_D, C_M; "
                                                    "preset/options otherwise"
                                                  : "preset/options"}};
  extra["fit"] = {{"converged", r.converged},
                  {"termination", r.termination},
                  {"iterations", r.iterations},
                  {"initial_cost", r.initial_cost},
                  {"final_cost", r.final_cost},
                  {"num_residuals", r.num_residuals},
                  {"num_parameters", r.num_parameters},
                  {"residual_sigma_m", r.residual_sigma_m},
                  {"covariance_inflation", r.covariance_inflation},
                  {"rms_residual_m", r.rms_residual_m},
                  {"jacobian", r.jacobian},
                  {"solve_time_s", r.solve_time_s},
                  {"notes", r.notes}};
  extra["disc_source"] = morph_source;
  for (const auto& [k, v] : top_extra.items()) extra[k] = v;
  extra["options"] = {{"model", o.model},
                      {"preset", o.preset},
                      {"fit", o.fit},
                      {"orientation", o.orientation},
                      {"spin_sense", o.spin_sense},
                      {"fit_spin", o.fit_spin},
                      {"loss", o.loss},
                      {"loss_scale_m", o.loss_scale_m},
                      {"rtol", o.rtol},
                      {"max_iterations", o.max_iterations},
                      {"columns", o.columns},
                      {"units", o.units},
                      {"dims", o.dims},
                      {"ballistic_start", o.ballistic_start},
                      {"thin", o.thin},
                      {"max_relative_stderr", o.max_relative_stderr}};
  extra["provenance"] = {{"tool", "discfit"},
                         {"version", disc::Version()},
                         {"command", o.command_line},
                         {"tracks", o.tracks},
                         {"time_utc", UtcNow()}};
  cf.extra = extra;
  return cf;
}

void WriteOutputs(const DiscfitOptions& o, const FitOptions& fo, const std::string& morph_source,
                  const std::vector<std::string>& res_paths, const FitResult& r,
                  const std::vector<json>& track_extra, const json& top_extra, std::ostream& out,
                  std::ostream& err) {
  const CoefficientFile cf =
      CoefficientsOf(o, fo, morph_source, res_paths, r, track_extra, top_extra);

  // Per-track residual tables: written as CSVs on request and drawn by --plot.
  std::vector<TrackTable> residual_tables;
  for (std::size_t i = 0; i < r.tracks.size(); ++i) {
    const TrackFit& t = r.tracks[i];
    TrackTable tab;
    tab.SetMeta("tool", std::string("discfit ") + disc::Version());
    tab.SetMeta("source", t.name);
    tab.SetMeta("model", FormulationName(fo.formulation));
    tab.SetMeta(keys::kCD, FormatDouble(r.c_d.value));
    tab.SetMeta(keys::kCM, FormatDouble(r.c_m.value));
    tab.SetMeta(keys::kE, FormatDouble(r.e.value));
    tab.SetMeta("rms_residual_m", FormatDouble(t.rms_residual_m));
    tab.SetMeta("converged", r.converged ? "true" : "false");
    const int d = t.dims;
    const char* axes[3] = {"x", "y", "z"};
    tab.columns.push_back("t_s");
    for (const char* kind : {"obs", "pred", "res"}) {
      for (int k = 0; k < d; ++k) tab.columns.push_back(std::string(axes[k]) + "_" + kind + "_m");
    }
    tab.columns.push_back("res_m");
    const bool weighted = fo.loss != LossKind::kNone;
    if (weighted) tab.columns.push_back("weight");
    for (std::size_t k = 0; k < t.t_s.size(); ++k) {
      std::vector<double> row = {t.t_s[k]};
      for (int a = 0; a < d; ++a) row.push_back(t.observed[k][a]);
      for (int a = 0; a < d; ++a) row.push_back(t.predicted[k][a]);
      for (int a = 0; a < d; ++a) row.push_back(t.predicted[k][a] - t.observed[k][a]);
      row.push_back((t.predicted[k] - t.observed[k]).norm());
      if (weighted) row.push_back(t.weight[k]);
      tab.rows.push_back(row);
    }
    residual_tables.push_back(std::move(tab));
  }
  if (!res_paths.empty()) {
    EnsureDirectory(o.residuals_dir);
    for (std::size_t i = 0; i < residual_tables.size(); ++i) {
      if (!r.tracks[i].t_s.empty()) WriteTrackCsv(res_paths[i], residual_tables[i]);
    }
  }
  // A per-track fit that failed has no residuals to draw.
  residual_tables.erase(std::remove_if(residual_tables.begin(), residual_tables.end(),
                                       [](const TrackTable& t) { return t.rows.empty(); }),
                        residual_tables.end());
  WriteCoefficientFile(o.output, cf);
  // Always said, so that `discfit tracks/*.csv` tells where its default output went.
  out << "wrote " << o.output << "\n";
  if (!o.plot_prefix.empty()) {
    for (const std::string& f : PlotFit(ToJson(cf), residual_tables, o.plot_prefix, o.plot, err)) {
      if (!o.quiet) out << "figure " << f << "\n";
    }
  }
}

// ------------------------------------------------------------------ issue 9: per-seed answers

// Where a track's ground lies: `height_m` below its first observed point.
struct GroundInfo {
  std::optional<double> height_m;
  std::string source;  // "metadata launch_height_m" or "option --ground-height"
};

std::string MetaValue(const std::vector<std::pair<std::string, std::string>>& meta,
                      const std::string& key) {
  for (const auto& [k, v] : meta) {
    if (k == key) return v;
  }
  return "";
}

// Per track: the metadata launch_height_m, else --ground-height, else none. Bad metadata fails
// before the fit.
std::vector<GroundInfo> GroundHeights(
    const DiscfitOptions& o,
    const std::vector<std::vector<std::pair<std::string, std::string>>>& meta) {
  std::vector<GroundInfo> g(meta.size());
  for (std::size_t i = 0; i < meta.size(); ++i) {
    const std::string m = MetaValue(meta[i], "launch_height_m");
    if (!m.empty()) {
      double v = 0;
      if (!ParseFiniteDouble(m, &v) || v < 0) {
        throw InputError(o.tracks[i], 0,
                         "metadata launch_height_m: expected a number >= 0, got \"" + m + "\"");
      }
      g[i].height_m = v;
      g[i].source = "metadata launch_height_m";
    } else if (o.ground_height_m) {
      g[i].height_m = *o.ground_height_m;
      g[i].source = "option --ground-height";
    }
  }
  return g;
}

// One seed's answers, whichever the mode: its fit, coefficients, landing and group.
struct SeedRow {
  std::string file, group;
  std::string error;              // the per-track fit failed (then `fit` is null)
  const TrackFit* fit = nullptr;  // into the FitResult that holds it
  CoefficientEstimate coef[3];    // C_D, C_M, e used for this track
  bool converged = false;
  GroundInfo ground;
  std::optional<LandingEstimate> landing;  // empty: no ground height
};

LandingEstimate LandTrack(const FitOptions& fo, const CoefficientEstimate (&c)[3],
                          const TrackFit& t, const Track& track, double ground_height_m) {
  const Coefficients coef{c[0].value, c[1].value, c[2].value};
  const double ground_y = track.r_m.front().y() - ground_height_m;
  return PredictLanding(OptionsForTrack(fo, track), LaunchVectorOf(coef, t), ground_y,
                        &t.launch_covariance);
}

json NumberOrNull(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

json LandingJson(const SeedRow& s) {
  if (!s.landing) {
    return {{"note", "no ground height: give --ground-height H or '# launch_height_m:' metadata"}};
  }
  const LandingEstimate& l = *s.landing;
  json j = {{"ground_height_m", *s.ground.height_m},
            {"ground_height_source", s.ground.source},
            {"ground_y_m", l.ground_y_m},
            {"landed", l.landed}};
  if (l.landed) {
    j["range_m"] = l.range_m;
    j["range_stderr_m"] = l.range_stderr_m >= 0 ? json(l.range_stderr_m) : json(nullptr);
    j["range_ci95_m"] = l.range_stderr_m >= 0
                            ? json::array({l.range_ci95_low_m, l.range_ci95_high_m})
                            : json(nullptr);
    j["flight_time_s"] = l.flight_time_s;
    j["point_m"] = Vec(l.point_m);
    j["method"] =
        "first downward crossing of the ground from the fitted launch state; range sqrt(dx^2 + "
        "dz^2) from the fitted launch point; interval: delta method over the covariance of the "
        "coefficients and this track's launch parameters, range +- 1.96 stderr";
  }
  if (!l.note.empty()) j["note"] = l.note;
  return j;
}

json SummaryJson(const SampleSummary& s) {
  return {{"n", s.n},
          {"mean", NumberOrNull(s.mean)},
          {"sd", NumberOrNull(s.sd)},
          {"ci95", s.n >= 2 ? json::array({s.ci95_low, s.ci95_high}) : json(nullptr)}};
}

// Population summary over the seeds whose fit converged: each coefficient over the tracks where
// it is fitted, identifiable and reliable (the unreliable ones are counted), the range over the
// landed ones.
json PopulationJson(const std::vector<const SeedRow*>& rows) {
  json j = json::object();
  const char* names[3] = {keys::kCD, keys::kCM, keys::kE};
  for (int c = 0; c < 3; ++c) {
    std::vector<double> v;
    std::size_t unreliable = 0;  // identifiable, but the model did not follow the track
    for (const SeedRow* r : rows) {
      if (r->fit && r->converged && r->coef[c].fitted && r->coef[c].identifiable) {
        if (r->coef[c].reliable) {
          v.push_back(r->coef[c].value);
        } else {
          ++unreliable;
        }
      }
    }
    j[names[c]] = SummaryJson(Summarize(v));
    j[names[c]]["n_unreliable"] = unreliable;
  }
  std::vector<double> range;
  for (const SeedRow* r : rows) {
    if (r->fit && r->converged && r->landing && r->landing->landed) {
      range.push_back(r->landing->range_m);
    }
  }
  j["range_m"] = SummaryJson(Summarize(range));
  return j;
}

std::string CsvCell(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

// --table: one row per track, atomically.
void WriteSeedTable(const DiscfitOptions& o, const std::vector<SeedRow>& rows) {
  std::ostringstream t;
  t << "# tool: discfit " << disc::Version() << "\n# command: " << o.command_line << "\n# mode: "
    << (o.per_track ? "per-track (coefficients of each track's own fit)"
                    : "joint (coefficients shared by all tracks)")
    << "\n";
  t << "track,file,group,converged,points,dims,rms_residual_m,launch_speed_m_s,elevation_deg,"
       "spin_hz,c_d,c_d_se,c_m,c_m_se,e,e_se,ground_height_m,range_m,range_ci95_low_m,"
       "range_ci95_high_m,flight_time_s,landing_x_m,landing_y_m,landing_z_m,note\n";
  auto num = [](double v) { return std::isfinite(v) ? FormatDouble(v) : std::string(); };
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const SeedRow& r = rows[i];
    t << i + 1 << "," << CsvCell(r.file) << "," << CsvCell(r.group) << ","
      << (r.converged ? "yes" : "no") << ",";
    if (!r.fit) {
      t << ",,,,,,,,,,,,,,,,,,,," << CsvCell("fit failed: " + r.error) << "\n";
      continue;
    }
    const TrackFit& f = *r.fit;
    const double elev = std::atan2(f.v0.y(), std::hypot(f.v0.x(), f.v0.z())) / kDegToRad;
    t << f.n_points << "," << f.dims << "," << num(f.rms_residual_m) << "," << num(f.v0.norm())
      << "," << num(elev) << "," << num(f.spin_hz);
    for (const CoefficientEstimate& c : r.coef) {
      const bool se = c.identifiable && c.std_error >= 0;
      t << "," << num(c.value) << "," << (se ? num(c.std_error) : "");
    }
    std::string note;
    if (r.landing && r.landing->landed) {
      const LandingEstimate& l = *r.landing;
      const bool ci = l.range_stderr_m >= 0;
      t << "," << num(*r.ground.height_m) << "," << num(l.range_m) << ","
        << (ci ? num(l.range_ci95_low_m) : "") << "," << (ci ? num(l.range_ci95_high_m) : "") << ","
        << num(l.flight_time_s) << "," << num(l.point_m.x()) << "," << num(l.point_m.y()) << ","
        << num(l.point_m.z());
      note = l.note;
    } else {
      t << "," << (r.ground.height_m ? num(*r.ground.height_m) : "") << ",,,,,,,";
      note = r.landing ? r.landing->note : "no ground height";
    }
    t << "," << CsvCell(note) << "\n";
  }
  WriteFileAtomically(o.table_csv, t.str());
}

std::string Shorten(const std::string& name, std::size_t width) {
  return name.size() > width ? "..." + name.substr(name.size() - (width - 3)) : name;
}

// The landing table on `out`.
void PrintLandings(const std::vector<SeedRow>& rows, std::ostream& out) {
  std::size_t without = 0;
  for (const SeedRow& r : rows) without += !r.landing;
  if (without == rows.size()) {
    out << "\nlanding: not predicted (give --ground-height H, or '# launch_height_m:' metadata in "
           "the tracks)\n";
    return;
  }
  out << "\nlanding (first downward crossing of the ground; range sqrt(dx^2+dz^2) from the fitted "
         "launch point; 95% interval by the delta method):\n"
      << std::left << std::setw(40) << "track" << std::right << std::setw(10) << "ground_m"
      << std::setw(11) << "range_m" << std::setw(24) << "95% interval" << std::setw(10)
      << "flight_s" << std::setw(30) << "landing point (x, y, z) m"
      << "\n";
  for (const SeedRow& r : rows) {
    out << std::left << std::setw(40) << Shorten(r.file, 39) << std::right;
    if (!r.landing) {
      out << "  no ground height: not predicted\n";
      continue;
    }
    const LandingEstimate& l = *r.landing;
    out << std::setw(10) << FormatSig(*r.ground.height_m, 4);
    if (!l.landed) {
      out << "  " << l.note << "\n";
      continue;
    }
    out << std::setw(11) << FormatSig(l.range_m, 5) << std::setw(24)
        << (l.range_stderr_m >= 0 ? "[" + FormatSig(l.range_ci95_low_m, 4) + ", " +
                                        FormatSig(l.range_ci95_high_m, 4) + "]"
                                  : std::string("-"))
        << std::setw(10) << FormatSig(l.flight_time_s, 4) << std::setw(30)
        << "(" + FormatSig(l.point_m.x(), 4) + ", " + FormatSig(l.point_m.y(), 4) + ", " +
               FormatSig(l.point_m.z(), 4) + ")"
        << "\n";
  }
  if (without > 0) {
    out << "note: " << without
        << " track(s) without a ground height: no landing (give --ground-height H or "
           "'# launch_height_m:' metadata)\n";
  }
}

std::string SummaryLine(const json& s) {
  std::ostringstream l;
  const int n = s.at("n").get<int>();
  l << "n " << n;
  if (n >= 1) l << ", mean " << FormatSig(s.at("mean").get<double>(), 5);
  if (n >= 2) {
    l << ", sd " << FormatSig(s.at("sd").get<double>(), 3) << ", 95% CI of the mean ["
      << FormatSig(s.at("ci95")[0].get<double>(), 5) << ", "
      << FormatSig(s.at("ci95")[1].get<double>(), 5) << "]";
  }
  return l.str();
}

// The dispersal map (issue 9, part 8). Seeds with a lateral coordinate (3-D tracks): a top view
// of every landed seed's landing point relative to its launch point, with the 95 % interval of
// its range drawn along the launch-to-landing line. Camera-plane tracks only (every landing on
// the downrange axis, where a top view piles all seeds onto one line): a range chart, one row per
// seed, its range with the 95 % interval. Seeds coloured by number, labelled by their short file
// names (from 10 seeds on, a few labelled: TrackStyle). Returns the picture (or script) path, or
// nothing when no seed landed.
std::vector<std::string> PlotDispersal(const std::vector<SeedRow>& rows, const std::string& prefix,
                                       const PlotOptions& opt) {
  struct Landed {
    std::size_t row;
    double dx, dz, lo, hi;  // landing point minus launch point; interval ends as range fractions
  };
  std::vector<Landed> seeds;
  bool lateral = false;
  std::vector<std::string> files;
  for (const SeedRow& r : rows) files.push_back(r.file);
  const std::vector<std::string> names = ShortTrackNames(files);
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const SeedRow& r = rows[i];
    if (!(r.fit && r.landing && r.landing->landed)) continue;
    const LandingEstimate& l = *r.landing;
    const bool ci = l.range_stderr_m >= 0 && l.range_m > 0;
    seeds.push_back({i, l.point_m.x() - r.fit->r0.x(), l.point_m.z() - r.fit->r0.z(),
                     ci ? l.range_ci95_low_m / l.range_m : 1,
                     ci ? l.range_ci95_high_m / l.range_m : 1});
    lateral = lateral || r.fit->dims == 3;
  }
  if (seeds.empty()) return {};
  const TrackStyle style(seeds.size());
  std::ostringstream d, labels;
  std::string plot;
  const std::string title_end = "\nbars: 95% interval of the range (delta method)";
  if (lateral) {
    d << "# dx_m dz_m lo_dx_m lo_dz_m hi_dx_m hi_dz_m seed (landing point minus launch point; "
         "interval ends of the range); index 1: the launch point (black square)\n";
    double max_x = 0, max_z = 0;
    for (std::size_t k = 0; k < seeds.size(); ++k) {
      const Landed& s = seeds[k];
      d << FormatDouble(s.dx) << ' ' << FormatDouble(s.dz) << ' ' << FormatDouble(s.lo * s.dx)
        << ' ' << FormatDouble(s.lo * s.dz) << ' ' << FormatDouble(s.hi * s.dx) << ' '
        << FormatDouble(s.hi * s.dz) << ' ' << s.row + 1 << "\n";
      labels << style.Label(k, std::to_string(s.row + 1) + " " + names[s.row], s.dx, s.dz);
      max_x = std::max(max_x, std::abs(s.hi * s.dx));
      max_z = std::max(max_z, std::max(std::abs(s.hi * s.dz), std::abs(s.lo * s.dz)));
    }
    d << "\n\n# the launch point\n0 0\n";
    // The lateral spread of a dispersal study is a small fraction of the range: to one scale the
    // seeds would lie on a thin strip. The lateral axis spans the seeds (at least a twentieth of
    // the range), and the title gives how much it is stretched.
    const double half_z = std::max(1.2 * max_z, 0.05 * max_x);
    const double stretch = (1.15 * max_x / (2 * half_z)) / 1.5;  // plot area about 3:2
    plot = "set title " +
           GnuplotText("Dispersal: landing points of " + std::to_string(seeds.size()) +
                       " seeds relative to their launch points (top view" +
                       (stretch > 1.2 ? ", lateral axis stretched " + FormatSig(stretch, 2) + "x"
                                      : std::string()) +
                       ")" + title_end) +
           " noenhanced\nset key noenhanced\nset xrange [" + FormatDouble(-0.02 * max_x) + ":" +
           FormatDouble(1.15 * max_x) + "]\nset yrange [" + FormatDouble(-half_z) + ":" +
           FormatDouble(half_z) + "]\nset xlabel 'downrange x (m)'\nset ylabel 'lateral z (m)'\n" +
           style.Setup() + labels.str() + "plot ";
    for (std::size_t k = 0; k < seeds.size(); ++k) {
      const std::string every = "every ::" + std::to_string(k) + "::" + std::to_string(k);
      plot += std::string(k ? ", " : "") + "@DATA@ index 0 " + every +
              " using 3:4:($5-$3):($6-$4) with vectors nohead lw 2 " + style.Colour(k) + " " +
              style.Title(std::to_string(seeds[k].row + 1) + " " + names[seeds[k].row]) +
              ", @DATA@ index 0 " + every + " using 1:2 with points pt 7 ps 0.8 " +
              style.Colour(k) + " notitle";
    }
    plot += ", @DATA@ index 1 using 1:2 with points pt 5 ps 1.2 lc rgb 'black' title 'launch'\n";
  } else {
    d << "# range_m lo_m hi_m row colour seed (camera-plane tracks: landing on the downrange "
         "axis)\n";
    double max_r = 0;
    for (std::size_t k = 0; k < seeds.size(); ++k) {
      const Landed& s = seeds[k];
      const double range = std::hypot(s.dx, s.dz), row = double(seeds.size() - k);
      d << FormatDouble(range) << ' ' << FormatDouble(s.lo * range) << ' '
        << FormatDouble(s.hi * range) << ' ' << FormatDouble(row) << ' ' << k + 1 << ' '
        << s.row + 1 << "\n";
      max_r = std::max(max_r, s.hi * range);
      if (!style.many() || style.Labelled(k)) {
        // The interval in numbers too: a few millimetres in metres of range are not visible.
        const std::string text = names[s.row] + "  " + FormatSig(range, 4) + " m [" +
                                 FormatSig(s.lo * range, 4) + ", " + FormatSig(s.hi * range, 4) +
                                 "]";
        labels << "set label " << k + 1 << " " << GnuplotText(text) << " at "
               << FormatDouble(s.hi * range) << "," << FormatDouble(row)
               << " offset char 1,0 left noenhanced font ',9'\n";
      }
    }
    plot = "set title " +
           GnuplotText("Dispersal: range of each of " + std::to_string(seeds.size()) +
                       " seeds from its launch point (camera-plane tracks: no lateral "
                       "coordinate)" +
                       title_end) +
           " noenhanced\nset xrange [0:" + FormatDouble(1.6 * max_r) +
           "]\nset yrange [0:" + std::to_string(seeds.size() + 1) +
           "]\nset xlabel 'range from the launch point (m)'\nset ylabel 'seed'\nunset key\n" +
           // Seed numbers on the axis (up to 40 rows; beyond, the labelled few name them).
           (seeds.size() <= 40 ? "" : "unset ytics\n") +
           (style.many() ? style.Setup() : std::string()) + labels.str() +
           "plot @DATA@ using 1:4:2:3" + (style.many() ? ":5" : "") +
           (seeds.size() <= 40 ? ":ytic(6)" : "") + " with xerrorbars pt 7 ps 0.8 lw 2 " +
           (style.many() ? "lc palette" : "lc rgb '#21908d'") + " notitle\n";
  }
  FigureWriter fw(prefix, opt);
  fw.Write("dispersal", d.str(), "set grid\n" + plot);
  return fw.pictures();
}

// The per-track table and the population summaries on `out`.
void PrintPerTrack(const DiscfitOptions& o, const FitOptions& fo, const std::string& morph_source,
                   const std::vector<SeedRow>& rows, const json& summary, const json& groups,
                   std::ostream& out) {
  out << "discfit " << disc::Version() << ": " << rows.size()
      << " track(s) fitted one by one, model " << FormulationName(fo.formulation) << ", loss "
      << LossKindName(fo.loss) << "\n";
  out << "morphology: mass " << FormatSig(fo.disc.mass_kg) << " kg, radius "
      << FormatSig(fo.disc.radius_m) << " m, thickness " << FormatSig(fo.disc.thickness_m)
      << " m (from " << morph_source << ")\n\n";
  out << std::left << std::setw(40) << "track" << std::right << std::setw(7) << "points"
      << std::setw(11) << "rms_m" << std::setw(9) << "V0_m_s" << std::setw(22) << "C_D +- se"
      << std::setw(22) << "C_M +- se" << std::setw(22) << "e +- se"
      << "  status\n";
  for (const SeedRow& r : rows) {
    out << std::left << std::setw(40) << Shorten(r.file, 39) << std::right;
    if (!r.fit) {
      out << "  FIT FAILED: " << r.error << "\n";
      continue;
    }
    out << std::setw(7) << r.fit->n_points << std::setw(11) << FormatSig(r.fit->rms_residual_m, 3)
        << std::setw(9) << FormatSig(r.fit->v0.norm(), 4);
    for (const CoefficientEstimate& c : r.coef) {
      std::string cell = FormatSig(c.value, 4);
      if (!c.fitted) {
        cell += " fixed";
      } else if (!c.identifiable) {
        cell += " n.i.";
      } else if (c.std_error >= 0) {
        cell += " +- " + FormatSig(c.std_error, 2) + (c.reliable ? "" : " UNRELIABLE");
      }
      out << std::setw(22) << cell;
    }
    out << "  " << (r.converged ? "converged" : "NOT CONVERGED") << "\n";
  }
  out << "(n.i.: not identifiable from this track, held at the given value; UNRELIABLE: the model "
         "does not follow this track; both are left out of the summary)\n";
  auto print_summary = [&](const json& s, const std::string& indent) {
    for (const char* k : {keys::kCD, keys::kCM, keys::kE, "range_m"}) {
      out << indent << std::left << std::setw(8) << k << std::right << SummaryLine(s.at(k)) << "\n";
    }
  };
  out << "\npopulation summary (converged tracks; a coefficient over the tracks where it is "
         "identifiable; 95% interval of the mean from the t distribution):\n";
  print_summary(summary, "  ");
  if (!groups.is_null()) {
    for (const auto& [value, s] : groups.at("values").items()) {
      out << "  " << o.group_by << " = " << value << ":\n";
      print_summary(s, "    ");
    }
  }
}

}  // namespace

void ApplyMetadataMorphology(const std::vector<std::pair<std::string, std::string>>& metadata,
                             const std::string& name, const DiscfitOptions& o,
                             const DiscParams& used_disc, Track* t,
                             std::vector<std::string>* morphology_notes) {
  // Morphology: the track's own metadata (disctrack writes what it was told) unless the option
  // is given; an option that differs from the metadata is said.
  const struct {
    const char* key;
    const char* option;
    const std::optional<double>& given;
    double used;
    double* own;
  } morph[] = {
      {"mass_kg", "--mass", o.mass_kg, used_disc.mass_kg, &t->mass_kg},
      {"radius_m", "--radius", o.radius_m, used_disc.radius_m, &t->radius_m},
      {"thickness_m", "--thickness", o.thickness_m, used_disc.thickness_m, &t->thickness_m}};
  std::vector<std::string> from_meta;
  for (const auto& m : morph) {
    std::string text;
    for (const auto& [k, v] : metadata) {
      if (k == m.key) text = v;
    }
    if (text.empty()) continue;
    double v = 0;
    if (!ParseFiniteDouble(text, &v) || !(v > 0)) {
      throw InputError(name, 0,
                       std::string("metadata ") + m.key + ": '" + text +
                           "' is not a number > 0 (fix it, or give " + m.option + ")");
    }
    if (!m.given) {
      *m.own = v;
      from_meta.push_back(m.key);
    } else if (morphology_notes && std::abs(v - m.used) > 1e-9 * std::abs(m.used)) {
      morphology_notes->push_back(name + ": metadata " + m.key + " = " + text + " differs from " +
                                  m.option + " " + FormatSig(m.used) + ", which is used");
    }
  }
  if (!from_meta.empty()) {
    std::string keys;
    for (const std::string& k : from_meta) keys += (keys.empty() ? "" : ", ") + k;
    t->morphology_source = "track metadata (" + keys + ")";
  }
}

bool FlaggedPoints::Keep(double q, bool has_sigma) {
  if (!std::isfinite(q)) return true;
  const int bits = static_cast<int>(q);
  if (bits & 1) {
    ++edge_;
    return false;
  }
  if (bits & 2) {
    if (!has_sigma) {
      ++merged_;
      return false;
    }
    ++merged_kept_;
  }
  return true;
}

std::string FlaggedPoints::Note() const {
  std::string note;
  if (edge_ + merged_ > 0) {
    note = std::to_string(edge_ + merged_) + " point(s) flagged by disctrack left out (" +
           std::to_string(edge_) + " touching the frame edge, " + std::to_string(merged_) +
           " merged with another blob: column quality)";
  }
  if (merged_kept_ > 0) {
    note += std::string(note.empty() ? "" : "; ") + std::to_string(merged_kept_) +
            " merged-blob point(s) (quality bit 2) kept, weighted by their sigma_m";
  }
  return note;
}

Track ReadTrackForFit(const std::string& path, const DiscfitOptions& o, double spin_hz_default,
                      const DiscParams& used_disc, std::vector<std::string>* morphology_notes,
                      std::vector<std::pair<std::string, std::string>>* metadata) {
  const ColumnMap cm = ParseColumns(o.columns);
  double lscale = 1, tscale = 1;
  ParseUnits(o.units, &lscale, &tscale);
  const TrackTable table = ReadTrackCsv(path);
  if (metadata) *metadata = table.metadata;
  for (const std::string* c : {&cm.t, &cm.x, &cm.y}) {
    if (!table.HasColumn(*c)) {
      throw InputError(
          path, 0, "missing column " + *c + " (columns are: " + [&] {
            std::string s;
            for (const auto& n : table.columns) s += (s.empty() ? "" : ",") + n;
            return s;
          }() + "; map them with --columns t=...,x=...,y=...)");
    }
  }
  bool has_z = false;
  if (o.dims == "3") {
    if (!table.HasColumn(cm.z)) throw InputError(path, 0, "--dims 3: missing column " + cm.z);
    has_z = true;
  } else if (o.dims == "auto") {
    if (cm.z_explicit && !table.HasColumn(cm.z)) {
      throw InputError(path, 0, "missing column " + cm.z + " (mapped with --columns z=...)");
    }
    has_z = table.HasColumn(cm.z);
  } else if (o.dims != "2") {
    throw InvalidArgument("--dims '" + o.dims + "': expected auto, 2 or 3");
  }
  const int it = table.Column(cm.t), ix = table.Column(cm.x), iy = table.Column(cm.y);
  const int iz = has_z ? table.Column(cm.z) : -1;
  // Per-point uncertainty (disctrack's sigma_m, in the positions' length unit): weights.
  const int is = table.Column("sigma_m");
  const int iq = table.Column("quality");  // disctrack's flags (FlaggedPoints)
  FlaggedPoints flagged;
  Track t;
  t.name = path;
  t.has_z = has_z;
  if (o.thin < 1) throw InvalidArgument("--thin " + std::to_string(o.thin) + ": must be >= 1");
  for (std::size_t r = 0; r < table.rows.size(); r += static_cast<std::size_t>(o.thin)) {
    const auto& row = table.rows[r];
    const double time = row[it] * tscale;
    const long line = r < table.row_lines.size() ? table.row_lines[r] : 0;
    if (!t.t_s.empty() && !(time > t.t_s.back())) {
      throw InputError(path, line,
                       "column " + cm.t + ": time " + FormatSig(row[it], 10) +
                           " is not after the previous row's: time must be strictly increasing");
    }
    if (iq >= 0 && !flagged.Keep(row[iq], is >= 0)) continue;
    t.t_s.push_back(time);
    t.r_m.emplace_back(row[ix] * lscale, row[iy] * lscale, iz >= 0 ? row[iz] * lscale : 0.0);
    if (is >= 0) {
      if (!(row[is] > 0)) {
        throw InputError(path, line,
                         "column sigma_m: " + FormatSig(row[is]) +
                             ": must be > 0 (a standard "
                             "deviation; drop the column to fit unweighted)");
      }
      t.sigma_m.push_back(row[is] * lscale);
    }
  }
  t.input_note = flagged.Note();
  ApplyMetadataMorphology(table.metadata, path, o, used_disc, &t, morphology_notes);
  if (t.t_s.size() < o.min_points) {
    throw InputError(path, 0,
                     std::to_string(t.t_s.size()) + " samples: need at least " +
                         std::to_string(o.min_points) + " (--min-points)");
  }
  const std::string spin = table.Meta("spin_hz");
  if (!spin.empty()) {
    double v = 0;
    if (!ParseFiniteDouble(spin, &v) || !(v > 0)) {
      throw InputError(path, 0, "metadata spin_hz: expected a number > 0, got \"" + spin + "\"");
    }
    t.spin_hz = v;
    t.spin_source = "metadata spin_hz";
  } else {
    t.spin_hz = spin_hz_default;
  }
  return t;
}

DiscfitSetup BuildDiscfitSetup(const DiscfitOptions& o) {
  const FitSetup s = BuildFitOptions(o);
  return {s.fo, s.morph_source};
}

void ResolveMorphology(const std::vector<Track>& tracks, const DiscfitOptions& o,
                       DiscfitSetup* setup) {
  const auto own = [](const Track& t) { return !t.morphology_source.empty(); };
  if (tracks.empty() || std::none_of(tracks.begin(), tracks.end(), own)) return;
  const Track& t0 = tracks.front();
  const std::optional<DiscParams> common = CommonMorphology(setup->fit, tracks);
  const bool same = common && std::all_of(tracks.begin(), tracks.end(), [&](const Track& t) {
                      return t.morphology_source == t0.morphology_source;
                    });
  if (same) {
    setup->fit.disc = *common;
    // Each quantity's source: the tracks' metadata, an option, or the preset.
    const struct {
      const char* key;
      bool from_meta, given;
    } fields[] = {{"mass_kg", t0.mass_kg > 0, o.mass_kg.has_value()},
                  {"radius_m", t0.radius_m > 0, o.radius_m.has_value()},
                  {"thickness_m", t0.thickness_m > 0, o.thickness_m.has_value()}};
    std::string options, preset;
    for (const auto& f : fields) {
      if (f.from_meta) continue;
      std::string& list = f.given ? options : preset;
      list += (list.empty() ? "" : ", ") + std::string(f.key);
    }
    setup->morph_source = t0.morphology_source + (tracks.size() > 1 ? " of every track" : "");
    if (!options.empty()) setup->morph_source += "; options (" + options + ")";
    if (!preset.empty()) {
      setup->morph_source += "; preset " + o.preset + " (" + preset + "): assumed";
    }
  } else {
    const auto n_own = std::count_if(tracks.begin(), tracks.end(), own);
    setup->morph_source = "each track's own: track metadata of " + std::to_string(n_own) + " of " +
                          std::to_string(tracks.size()) + " tracks (tracks[i].disc); otherwise " +
                          setup->morph_source;
  }
}

void CheckTrackFrameRates(const std::vector<Track>& tracks, const DiscfitOptions& o) {
  CheckFrameRates(tracks, o);
}

// Above this many points per track a warning suggests --thin (issue 13: 3.3 M points took
// 3 min and 2.6 GB).
constexpr std::size_t kLargeTrackPoints = 20000;

namespace {

// The misfit check: the residuals should be at the tracking noise. Much larger residuals mean the
// model, its fixed parts (orientation, spin, morphology) or outliers bias the coefficients, and
// the standard errors do not mean what they say.
void WarnMisfit(const FitOptions& fo, const FitResult& r, const std::string& what,
                std::ostream& err) {
  std::vector<double> noise;
  for (const TrackFit& t : r.tracks) {
    if (t.ballistic.noise_m > 0) noise.push_back(t.ballistic.noise_m);
  }
  if (noise.empty()) return;
  std::nth_element(noise.begin(), noise.begin() + noise.size() / 2, noise.end());
  const double typical = noise[noise.size() / 2];
  if (r.residual_sigma_m > 3 * typical) {
    err << "discfit: warning: " << what << "the residual scale " << FormatSig(r.residual_sigma_m, 3)
        << " m is " << FormatSig(r.residual_sigma_m / typical, 2)
        << "x the tracking-noise estimate " << FormatSig(typical, 3)
        << " m: the model does not follow these tracks, so the coefficients may be biased"
        << (fo.loss == LossKind::kNone ? " (try --loss huber against outliers" : " (")
        << (fo.loss == LossKind::kNone ? ", " : "")
        << "--orientation fit for tilted launches, or check morphology and spin)\n";
  }
}

json CoefficientsOf(const CoefficientEstimate (&c)[3]) {
  CoefficientFile f;
  f.c_d = Entry(c[0]);
  f.c_m = Entry(c[1]);
  f.e = Entry(c[2]);
  return ToJson(f).at("coefficients");
}

// Summary over all rows, and per value of --group-by (null without it).
void Summaries(const DiscfitOptions& o, const std::vector<SeedRow>& rows, json* summary,
               json* groups) {
  std::vector<const SeedRow*> all;
  for (const SeedRow& r : rows) all.push_back(&r);
  *summary = PopulationJson(all);
  *groups = json(nullptr);
  if (o.group_by.empty()) return;
  std::map<std::string, std::vector<const SeedRow*>> by;
  for (const SeedRow& r : rows) by[r.group].push_back(&r);
  json values = json::object();
  for (const auto& [value, members] : by) values[value] = PopulationJson(members);
  *groups = {{"key", o.group_by}, {"values", values}};
}

// RunDiscfit's fits of tracks read into memory: the joint fit, or with o.per_track one fit per
// track (in parallel over o.threads, warnings for those that fail or do not converge) gathered
// into one FitResult whose top-level coefficients are the population means; each track's
// landing where its ground is known; the population summaries.
struct FitStage {
  FitResult r;                     // the joint fit, or the per-track fits gathered
  std::vector<FitResult> singles;  // per-track mode
  std::vector<SeedRow> rows;       // rows[i].fit points into r.tracks
  std::size_t n_converged = 0;     // tracks whose fit converged
  json summary, groups;
};

void RunFitStage(const DiscfitOptions& o, const FitOptions& fo, const std::vector<Track>& tracks,
                 const std::vector<std::vector<std::pair<std::string, std::string>>>& meta,
                 std::ostream& err, FitStage* st) {
  const std::vector<GroundInfo> ground = GroundHeights(o, meta);
  const std::size_t nt = tracks.size();
  FitResult& r = st->r;
  std::vector<FitResult>& singles = st->singles;
  std::vector<SeedRow>& rows = st->rows;
  rows.resize(nt);
  singles.resize(nt);
  for (std::size_t i = 0; i < nt; ++i) {
    rows[i].file = tracks[i].name;
    rows[i].ground = ground[i];
    if (!o.group_by.empty()) {
      rows[i].group = MetaValue(meta[i], o.group_by);
      if (rows[i].group.empty()) rows[i].group = "(none)";
    }
  }

  if (!o.per_track) {
    r = FitTracks(tracks, fo);
    st->n_converged = r.converged ? nt : 0;
    for (std::size_t i = 0; i < nt; ++i) {
      rows[i].fit = &r.tracks[i];
      rows[i].coef[0] = r.c_d;
      rows[i].coef[1] = r.c_m;
      rows[i].coef[2] = r.e;
      rows[i].converged = r.converged;
      if (ground[i].height_m) {
        rows[i].landing = LandTrack(fo, rows[i].coef, r.tracks[i], tracks[i], *ground[i].height_m);
      }
    }
  } else {
    // Every track on its own, one fit per thread (each fit single-threaded).
    FitOptions one = fo;
    one.num_threads = 1;
    const int hw = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
    ParallelFor(nt, o.threads > 0 ? o.threads : hw, [&](std::size_t i) {
      try {
        singles[i] = FitTracks({tracks[i]}, one);
        SeedRow& row = rows[i];
        row.coef[0] = singles[i].c_d;
        row.coef[1] = singles[i].c_m;
        row.coef[2] = singles[i].e;
        row.converged = singles[i].converged;
        if (ground[i].height_m) {
          row.landing =
              LandTrack(fo, row.coef, singles[i].tracks[0], tracks[i], *ground[i].height_m);
        }
      } catch (const std::exception& e) {
        rows[i].error = e.what();
      }
    });
    // Gather into one FitResult for the shared outputs (residuals, figures, JSON tracks).
    double cost = 0, time = 0;
    std::size_t m = 0, np = 0, n_ok = 0, n_conv = 0;
    double sum2 = 0;
    std::size_t npts = 0;
    r.converged = true;
    for (std::size_t i = 0; i < nt; ++i) {
      if (!rows[i].error.empty()) {
        TrackFit placeholder;
        placeholder.name = tracks[i].name;
        placeholder.dims = tracks[i].has_z ? 3 : 2;
        placeholder.n_points = tracks[i].t_s.size();
        r.tracks.push_back(placeholder);
        r.converged = false;
        err << "discfit: warning: " << tracks[i].name << ": fit failed: " << rows[i].error << "\n";
        continue;
      }
      const FitResult& f = singles[i];
      ++n_ok;
      n_conv += f.converged;
      if (!f.converged) {
        r.converged = false;
        err << "discfit: warning: " << tracks[i].name << ": the fit did not converge ("
            << f.termination << "); left out of the summary\n";
      }
      WarnMisfit(fo, f, tracks[i].name + ": ", err);
      r.tracks.push_back(f.tracks[0]);
      for (const std::string& n : f.notes) r.notes.push_back(n);
      cost += f.final_cost;
      time += f.solve_time_s;
      m += f.num_residuals;
      np += f.num_parameters;
      r.iterations += f.iterations;
      r.initial_cost += f.initial_cost;
      r.jacobian = f.jacobian;
      sum2 += f.rms_residual_m * f.rms_residual_m * f.tracks[0].n_points;
      npts += f.tracks[0].n_points;
    }
    for (std::size_t i = 0; i < nt; ++i) {
      if (rows[i].error.empty()) rows[i].fit = &r.tracks[i];
    }
    r.final_cost = cost;
    r.solve_time_s = time;
    r.num_residuals = m;
    r.num_parameters = np;
    r.residual_sigma_m = m > np ? std::sqrt(2 * cost / static_cast<double>(m - np)) : 0.0;
    r.rms_residual_m = npts ? std::sqrt(sum2 / npts) : 0.0;
    r.start = fo.start;
    r.termination = "per-track fits: " + std::to_string(n_conv) + " of " + std::to_string(nt) +
                    " converged, " + std::to_string(nt - n_ok) + " failed";
    r.notes.push_back(
        "per-track mode: the top-level coefficients are the population means "
        "(summary); each track's own fit is under tracks[i].coefficients");
    r.ballistic.note = "per-track mode: see tracks[i].ballistic";
    st->n_converged = n_conv;
  }

  {
    std::size_t weighted = 0;
    for (const Track& t : tracks) weighted += !t.sigma_m.empty();
    if (weighted > 0) {
      r.notes.push_back("points weighted by 1/sigma_m (the tracks' sigma_m column) in " +
                        std::to_string(weighted) + " of " + std::to_string(tracks.size()) +
                        " track(s); residuals scaled by the RMS sigma_m" +
                        std::string(o.per_track ? " of each track" : " of all tracks") +
                        ", so equal sigmas give the unweighted fit");
    }
  }
  Summaries(o, rows, &st->summary, &st->groups);
  if (o.per_track) {
    // The top-level coefficients: population means over the identifiable, reliable per-track
    // values.
    CoefficientEstimate* top[3] = {&r.c_d, &r.c_m, &r.e};
    const char* names[3] = {"C_D", "C_M", "e"};
    const char* keys3[3] = {keys::kCD, keys::kCM, keys::kE};
    const bool asked[3] = {fo.fit_c_d, fo.fit_c_m, fo.fit_e};
    const double given[3] = {fo.start.c_d, fo.start.c_m, fo.start.e};
    for (int c = 0; c < 3; ++c) {
      const json& s = st->summary.at(keys3[c]);
      const int n = s.at("n").get<int>();
      CoefficientEstimate& e = *top[c];
      e.name = names[c];
      e.fitted = asked[c];
      e.identifiable = !asked[c] || n > 0;
      e.value = asked[c] && n > 0 ? s.at("mean").get<double>() : given[c];
      e.std_error = -1;
      e.note = !asked[c] ? "fixed at the given value"
               : n > 0   ? "per-track mode: mean over the " + std::to_string(n) +
                             " tracks where it is identifiable and reliable (spread: summary)"
                       : "per-track mode: identifiable in no track; the given value";
    }
  }
}

// The JSON members RunDiscfit adds to the coefficient file's tracks[i] (landing, group, a
// per-track fit's own coefficients) and to its top level (mode, summaries).
void StageJson(const DiscfitOptions& o, const FitStage& st, std::vector<json>* track_extra_out,
               json* top_extra_out) {
  const std::size_t nt = st.rows.size();
  const auto& rows = st.rows;
  const auto& singles = st.singles;
  std::vector<json>& track_extra = *track_extra_out;
  track_extra.assign(nt, json());
  for (std::size_t i = 0; i < nt; ++i) {
    json& x = track_extra[i];
    x["landing"] = LandingJson(rows[i]);
    if (!o.group_by.empty()) x["group"] = rows[i].group;
    if (o.per_track) {
      if (!rows[i].error.empty()) {
        x["error"] = rows[i].error;
        x["converged"] = false;
      } else {
        x["coefficients"] = CoefficientsOf(rows[i].coef);
        x["converged"] = rows[i].converged;
        x["fit"] = {{"termination", singles[i].termination},
                    {"iterations", singles[i].iterations},
                    {"residual_sigma_m", singles[i].residual_sigma_m},
                    {"covariance",
                     {{"parameters", singles[i].cov_names},
                      {"matrix", MatrixJson(singles[i].covariance)}}}};
      }
    }
  }
  json& top_extra = *top_extra_out;
  top_extra = {{"mode", o.per_track ? "per-track" : "joint"}};
  if (o.per_track) {
    top_extra["summary"] = st.summary;
    if (!st.groups.is_null()) top_extra["summary_by_group"] = st.groups;
  }
}

}  // namespace

int RunDiscfit(const DiscfitOptions& options, std::ostream& out, std::ostream& err) {
  // disctrack's summary.csv sits beside the track files it sums up, so `discfit tracks/*.csv`
  // picks it up: skipped, saying so.
  DiscfitOptions o = options;
  o.tracks.clear();
  for (const std::string& path : options.tracks) {
    if (IsSummaryTable(path)) {
      err << "discfit: warning: " << path
          << " is disctrack's summary table, not a track: skipped\n";
    } else {
      o.tracks.push_back(path);
    }
  }
  if (o.tracks.empty()) throw InvalidArgument("no track files given");
  if (o.output.empty()) throw InvalidArgument("--out: a coefficient JSON path is required");
  if (!o.group_by.empty() && !o.per_track) {
    throw InvalidArgument("--group-by needs --per-track (a joint fit has one set of coefficients)");
  }

  DiscfitSetup setup = BuildDiscfitSetup(o);
  std::vector<std::string> morph_notes;
  std::vector<std::vector<std::pair<std::string, std::string>>> meta;
  const std::vector<Track> tracks = ReadTracks(o, setup.fit, &morph_notes, &meta);
  ResolveMorphology(tracks, o, &setup);
  const FitOptions& fo = setup.fit;
  const std::vector<std::string> res_paths = ResidualPaths(o, tracks.size());
  for (const Track& t : tracks) {  // said before the fit, which may take long
    if (t.t_s.size() > kLargeTrackPoints) {
      err << "discfit: warning: " << t.name << ": " << t.t_s.size() << " points (more than "
          << kLargeTrackPoints << "): the fit's time and memory grow with the points; --thin N "
          << "keeps every Nth point\n";
    }
  }
  FitStage st;
  RunFitStage(o, fo, tracks, meta, err, &st);
  if (o.per_track && st.n_converged == 0 && !o.keep_unconverged) {
    for (const std::string& n : morph_notes) err << "discfit: warning: " << n << "\n";
    err << "discfit: *** NO TRACK'S FIT CONVERGED ***; nothing written (--keep-unconverged "
           "keeps the result)\n";
    return 1;
  }
  const FitResult& r = st.r;
  const std::vector<SeedRow>& rows = st.rows;
  for (const std::string& n : morph_notes) err << "discfit: warning: " << n << "\n";
  if (!o.quiet) {
    if (o.per_track) {
      PrintPerTrack(o, fo, setup.morph_source, rows, st.summary, st.groups, out);
    } else {
      PrintSummary(o, fo, setup.morph_source, tracks, r, out);
    }
    PrintLandings(rows, out);
  }
  if (!o.per_track) {
    WarnMisfit(fo, r, "", err);
    if (!r.converged) {
      err << "discfit: *** THE FIT DID NOT CONVERGE *** (" << r.termination << ")\n";
      if (!o.keep_unconverged) {
        err << "discfit: nothing written; rerun with --keep-unconverged to keep the result, or "
               "raise --max-iterations\n";
        return 1;
      }
      err << "discfit: --keep-unconverged: writing the unconverged result (converged: false)\n";
    }
  }

  std::vector<json> track_extra;
  json top_extra;
  StageJson(o, st, &track_extra, &top_extra);
  if (!o.table_csv.empty()) {
    WriteSeedTable(o, rows);
    if (!o.quiet) out << "wrote " << o.table_csv << " (one row per track)\n";
  }
  WriteOutputs(o, fo, setup.morph_source, res_paths, r, track_extra, top_extra, out, err);
  if (!o.plot_prefix.empty()) {
    for (const std::string& f : PlotDispersal(rows, o.plot_prefix, o.plot)) {
      if (!o.quiet) out << "figure " << f << "\n";
    }
  }
  return 0;  // converged, or unconverged and kept on request
}

nlohmann::json DiscfitFitJson(
    const DiscfitOptions& o, const DiscfitSetup& setup, const std::vector<Track>& tracks,
    const std::vector<std::vector<std::pair<std::string, std::string>>>& metadata,
    std::ostream& err, bool* accepted) {
  FitStage st;
  RunFitStage(o, setup.fit, tracks, metadata, err, &st);
  *accepted = o.keep_unconverged || (o.per_track ? st.n_converged > 0 : st.r.converged);
  if (!o.per_track) WarnMisfit(setup.fit, st.r, "", err);
  std::vector<json> track_extra;
  json top_extra;
  StageJson(o, st, &track_extra, &top_extra);
  return ToJson(CoefficientsOf(o, setup.fit, setup.morph_source, {}, st.r, track_extra, top_extra));
}

}  // namespace disc
