// The discflight Python module (issue 11): the pipeline's library functions behind the CLIs,
// called the way the CLIs call them, so that the numbers are the CLIs' numbers. Keyword names are
// the CLIs' long option names with underscores (apps/cli/vocabulary.h). Computation runs without
// the GIL; Ctrl-C stops a sweep or a fit (PyErr_CheckSignals from their progress hooks).
// InvalidArgument and InputError become ValueError, every other failure RuntimeError.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "apps/cli/option_message.h"
#include "apps/cli/vocabulary.h"
#include "apps/common/coefficients_json.h"
#include "apps/common/track_csv.h"
#include "apps/discfit.h"
#include "apps/discsim.h"
#include "apps/disctrack.h"
#include "core/error.h"
#include "core/format.h"
#include "core/version.h"
#include "fitting/fit.h"
#include "model/simulate.h"

namespace py = pybind11;
using nlohmann::json;

namespace {

// ---- conversions ----------------------------------------------------------------------------

py::array_t<double> ToArray(const std::vector<double>& v) {
  py::array_t<double> a(static_cast<py::ssize_t>(v.size()));
  std::copy(v.begin(), v.end(), a.mutable_data());
  return a;
}

py::object FromJson(const json& j) {
  switch (j.type()) {
    case json::value_t::null:
      return py::none();
    case json::value_t::boolean:
      return py::bool_(j.get<bool>());
    case json::value_t::number_integer:
      return py::int_(j.get<long long>());
    case json::value_t::number_unsigned:
      return py::int_(j.get<unsigned long long>());
    case json::value_t::number_float: {
      // nlohmann writes a non-finite number as null: the dict says what the file says.
      const double v = j.get<double>();
      if (!std::isfinite(v)) return py::none();
      return py::float_(v);
    }
    case json::value_t::string:
      return py::str(j.get<std::string>());
    case json::value_t::array: {
      py::list l;
      for (const json& e : j) l.append(FromJson(e));
      return std::move(l);
    }
    case json::value_t::object: {
      py::dict d;
      for (auto it = j.begin(); it != j.end(); ++it) d[py::str(it.key())] = FromJson(it.value());
      return std::move(d);
    }
    default:
      return py::none();
  }
}

json ToJson(const py::handle& o) {
  if (o.is_none()) return nullptr;
  if (py::isinstance<py::bool_>(o)) return o.cast<bool>();
  if (py::isinstance<py::int_>(o)) return o.cast<long long>();
  if (py::isinstance<py::float_>(o)) return o.cast<double>();
  if (py::isinstance<py::str>(o)) return o.cast<std::string>();
  if (py::isinstance<py::dict>(o)) {
    json j = json::object();
    for (auto kv : o.cast<py::dict>()) j[py::str(kv.first).cast<std::string>()] = ToJson(kv.second);
    return j;
  }
  if (py::isinstance<py::sequence>(o) || py::isinstance<py::array>(o)) {
    json j = json::array();
    for (auto e : o) j.push_back(ToJson(e));
    return j;
  }
  if (py::hasattr(o, "item")) return ToJson(o.attr("item")());  // NumPy scalars
  throw disc::InvalidArgument("cannot convert a " +
                              py::str(o.get_type().attr("__name__")).cast<std::string>() +
                              " to JSON");
}

// A column of a dict, DataFrame or anything indexable by name, as doubles.
std::vector<double> Column(const py::handle& table, const char* name) {
  py::array_t<double, py::array::forcecast> a =
      py::array_t<double, py::array::forcecast>::ensure(table[py::str(name)]);
  if (!a) throw disc::InvalidArgument(std::string("column ") + name + ": not numeric");
  if (a.ndim() != 1) throw disc::InvalidArgument(std::string("column ") + name + ": not 1-D");
  return std::vector<double>(a.data(), a.data() + a.size());
}

bool HasColumn(const py::handle& table, const char* name) {
  return py::bool_(table.attr("__contains__")(py::str(name)));
}

py::dict TableDict(const disc::TrackTable& t) {
  py::dict d;
  for (std::size_t c = 0; c < t.columns.size(); ++c) {
    py::array_t<double> a(static_cast<py::ssize_t>(t.rows.size()));
    double* p = a.mutable_data();
    for (std::size_t r = 0; r < t.rows.size(); ++r) p[r] = t.rows[r][c];
    d[py::str(t.columns[c])] = a;
  }
  return d;
}

py::dict MetaDict(const disc::TrackTable& t) {
  py::dict m;
  for (const auto& [k, v] : t.metadata) m[py::str(k)] = py::str(v);
  return m;
}

// A grid argument of sweep: None (the setup's value), a "a:b:c" / "a,b,c" string, a number or
// a sequence of numbers (each written by FormatDouble, which round-trips).
std::string GridSpec(const py::object& o) {
  if (o.is_none()) return "";
  if (py::isinstance<py::str>(o)) return o.cast<std::string>();
  if (py::isinstance<py::float_>(o) || py::isinstance<py::int_>(o)) {
    return disc::FormatDouble(o.cast<double>());
  }
  std::vector<double> v;
  for (auto e : o) v.push_back(e.cast<double>());
  if (v.empty()) throw disc::InvalidArgument("a grid needs at least one value");
  return disc::FormatList(v, ",");
}

// Python exceptions raised inside a hook (Ctrl-C) travel back as this, past the C++ code.
struct PythonInterrupt {
  std::atomic<bool> raised{false};
  // Called with the GIL released; true to keep going.
  bool Check() {
    if (raised) return false;  // fitting threads of a per-track fit keep asking
    py::gil_scoped_acquire gil;
    if (PyErr_CheckSignals() != 0) {
      raised = true;
      return false;
    }
    return true;
  }
  void RethrowIfRaised() {
    if (raised) throw py::error_already_set();
  }
};

void ProgressLine(const std::string& what, long done, long total, double elapsed_s) {
  py::gil_scoped_acquire gil;
  std::ostringstream os;
  const double frac = total > 0 ? static_cast<double>(done) / total : 1;
  const int w = 30, filled = static_cast<int>(frac * w);
  os << "\r" << what << " [" << std::string(filled, '#') << std::string(w - filled, '.') << "] "
     << done << "/" << total << "  elapsed " << disc::FormatDuration(elapsed_s);
  py::module_::import("sys").attr("stderr").attr("write")(os.str());
  py::module_::import("sys").attr("stderr").attr("flush")();
}

// ---- shared setup of fly and sweep (discsim's AddSetupOptions) ------------------------------

struct Quantities {
  std::optional<double> phi_deg, beta_deg, alpha_deg, azimuth_deg, speed, height, spin_hz, mass,
      radius, thickness, cd, cm, e, rho, g;
};

void FillSetup(disc::SimSetup* s, const std::string& preset, const std::string& model,
               const py::object& coefficients, const Quantities& q,
               const std::optional<std::vector<double>>& normal, const std::string& integrator,
               double rtol, double atol, double t_max, long max_steps) {
  s->preset = preset;
  s->model = model;
  if (!coefficients.is_none()) {
    if (py::isinstance<py::str>(coefficients) ||
        py::isinstance(coefficients, py::module_::import("os").attr("PathLike")))
      s->coefficients_file = py::str(coefficients).cast<std::string>();
    else if (py::isinstance<py::dict>(coefficients))
      s->coefficients_json = ToJson(coefficients);
    else
      throw disc::InvalidArgument(
          "coefficients: expected a coefficient JSON path or the dict fit "
          "returns");
  }
  const std::pair<const char*, const std::optional<double>*> given[] = {
      {"phi-deg", &q.phi_deg},
      {"beta-deg", &q.beta_deg},
      {"alpha-deg", &q.alpha_deg},
      {"azimuth-deg", &q.azimuth_deg},
      {"speed", &q.speed},
      {"height", &q.height},
      {"spin-hz", &q.spin_hz},
      {"mass", &q.mass},
      {"radius", &q.radius},
      {"thickness", &q.thickness},
      {"cd", &q.cd},
      {"cm", &q.cm},
      {"e", &q.e},
      {"rho", &q.rho},
      {"g", &q.g}};
  for (const auto& [name, v] : given) {
    if (v->has_value()) s->overrides[name] = **v;
  }
  if (normal) s->normal = *normal;
  s->integrator = integrator;
  s->rtol = rtol;
  s->atol = atol;
  s->t_max_s = t_max;
  s->max_steps = max_steps;
}

// ---- fly ------------------------------------------------------------------------------------

// Each "TOOL: warning: MESSAGE" line of a tool's warning stream as a Python warning (MESSAGE).
void WarnLines(const std::string& text) {
  if (text.empty()) return;
  const py::object warn = py::module_::import("warnings").attr("warn");
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    const auto w = line.find(": warning: ");
    warn(w == std::string::npos ? line : line.substr(w + 11));
  }
}

py::dict Fly(const std::string& preset, const std::string& model, const py::object& coefficients,
             const py::object& track, const Quantities& q,
             const std::optional<std::vector<double>>& normal, const std::string& integrator,
             double rtol, double atol, double t_max, long max_steps, double dt,
             const std::optional<std::vector<double>>& times, bool trajectory) {
  disc::FlyOptions o;
  FillSetup(&o.setup, preset, model, coefficients, q, normal, integrator, rtol, atol, t_max,
            max_steps);
  o.dt_s = dt;
  if (times) o.times_s = *times;
  if (!track.is_none()) {
    // A number from 1 or a track's file name, as `discsim fly --track K`.
    if (py::isinstance<py::bool_>(track) ||
        !(py::isinstance<py::int_>(track) || py::isinstance<py::str>(track))) {
      throw disc::InvalidArgument("track: expected a track number from 1 or a track file name");
    }
    o.track = py::str(track).cast<std::string>();
  }
  disc::FlyPlan plan;
  disc::FlightResult r;
  std::ostringstream warnings;
  {
    py::gil_scoped_release nogil;
    // RunFly's checks and calls, without its printing.
    plan = disc::PlanFly(o, warnings);
    if (trajectory && o.times_s.empty() && !(o.dt_s > 0 && std::isfinite(o.dt_s))) {
      throw disc::InvalidArgument("--dt = " + std::to_string(o.dt_s) + ": must be > 0");
    }
    r = disc::FlyPlanned(plan, trajectory);
  }
  WarnLines(warnings.str());
  if (!r.landed && r.status.rfind("no landing", 0) != 0) {
    throw disc::Error("integration failed: " + r.status);  // discsim fly: exit 1
  }
  py::dict d;
  d["landed"] = r.landed;
  d["status"] = r.status;
  d["flight_time_s"] = r.flight_time_s;
  d["range_m"] = r.range_m;
  d["downrange_m"] = r.downrange_m;
  d["lateral_m"] = r.lateral_m;
  d["apex_height_m"] = r.apex_height_m;
  d["apex_time_s"] = r.apex_time_s;
  d["landing_velocity_m_s"] =
      py::make_tuple(r.landing_velocity.x(), r.landing_velocity.y(), r.landing_velocity.z());
  d["landing_alpha_deg"] = r.landing_alpha_rad / disc::kDegToRad;
  d["landing_phi_deg"] = r.landing_phi_rad / disc::kDegToRad;
  d["steps"] = r.steps;
  d["rhs_evals"] = r.rhs_evals;
  if (!plan.coef_note.empty()) d["coefficients_source"] = plan.coef_note;
  if (plan.replay.active) d["track"] = FromJson(disc::ReplayJson(plan, r));
  d["parameters"] = FromJson(disc::SetupJson(o.setup, plan.spec, plan.io));
  d["version"] = disc::Version();
  if (trajectory) d["trajectory"] = TableDict(disc::TrajectoryTable(r));
  return d;
}

// ---- sweep ----------------------------------------------------------------------------------

py::dict Sweep(const py::object& phi_deg, const py::object& beta_deg, const py::object& spin_hz,
               const py::object& height, const py::object& speed, const std::string& preset,
               const std::string& model, const py::object& coefficients, const Quantities& q,
               const std::string& integrator, double rtol, double atol, double t_max,
               long max_steps, int threads, const std::string& shard, bool per_flight,
               bool progress) {
  disc::SweepOptions o;
  FillSetup(&o.setup, preset, model, coefficients, q, std::nullopt, integrator, rtol, atol, t_max,
            max_steps);
  o.phi_deg = GridSpec(phi_deg);
  o.beta_deg = GridSpec(beta_deg);
  o.spin_hz = GridSpec(spin_hz);
  o.height_m = GridSpec(height);
  o.speed_m_s = GridSpec(speed);
  o.threads = threads;
  o.shard = shard;
  o.per_flight = per_flight;
  PythonInterrupt interrupt;
  disc::SweepTable t;
  {
    py::gil_scoped_release nogil;
    const auto start = std::chrono::steady_clock::now();
    auto last = start - std::chrono::seconds(1);
    t = disc::ComputeSweep(o, [&](long done, long total) {
      if (progress) {
        const auto now = std::chrono::steady_clock::now();
        if (now - last > std::chrono::milliseconds(250) || done == total) {
          last = now;
          ProgressLine("sweep", done, total, std::chrono::duration<double>(now - start).count());
        }
      }
      return interrupt.Check();
    });
    if (progress) {
      py::gil_scoped_acquire gil;
      py::module_::import("sys").attr("stderr").attr("write")("\n");
    }
  }
  interrupt.RethrowIfRaised();
  py::dict d;
  for (std::size_t c = 0; c < t.columns.size(); ++c) {
    const bool integer =
        t.columns[c] == "index" || t.columns[c] == "landed" || t.columns[c] == "status";
    if (integer) {
      py::array_t<long long> a(static_cast<py::ssize_t>(t.rows.size()));
      for (std::size_t r = 0; r < t.rows.size(); ++r) {
        a.mutable_data()[r] = static_cast<long long>(t.rows[r][c]);
      }
      d[py::str(t.columns[c])] = a;
    } else {
      std::vector<double> v(t.rows.size());
      for (std::size_t r = 0; r < t.rows.size(); ++r) v[r] = t.rows[r][c];
      d[py::str(t.columns[c])] = ToArray(v);
    }
  }
  return d;
}

// ---- fit ------------------------------------------------------------------------------------

struct FitArgs {
  std::string preset = "ruellia", model = "vector";
  std::optional<double> mass, radius, thickness, spin_hz, rho, cd, cm, e, phi_deg;
  std::string fit = "C_D,C_M,e";
  bool ballistic_start = true;
  std::string orientation = "auto", spin_sense = "both";
  double alpha_deg = 0;
  bool fit_spin = false;
  std::string loss = "auto";
  double loss_scale = 1e-3, rtol = 1e-8;
  int max_iterations = 200, threads = 0;
  std::size_t min_points = 10;
  double max_relative_stderr = 0.5;
  bool allow_mixed_fps = false, keep_unconverged = false;
  std::string columns, units, dims = "auto";
  bool progress = false;
  bool per_track = false;
  std::optional<double> ground_height;
  std::string group_by;
};

// One track given in memory: a dict or DataFrame with t_s, x_m, y_m[, z_m] in SI units,
// optionally with metadata (a read_track tuple, or DataFrame.attrs) for spin_hz. The checks
// and messages of ReadTrackForFit (which reads files only); `columns` and `units` map file
// columns and are refused here.
disc::Track TrackFromTable(const py::handle& table, const py::dict& meta, const std::string& name,
                           const disc::DiscfitOptions& o, const disc::DiscParams& disc_used) {
  const std::string t_name = "t_s", x_name = "x_m", y_name = "y_m", z_name = "z_m";
  if (!o.columns.empty() || !o.units.empty()) {
    throw disc::InvalidArgument("columns/units apply to track files; rename the columns of " +
                                name + " to t_s, x_m, y_m[, z_m] in SI units instead");
  }
  for (const std::string& c : {t_name, x_name, y_name}) {
    if (!HasColumn(table, c.c_str())) throw disc::InputError(name, 0, "missing column " + c);
  }
  disc::Track t;
  t.name = name;
  const std::vector<double> ts = Column(table, "t_s"), xs = Column(table, "x_m"),
                            ys = Column(table, "y_m");
  bool has_z = false;
  if (o.dims == "3") {
    if (!HasColumn(table, "z_m")) throw disc::InputError(name, 0, "--dims 3: missing column z_m");
    has_z = true;
  } else if (o.dims == "auto") {
    has_z = HasColumn(table, "z_m");
  } else if (o.dims != "2") {
    throw disc::InvalidArgument("--dims '" + o.dims + "': expected auto, 2 or 3");
  }
  const std::vector<double> zs = has_z ? Column(table, "z_m") : std::vector<double>();
  if (xs.size() != ts.size() || ys.size() != ts.size() || (has_z && zs.size() != ts.size())) {
    throw disc::InputError(name, 0, "columns of different lengths");
  }
  t.has_z = has_z;
  // disctrack's per-point sigma_m (weights) and quality flags, as in a track file
  // (disc::FlaggedPoints: edge points left out, merged ones unless sigma_m is given).
  const bool has_sigma = HasColumn(table, "sigma_m"), has_quality = HasColumn(table, "quality");
  const std::vector<double> ss = has_sigma ? Column(table, "sigma_m") : std::vector<double>();
  const std::vector<double> qs = has_quality ? Column(table, "quality") : std::vector<double>();
  if ((has_sigma && ss.size() != ts.size()) || (has_quality && qs.size() != ts.size())) {
    throw disc::InputError(name, 0, "columns of different lengths");
  }
  disc::FlaggedPoints flagged;
  for (std::size_t i = 0; i < ts.size(); ++i) {
    if (has_quality && !flagged.Keep(qs[i], has_sigma)) continue;
    for (double v : {ts[i], xs[i], ys[i], has_z ? zs[i] : 0.0}) {
      if (!std::isfinite(v)) {
        throw disc::InputError(name, 0, "row " + std::to_string(i + 1) + ": not a finite number");
      }
    }
    if (!t.t_s.empty() && !(ts[i] > t.t_s.back())) {
      throw disc::InputError(name, 0,
                             "row " + std::to_string(i + 1) + ": column t_s: time " +
                                 disc::FormatSig(ts[i], 10) +
                                 " is not after the previous row's: time must be strictly "
                                 "increasing");
    }
    t.t_s.push_back(ts[i]);
    t.r_m.emplace_back(xs[i], ys[i], has_z ? zs[i] : 0.0);
    if (has_sigma) {
      if (!(ss[i] > 0)) {
        throw disc::InputError(name, 0,
                               "row " + std::to_string(i + 1) +
                                   ": column sigma_m: " + disc::FormatSig(ss[i]) +
                                   ": must be > 0 (a standard deviation; drop the column to fit "
                                   "unweighted)");
      }
      t.sigma_m.push_back(ss[i]);
    }
  }
  t.input_note = flagged.Note();
  if (t.t_s.size() < o.min_points) {
    throw disc::InputError(name, 0,
                           std::to_string(t.t_s.size()) + " samples: need at least " +
                               std::to_string(o.min_points) + " (--min-points)");
  }
  t.spin_hz = o.spin_hz ? *o.spin_hz : disc_used.spin_hz;
  if (meta.contains("spin_hz")) {
    double v = 0;
    const std::string s = py::str(meta["spin_hz"]).cast<std::string>();
    if (!disc::ParseFiniteDouble(s, &v) || !(v > 0)) {
      throw disc::InputError(name, 0, "metadata spin_hz: expected a number > 0, got \"" + s + "\"");
    }
    t.spin_hz = v;
    t.spin_source = "metadata spin_hz";
  }
  return t;
}

py::dict Fit(const py::object& tracks_arg, const FitArgs& a) {
  disc::DiscfitOptions o;
  o.preset = a.preset;
  o.model = a.model;
  o.mass_kg = a.mass;
  o.radius_m = a.radius;
  o.thickness_m = a.thickness;
  o.spin_hz = a.spin_hz;
  o.rho_kg_m3 = a.rho;
  o.c_d = a.cd;
  o.c_m = a.cm;
  o.e = a.e;
  o.fit = a.fit;
  o.ballistic_start = a.ballistic_start;
  o.orientation = a.orientation;
  o.spin_sense = a.spin_sense;
  o.alpha0_deg = a.alpha_deg;
  o.phi0_given = a.phi_deg.has_value();
  if (a.phi_deg) o.phi0_deg = *a.phi_deg;
  o.fit_spin = a.fit_spin;
  o.loss = a.loss;
  o.loss_scale_m = a.loss_scale;
  o.rtol = a.rtol;
  o.max_iterations = a.max_iterations;
  if (a.threads < 0) throw disc::InvalidArgument("--threads must be >= 0");
  o.threads = disc::cli::ResolveThreads(a.threads);
  o.min_points = a.min_points;
  o.max_relative_stderr = a.max_relative_stderr;
  o.allow_mixed_fps = a.allow_mixed_fps;
  o.keep_unconverged = a.keep_unconverged;
  o.columns = a.columns;
  o.units = a.units;
  o.dims = a.dims;
  o.per_track = a.per_track;
  o.ground_height_m = a.ground_height;
  o.group_by = a.group_by;
  o.command_line = "discflight.fit (Python)";
  if (!o.group_by.empty() && !o.per_track) {
    throw disc::InvalidArgument(
        "--group-by needs --per-track (a joint fit has one set of coefficients)");
  }

  // One track or a list of them.
  std::vector<py::object> items;
  // A (data, metadata) pair from read_track is one track; any other tuple is a list of tracks.
  const bool pair = py::isinstance<py::tuple>(tracks_arg) && py::len(tracks_arg) == 2 &&
                    py::isinstance<py::dict>(tracks_arg.cast<py::tuple>()[1]);
  const bool single = py::isinstance<py::str>(tracks_arg) || py::isinstance<py::dict>(tracks_arg) ||
                      pair || py::hasattr(tracks_arg, "columns") ||
                      py::isinstance(tracks_arg, py::module_::import("os").attr("PathLike"));
  if (single) {
    items.push_back(tracks_arg);
  } else {
    for (auto t : tracks_arg) items.push_back(py::reinterpret_borrow<py::object>(t));
  }
  if (items.empty()) throw disc::InvalidArgument("no track files given");

  const disc::DiscfitSetup setup = disc::BuildDiscfitSetup(o);
  std::vector<disc::Track> tracks;
  std::vector<std::vector<std::pair<std::string, std::string>>> metadata;
  std::vector<std::string> morph_notes;
  const py::object path_like = py::module_::import("os").attr("PathLike");
  for (std::size_t i = 0; i < items.size(); ++i) {
    const py::object& it = items[i];
    metadata.emplace_back();
    if (py::isinstance<py::str>(it) || py::isinstance(it, path_like)) {
      const std::string path = py::str(it).cast<std::string>();
      o.tracks.push_back(path);
      disc::Track t = disc::ReadTrackForFit(path, o, setup.fit.disc.spin_hz, setup.fit.disc,
                                            &morph_notes, &metadata.back());
      tracks.push_back(std::move(t));
    } else {
      const std::string name = "tracks[" + std::to_string(i) + "]";
      o.tracks.push_back(name);
      py::object table = it;
      py::dict meta;
      if (py::isinstance<py::tuple>(it)) {
        const py::tuple tu = it.cast<py::tuple>();
        if (tu.size() != 2) throw disc::InvalidArgument(name + ": expected (data, metadata)");
        table = tu[0];
        meta = py::dict(tu[1]);
      } else if (py::hasattr(it, "attrs")) {
        meta = py::dict(it.attr("attrs"));  // pandas DataFrame.attrs
      }
      for (const auto& kv : meta) {  // launch_height_m, the group_by key, as a file's metadata
        metadata.back().emplace_back(py::str(kv.first).cast<std::string>(),
                                     py::str(kv.second).cast<std::string>());
      }
      tracks.push_back(TrackFromTable(table, meta, name, o, setup.fit.disc));
      disc::ApplyMetadataMorphology(metadata.back(), name, o, setup.fit.disc, &tracks.back(),
                                    &morph_notes);
    }
    disc::Track& t = tracks.back();
    if (t.spin_source.empty()) {
      t.spin_source = o.spin_hz ? "option --spin-hz" : "preset " + o.preset;
    }
  }
  disc::CheckTrackFrameRates(tracks, o);

  PythonInterrupt interrupt;
  disc::DiscfitSetup run = setup;
  disc::ResolveMorphology(tracks, o, &run);
  const auto start = std::chrono::steady_clock::now();
  std::atomic<long> iterations{0};  // per_track: asked from several fitting threads
  run.fit.keep_going = [&]() {
    const long n = ++iterations;
    if (a.progress) {
      ProgressLine("fit: iteration", n, n,
                   std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
    }
    return interrupt.Check();
  };
  json result;
  bool accepted = false;
  std::ostringstream warnings;
  {
    py::gil_scoped_release nogil;
    try {
      result = disc::DiscfitFitJson(o, run, tracks, metadata, warnings, &accepted);
    } catch (const disc::FitError&) {
      if (!interrupt.raised) throw;
    }
  }
  interrupt.RethrowIfRaised();
  if (a.progress) py::module_::import("sys").attr("stderr").attr("write")("\n");
  const py::object warn = py::module_::import("warnings").attr("warn");
  for (const std::string& n : morph_notes) warn(n);
  WarnLines(warnings.str());
  if (!accepted) {
    const std::string why = result.at("fit").at("termination").get<std::string>();
    throw disc::Error(
        std::string(o.per_track ? "no track's fit converged" : "the fit did not converge") + " (" +
        why + "); pass keep_unconverged=True to keep the result, or raise max_iterations");
  }
  return FromJson(result).cast<py::dict>();
}

// ---- track ----------------------------------------------------------------------------------

py::dict Track(const std::string& video, const disc::DisctrackOptions& base,
               const std::optional<std::string>& out) {
  disc::DisctrackOptions o = base;
  o.input = video;
  o.command_line = "discflight.track (Python)";
  // Without out=, the track files go to a private temporary folder that is removed afterwards:
  // RunDisctrack is the one place that turns TrackVideo's result into tracks and the summary.
  namespace fs = std::filesystem;
  fs::path tmp;
  if (out) {
    o.out_dir = *out;
  } else {
    std::random_device rd;
    tmp = fs::temp_directory_path() /
          ("discflight_track_" + std::to_string(rd()) + "_" + std::to_string(rd()));
    o.out_dir = tmp.string();
    o.qa = false;
  }
  struct Cleanup {
    fs::path p;
    ~Cleanup() {
      std::error_code ec;
      if (!p.empty()) fs::remove_all(p, ec);
    }
  } cleanup{tmp};
  disc::DisctrackResult res;
  std::vector<disc::TrackTable> tables;
  std::string warnings;
  {
    py::gil_scoped_release nogil;
    std::ostringstream out_text, err_text;
    res = disc::RunDisctrack(o, out_text, err_text);
    warnings = err_text.str();
    for (const std::string& f : res.files) {
      // The track files; summary.csv (the table across seeds) is not a track.
      const bool is_csv = f.size() > 4 && f.substr(f.size() - 4) == ".csv";
      if (is_csv && fs::path(f).filename() != "summary.csv")
        tables.push_back(disc::ReadTrackCsv(f));
    }
  }
  const py::object warn = py::module_::import("warnings").attr("warn");
  std::istringstream ws(warnings);
  for (std::string line; std::getline(ws, line);) {
    if (!line.empty()) warn(line);
  }
  json summary = json::parse(res.summary_json);
  if (!out) {
    summary.erase("out_dir");
    summary.erase("summary_csv");  // it named a temporary folder
    for (json& t : summary["tracks"]) t.erase("file");
  }
  py::list tracks;
  for (const disc::TrackTable& t : tables) tracks.append(TableDict(t));
  py::dict d;
  d["tracks"] = tracks;
  d["metadata"] = [&] {
    py::list l;
    for (const disc::TrackTable& t : tables) l.append(MetaDict(t));
    return l;
  }();
  d["summary"] = FromJson(summary);
  return d;
}

// ---- track CSV ------------------------------------------------------------------------------

py::tuple ReadTrack(const std::string& path) {
  disc::TrackTable t;
  {
    py::gil_scoped_release nogil;
    t = disc::ReadTrackCsv(path);
  }
  return py::make_tuple(TableDict(t), MetaDict(t));
}

void WriteTrack(const std::string& path, const py::object& data, const py::object& metadata) {
  disc::TrackTable t;
  if (!metadata.is_none()) {
    for (auto kv : metadata.cast<py::dict>()) {
      t.metadata.emplace_back(py::str(kv.first).cast<std::string>(),
                              py::str(kv.second).cast<std::string>());
    }
  }
  std::vector<std::vector<double>> cols;
  for (auto name : data.attr("keys")()) {
    const std::string n = py::str(name).cast<std::string>();
    t.columns.push_back(n);
    cols.push_back(Column(data, n.c_str()));
    if (cols.back().size() != cols.front().size()) {
      throw disc::InvalidArgument(path + ": column " + n + " has " +
                                  std::to_string(cols.back().size()) + " values, column " +
                                  t.columns.front() + " " + std::to_string(cols.front().size()));
    }
  }
  if (t.columns.empty()) throw disc::InvalidArgument(path + ": no columns to write");
  for (std::size_t r = 0; r < cols.front().size(); ++r) {
    std::vector<double> row;
    for (const auto& c : cols) {
      if (!std::isfinite(c[r])) {
        throw disc::InvalidArgument(path + ": row " + std::to_string(r + 1) +
                                    ": not a finite number");
      }
      row.push_back(c[r]);
    }
    t.rows.push_back(std::move(row));
  }
  py::gil_scoped_release nogil;
  disc::WriteTrackCsv(path, t);
}

// A library rule message about a field that a keyword argument sets, restated for the keyword
// as the CLIs restate it for the option: "DiscParams.mass_kg = -1: must be ..." -> "mass=-1:
// must be ..." (in the keyword's units; a message holds 10 digits, so 9 of them in degrees).
std::string AsKeywords(const std::string& what) {
  std::string field, rule, key;
  double value = 0;
  bool degrees = false;
  if (!disc::cli::SplitFieldMessage(what, &field, &value, &rule) ||
      !disc::cli::QuantityOfField(field, &key, &degrees)) {
    return what;
  }
  std::replace(key.begin(), key.end(), '-', '_');
  return disc::cli::OptionMessage(
      key + " =",
      degrees ? disc::FormatSig(value / disc::kDegToRad, 9) : disc::FormatSig(value, 10), rule,
      degrees);
}

}  // namespace

PYBIND11_MODULE(_discflight, m) {
  m.doc() = "discflight: spinning-disc flight simulation, tracking and coefficient fits";
  m.attr("__version__") = disc::Version();

  // InvalidArgument / InputError: bad input, the CLIs' usage errors and bad files -> ValueError.
  // Every other discflight error -> RuntimeError. (InputError derives from Error, not from
  // InvalidArgument, so both are tested here before Error.)
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const disc::InvalidArgument& e) {
      PyErr_SetString(PyExc_ValueError, AsKeywords(e.what()).c_str());
    } catch (const disc::InputError& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    } catch (const disc::Error& e) {
      PyErr_SetString(PyExc_RuntimeError, e.what());
    }
  });

  m.def(
      "fly",
      [](const std::string& preset, const std::string& model, const py::object& coefficients,
         const py::object& track, std::optional<double> phi_deg, std::optional<double> beta_deg,
         std::optional<double> alpha_deg, std::optional<double> azimuth_deg,
         std::optional<double> speed, std::optional<double> height, std::optional<double> spin_hz,
         std::optional<double> mass, std::optional<double> radius, std::optional<double> thickness,
         std::optional<double> cd, std::optional<double> cm, std::optional<double> e,
         std::optional<double> rho, std::optional<double> g,
         std::optional<std::vector<double>> normal, const std::string& integrator, double rtol,
         double atol, double t_max, long max_steps, double dt,
         std::optional<std::vector<double>> times, bool trajectory) {
        const Quantities q{phi_deg, beta_deg,  alpha_deg, azimuth_deg, speed, height, spin_hz, mass,
                           radius,  thickness, cd,        cm,          e,     rho,    g};
        return Fly(preset, model, coefficients, track, q, normal, integrator, rtol, atol, t_max,
                   max_steps, dt, times, trajectory);
      },
      py::kw_only(), py::arg("preset") = "ruellia", py::arg("model") = "vector",
      py::arg("coefficients") = py::none(), py::arg("track") = py::none(),
      py::arg("phi_deg") = py::none(), py::arg("beta_deg") = py::none(),
      py::arg("alpha_deg") = py::none(), py::arg("azimuth_deg") = py::none(),
      py::arg("speed") = py::none(), py::arg("height") = py::none(),
      py::arg("spin_hz") = py::none(), py::arg("mass") = py::none(), py::arg("radius") = py::none(),
      py::arg("thickness") = py::none(), py::arg("cd") = py::none(), py::arg("cm") = py::none(),
      py::arg("e") = py::none(), py::arg("rho") = py::none(), py::arg("g") = py::none(),
      py::arg("normal") = py::none(), py::arg("integrator") = "rk45", py::arg("rtol") = 1e-8,
      py::arg("atol") = 0.0, py::arg("t_max") = 10.0, py::arg("max_steps") = 200000,
      py::arg("dt") = 0.001, py::arg("times") = py::none(), py::arg("trajectory") = true,
      "One flight, as `discsim fly --json` (plus the trajectory as NumPy arrays keyed by the\n"
      "track CSV columns of `discsim fly --trajectory`; trajectory=False skips sampling).\n"
      "coefficients: a coefficient JSON path or the dict fit() returns; track=K (a number from\n"
      "1 or a track's file name) replays that track's fitted launch, as `discsim fly --track`.");

  m.def(
      "sweep",
      [](const py::object& phi_deg, const py::object& beta_deg, const py::object& spin_hz,
         const py::object& height, const py::object& speed, const std::string& preset,
         const std::string& model, const py::object& coefficients, std::optional<double> alpha_deg,
         std::optional<double> azimuth_deg, std::optional<double> mass,
         std::optional<double> radius, std::optional<double> thickness, std::optional<double> cd,
         std::optional<double> cm, std::optional<double> e, std::optional<double> rho,
         std::optional<double> g, const std::string& integrator, double rtol, double atol,
         double t_max, long max_steps, int threads, const std::string& shard, bool per_flight,
         bool progress) {
        const Quantities q{std::nullopt, std::nullopt, alpha_deg, azimuth_deg, std::nullopt,
                           std::nullopt, std::nullopt, mass,      radius,      thickness,
                           cd,           cm,           e,         rho,         g};
        return Sweep(phi_deg, beta_deg, spin_hz, height, speed, preset, model, coefficients, q,
                     integrator, rtol, atol, t_max, max_steps, threads, shard, per_flight,
                     progress);
      },
      py::kw_only(), py::arg("phi_deg") = py::none(), py::arg("beta_deg") = py::none(),
      py::arg("spin_hz") = py::none(), py::arg("height") = py::none(),
      py::arg("speed") = py::none(), py::arg("preset") = "ruellia", py::arg("model") = "vector",
      py::arg("coefficients") = py::none(), py::arg("alpha_deg") = py::none(),
      py::arg("azimuth_deg") = py::none(), py::arg("mass") = py::none(),
      py::arg("radius") = py::none(), py::arg("thickness") = py::none(), py::arg("cd") = py::none(),
      py::arg("cm") = py::none(), py::arg("e") = py::none(), py::arg("rho") = py::none(),
      py::arg("g") = py::none(), py::arg("integrator") = "rk45", py::arg("rtol") = 1e-6,
      py::arg("atol") = 0.0, py::arg("t_max") = 10.0, py::arg("max_steps") = 200000,
      py::arg("threads") = 0, py::arg("shard") = "1/1", py::arg("per_flight") = false,
      py::arg("progress") = false,
      "A grid of launches, as `discsim sweep`: a dict of NumPy arrays with the sweep CSV's\n"
      "columns, rows in index order. Grids: 'start:stop:step', 'a,b,c', a number or a sequence.\n"
      "per_flight=True integrates one flight at a time (discsim sweep --per-flight) instead of\n"
      "in SIMD batches.");

  m.def(
      "fit",
      [](const py::object& tracks, const std::string& preset, const std::string& model,
         std::optional<double> mass, std::optional<double> radius, std::optional<double> thickness,
         std::optional<double> spin_hz, std::optional<double> rho, std::optional<double> cd,
         std::optional<double> cm, std::optional<double> e, const std::string& fit,
         bool ballistic_start, const std::string& orientation, const std::string& spin_sense,
         double alpha_deg, std::optional<double> phi_deg, bool fit_spin, const std::string& loss,
         double loss_scale, double rtol, int max_iterations, int threads, std::size_t min_points,
         double max_relative_stderr, bool allow_mixed_fps, bool keep_unconverged,
         const std::string& columns, const std::string& units, const std::string& dims,
         bool progress, bool per_track, std::optional<double> ground_height,
         const std::string& group_by) {
        FitArgs a;
        a.preset = preset;
        a.model = model;
        a.mass = mass;
        a.radius = radius;
        a.thickness = thickness;
        a.spin_hz = spin_hz;
        a.rho = rho;
        a.cd = cd;
        a.cm = cm;
        a.e = e;
        a.fit = fit;
        a.ballistic_start = ballistic_start;
        a.orientation = orientation;
        a.spin_sense = spin_sense;
        a.alpha_deg = alpha_deg;
        a.phi_deg = phi_deg;
        a.fit_spin = fit_spin;
        a.loss = loss;
        a.loss_scale = loss_scale;
        a.rtol = rtol;
        a.max_iterations = max_iterations;
        a.threads = threads;
        a.min_points = min_points;
        a.max_relative_stderr = max_relative_stderr;
        a.allow_mixed_fps = allow_mixed_fps;
        a.keep_unconverged = keep_unconverged;
        a.columns = columns;
        a.units = units;
        a.dims = dims;
        a.progress = progress;
        a.per_track = per_track;
        a.ground_height = ground_height;
        a.group_by = group_by;
        return Fit(tracks, a);
      },
      py::arg("tracks"), py::kw_only(), py::arg("preset") = "ruellia", py::arg("model") = "vector",
      py::arg("mass") = py::none(), py::arg("radius") = py::none(),
      py::arg("thickness") = py::none(), py::arg("spin_hz") = py::none(),
      py::arg("rho") = py::none(), py::arg("cd") = py::none(), py::arg("cm") = py::none(),
      py::arg("e") = py::none(), py::arg("fit") = "C_D,C_M,e", py::arg("ballistic_start") = true,
      py::arg("orientation") = "auto", py::arg("spin_sense") = "both", py::arg("alpha_deg") = 0.0,
      py::arg("phi_deg") = py::none(), py::arg("fit_spin") = false, py::arg("loss") = "auto",
      py::arg("loss_scale") = 1e-3, py::arg("rtol") = 1e-8, py::arg("max_iterations") = 200,
      py::arg("threads") = 0, py::arg("min_points") = 10, py::arg("max_relative_stderr") = 0.5,
      py::arg("allow_mixed_fps") = false, py::arg("keep_unconverged") = false,
      py::arg("columns") = "", py::arg("units") = "", py::arg("dims") = "auto",
      py::arg("progress") = false, py::arg("per_track") = false,
      py::arg("ground_height") = py::none(), py::arg("group_by") = "",
      "Fits C_D, C_M, e as `discfit` does; returns the content of the coefficient JSON.\n"
      "per_track=True fits every track on its own (`discfit --per-track`); ground_height=H\n"
      "predicts each track's landing H below its first point (`--ground-height`; a track's\n"
      "launch_height_m metadata takes precedence).\n"
      "tracks: a path, a dict of arrays (t_s, x_m, y_m[, z_m]), a pandas DataFrame, a\n"
      "(data, metadata) tuple from read_track, or a list of these.");

  m.def(
      "track",
      [](const std::string& video, double fps, double scale, std::vector<double> calib_points,
         double calib_distance, std::vector<double> origin, double rotation_deg, long first_frame,
         long last_frame, std::vector<int> roi, const std::string& polarity, double threshold,
         double threshold_sigma, int min_area, int max_area, int background_frames,
         long background_span, int acquire_every, int acquire_stride, bool fast_raw, double gate,
         double max_step, int max_gap, int min_length, double g, double rho, double mass,
         double radius, double thickness, const std::optional<std::string>& out) {
        disc::DisctrackOptions o;
        o.fps = fps;
        o.scale_m_per_px = scale;
        o.calib_points_px = calib_points;
        o.calib_distance_m = calib_distance;
        o.origin_px = origin;
        o.rotation_deg = rotation_deg;
        o.first_frame = first_frame;
        o.last_frame = last_frame;
        o.roi_px = roi;
        o.polarity = polarity;
        o.threshold = threshold;
        o.threshold_sigma = threshold_sigma;
        o.min_area_px = min_area;
        o.max_area_px = max_area;
        o.background_frames = background_frames;
        o.background_span = background_span;
        o.acquire_every = acquire_every;
        o.acquire_stride = acquire_stride;
        o.raw_fast_path = fast_raw;
        o.gate_px = gate;
        o.max_step_px = max_step;
        o.max_gap = max_gap;
        o.min_length = min_length;
        o.g_m_s2 = g;
        o.rho_kg_m3 = rho;
        o.mass_kg = mass;
        o.radius_m = radius;
        o.thickness_m = thickness;
        return Track(video, o, out);
      },
      py::arg("video"), py::kw_only(), py::arg("fps") = 0.0, py::arg("scale") = 0.0,
      py::arg("calib_points") = std::vector<double>(), py::arg("calib_distance") = 0.0,
      py::arg("origin") = std::vector<double>(), py::arg("rotation_deg") = 0.0,
      py::arg("first_frame") = 0, py::arg("last_frame") = -1, py::arg("roi") = std::vector<int>(),
      py::arg("polarity") = "auto", py::arg("threshold") = 0.0, py::arg("threshold_sigma") = 5.0,
      py::arg("min_area") = 4, py::arg("max_area") = 100000, py::arg("background_frames") = 25,
      py::arg("background_span") = 0, py::arg("acquire_every") = 1, py::arg("acquire_stride") = 2,
      py::arg("fast_raw") = true, py::arg("gate") = 4.0, py::arg("max_step") = 40.0,
      py::arg("max_gap") = 8, py::arg("min_length") = 8, py::arg("g") = 9.81,
      py::arg("rho") = 1.225, py::arg("mass") = 0.0, py::arg("radius") = 0.0,
      py::arg("thickness") = 0.0, py::arg("out") = py::none(),
      "Tracks seeds in a video as `disctrack` does: {'tracks': [dict of arrays per track],\n"
      "'metadata': [the track CSV metadata], 'summary': what `disctrack --json` prints}.\n"
      "out=DIR also writes the track CSVs and qa.png there, as `disctrack -o DIR`.");

  m.def("read_track", &ReadTrack, py::arg("path"),
        "Reads a track CSV: (dict of NumPy arrays by column, dict of metadata).");
  m.def("write_track", &WriteTrack, py::arg("path"), py::arg("data"),
        py::arg("metadata") = py::none(),
        "Writes a track CSV (atomically, full precision) from a dict or DataFrame of columns.");
}
