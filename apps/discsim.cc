#include "apps/discsim.h"

#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <map>
#include <nlohmann/json.hpp>
#include <ostream>
#include <sstream>

#include "apps/common/coefficients_json.h"
#include "apps/common/json_keys.h"
#include "apps/common/track_csv.h"
#include "apps/sim_plots.h"
#include "core/error.h"
#include "core/format.h"
#include "core/version.h"

namespace disc {

const std::vector<std::string>& OverrideNames() {
  static const std::vector<std::string> names = {
      "phi-deg", "beta-deg",  "alpha-deg", "azimuth-deg", "speed", "height", "spin-hz", "mass",
      "radius",  "thickness", "cd",        "cm",          "e",     "rho",    "g"};
  return names;
}

namespace {

bool HasCoefficients(const SimSetup& s) {
  return !s.coefficients_file.empty() || !s.coefficients_json.is_null();
}

// The name of a setup's coefficient file in messages ("coefficients" for JSON given in memory).
std::string CoefficientsName(const SimSetup& s) {
  return s.coefficients_file.empty() ? "coefficients" : s.coefficients_file;
}

// The setup's coefficient file: coefficients_file read, or the JSON given in its place.
CoefficientFile SetupCoefficients(const SimSetup& s) {
  return s.coefficients_file.empty() ? FromJson(s.coefficients_json, "coefficients")
                                     : ReadCoefficientFile(s.coefficients_file);
}

}  // namespace

FlightSpec BuildSpec(const SimSetup& s, std::vector<std::string>* warnings) {
  FlightSpec spec = Preset(s.preset);
  spec.formulation = ParseFormulation(s.model);
  if (HasCoefficients(s)) {
    const std::string where = CoefficientsName(s);
    const CoefficientFile c = SetupCoefficients(s);
    if (!c.converged && !s.allow_unconverged) {
      throw InputError(where, 0,
                       "the fit did not converge (\"converged\": false); pass "
                       "--allow-unconverged to simulate with it anyway");
    }
    if (warnings && ParseFormulation(c.model) != spec.formulation) {
      warnings->push_back(where + ": fitted with model " + c.model + ", simulated with model " +
                          FormulationName(spec.formulation) + " (--model)");
    }
    spec.model.coef = c.Values();
    if (c.has_disc) spec.model.disc = c.disc;
    if (c.has_air) spec.model.air = c.air;
  }
  for (const auto& [name, v] : s.overrides) {
    if (!std::isfinite(v)) {
      throw InvalidArgument("--" + name + " = " + std::to_string(v) + ": must be a finite number");
    }
    if (name == "phi-deg")
      spec.launch.phi0_rad = v * kDegToRad;
    else if (name == "beta-deg")
      spec.launch.beta_rad = v * kDegToRad;
    else if (name == "alpha-deg")
      spec.launch.alpha0_rad = v * kDegToRad;
    else if (name == "azimuth-deg")
      spec.launch.azimuth_rad = v * kDegToRad;
    else if (name == "speed")
      spec.launch.speed_m_s = v;
    else if (name == "height")
      spec.launch.height_m = v;
    else if (name == "spin-hz")
      spec.model.disc.spin_hz = v;
    else if (name == "mass")
      spec.model.disc.mass_kg = v;
    else if (name == "radius")
      spec.model.disc.radius_m = v;
    else if (name == "thickness")
      spec.model.disc.thickness_m = v;
    else if (name == "cd")
      spec.model.coef.c_d = v;
    else if (name == "cm")
      spec.model.coef.c_m = v;
    else if (name == "e")
      spec.model.coef.e = v;
    else if (name == "rho")
      spec.model.air.rho_kg_m3 = v;
    else if (name == "g")
      spec.model.air.g_m_s2 = v;
    else
      throw InvalidArgument("unknown parameter --" + name);
  }
  if (!s.normal.empty()) {
    if (s.normal.size() != 3) throw InvalidArgument("--normal: expected three numbers nx ny nz");
    spec.launch.use_normal = true;
    spec.launch.normal = Eigen::Vector3d(s.normal[0], s.normal[1], s.normal[2]);
  }
  spec.Validate();
  return spec;
}

IntegratorOptions BuildIntegrator(const SimSetup& s) {
  IntegratorOptions o;
  o.kind = ParseIntegrator(s.integrator);
  o.rtol = s.rtol;
  o.atol = s.atol > 0 ? s.atol : s.rtol / 100;
  o.t_max_s = s.t_max_s;
  o.max_steps = s.max_steps;
  o.Validate();
  return o;
}

namespace {}  // namespace

std::vector<std::pair<std::string, std::string>> DescribeSetup(const SimSetup& s,
                                                               const FlightSpec& spec,
                                                               const IntegratorOptions& io) {
  const auto& d = spec.model.disc;
  const auto& c = spec.model.coef;
  const auto& a = spec.model.air;
  const auto& l = spec.launch;
  std::vector<std::pair<std::string, std::string>> m = {
      {"model", FormulationName(spec.formulation)},
      {"preset", s.preset},
      {"coefficients_file", s.coefficients_file.empty() ? "none" : s.coefficients_file},
      {keys::kMass, FormatDouble(d.mass_kg)},
      {keys::kRadius, FormatDouble(d.radius_m)},
      {keys::kThickness, FormatDouble(d.thickness_m)},
      {keys::kSpin, FormatDouble(d.spin_hz)},
      {keys::kCD, FormatDouble(c.c_d)},
      {keys::kCM, FormatDouble(c.c_m)},
      {keys::kE, FormatDouble(c.e)},
      {keys::kRho, FormatDouble(a.rho_kg_m3)},
      {keys::kG, FormatDouble(a.g_m_s2)},
      {keys::kLaunchSpeed, FormatDouble(l.speed_m_s)},
      {keys::kBeta0, FormatDouble(l.beta_rad / kDegToRad)},
      {keys::kAzimuth, FormatDouble(l.azimuth_rad / kDegToRad)},
      {keys::kHeight, FormatDouble(l.height_m)},
  };
  if (l.use_normal) {
    m.emplace_back("normal", FormatDouble(l.normal.x()) + " " + FormatDouble(l.normal.y()) + " " +
                                 FormatDouble(l.normal.z()));
  } else {
    m.emplace_back(keys::kAlpha0, FormatDouble(l.alpha0_rad / kDegToRad));
    m.emplace_back(keys::kPhi0, FormatDouble(l.phi0_rad / kDegToRad));
  }
  m.emplace_back("integrator", IntegratorName(io.kind));
  m.emplace_back("rtol", FormatDouble(io.rtol));
  m.emplace_back("atol", FormatDouble(io.atol));
  m.emplace_back("t_max_s", FormatDouble(io.t_max_s));
  m.emplace_back("max_steps", std::to_string(io.max_steps));
  return m;
}

// The same parameters as DescribeSetup, for JSON: numbers as numbers.
nlohmann::json SetupJson(const SimSetup& s, const FlightSpec& spec, const IntegratorOptions& io) {
  const auto& d = spec.model.disc;
  const auto& c = spec.model.coef;
  const auto& a = spec.model.air;
  const auto& l = spec.launch;
  nlohmann::json j = {
      {"model", FormulationName(spec.formulation)},
      {"preset", s.preset},
      {"coefficients_file",
       s.coefficients_file.empty() ? nlohmann::json(nullptr) : nlohmann::json(s.coefficients_file)},
      {keys::kMass, d.mass_kg},
      {keys::kRadius, d.radius_m},
      {keys::kThickness, d.thickness_m},
      {keys::kSpin, d.spin_hz},
      {keys::kCD, c.c_d},
      {keys::kCM, c.c_m},
      {keys::kE, c.e},
      {keys::kRho, a.rho_kg_m3},
      {keys::kG, a.g_m_s2},
      {keys::kLaunchSpeed, l.speed_m_s},
      {keys::kBeta0, l.beta_rad / kDegToRad},
      {keys::kAzimuth, l.azimuth_rad / kDegToRad},
      {keys::kHeight, l.height_m},
      {"integrator", IntegratorName(io.kind)},
      {"rtol", io.rtol},
      {"atol", io.atol},
      {"t_max_s", io.t_max_s},
      {"max_steps", io.max_steps}};
  if (l.use_normal) {
    j["normal"] = {l.normal.x(), l.normal.y(), l.normal.z()};
  } else {
    j[keys::kAlpha0] = l.alpha0_rad / kDegToRad;
    j[keys::kPhi0] = l.phi0_rad / kDegToRad;
  }
  return j;
}

TrackTable TrajectoryTable(const FlightResult& r) {
  TrackTable t;
  t.columns = {"t_s",        "x_m",        "y_m",        "z_m",        "vx_m_s",    "vy_m_s",
               "vz_m_s",     "nx",         "ny",         "nz",         "alpha_deg", "phi_deg",
               "lift_x_N",   "lift_y_N",   "lift_z_N",   "drag_x_N",   "drag_y_N",  "drag_z_N",
               "magnus_x_N", "magnus_y_N", "magnus_z_N", "gravity_y_N"};
  for (const Sample& s : r.trajectory) {
    t.rows.push_back({s.t_s,
                      s.r.x(),
                      s.r.y(),
                      s.r.z(),
                      s.v.x(),
                      s.v.y(),
                      s.v.z(),
                      s.n.x(),
                      s.n.y(),
                      s.n.z(),
                      s.alpha_rad / kDegToRad,
                      s.phi_rad / kDegToRad,
                      s.lift.x(),
                      s.lift.y(),
                      s.lift.z(),
                      s.drag.x(),
                      s.drag.y(),
                      s.drag.z(),
                      s.magnus.x(),
                      s.magnus.y(),
                      s.magnus.z(),
                      s.gravity.y()});
  }
  return t;
}

namespace {

// The coefficients a flight uses and where they came from (stdout unless JSON), with a warning
// for each coefficient the file held fixed or could not identify. `c` is the coefficients object
// used (top level, or a track's own).
std::string DescribeCoefficients(const SimSetup& s, const nlohmann::json& c,
                                 const std::string& where, const FlightSpec& spec,
                                 std::ostream& err) {
  const std::string file = CoefficientsName(s);
  std::ostringstream d;
  d << "coefficients from " << file << " (" << where << "):";
  const std::pair<const char*, double> used[] = {{keys::kCD, spec.model.coef.c_d},
                                                 {keys::kCM, spec.model.coef.c_m},
                                                 {keys::kE, spec.model.coef.e}};
  const std::map<std::string, std::string> option = {
      {keys::kCD, "cd"}, {keys::kCM, "cm"}, {keys::kE, "e"}};
  for (const auto& [key, value] : used) {
    d << " " << key << " " << FormatSig(value, 5);
    if (s.overrides.count(option.at(key))) {
      d << " (option --" << option.at(key) << ")";
      continue;
    }
    const nlohmann::json* e = c.contains(key) ? &c.at(key) : nullptr;
    if (e == nullptr) continue;
    const bool fitted = e->value("fitted", false), identifiable = e->value("identifiable", true);
    if (!fitted) {
      d << " (fixed)";
      err << "discsim: warning: " << file << ": " << key
          << " was held fixed in the fit, not fitted: " << FormatSig(value, 5)
          << " is the value given to discfit, not a measurement\n";
    } else if (!identifiable) {
      d << " (not identifiable)";
      err << "discsim: warning: " << file << ": " << key
          << " was not identifiable from the tracks: " << FormatSig(value, 5)
          << " is the value given to discfit, not a measurement\n";
    } else if (e->contains("stderr") && e->at("stderr").is_number()) {
      d << " +- " << FormatSig(e->at("stderr").get<double>(), 3);
    }
  }
  return d.str();
}

// Finds track `k` (1-based number or file name) in the file's tracks.
const nlohmann::json& FindTrack(const nlohmann::json& tracks, const std::string& k,
                                const std::string& path, int* index) {
  if (!tracks.is_array() || tracks.empty()) {
    throw InputError(path, 0, "no member 'tracks': not a file written by discfit");
  }
  double num = 0;
  if (ParseFiniteDouble(k, &num)) {
    if (num != std::floor(num) || num < 1 || num > static_cast<double>(tracks.size())) {
      throw InvalidArgument("--track " + k + ": expected a track number 1.." +
                            std::to_string(tracks.size()) + " or a track file name");
    }
    *index = static_cast<int>(num);
    return tracks.at(*index - 1);
  }
  for (std::size_t i = 0; i < tracks.size(); ++i) {
    const std::string f = tracks[i].value("file", "");
    const std::string base = f.substr(f.find_last_of('/') + 1);
    if (f == k || base == k || base == k + ".csv") {
      *index = static_cast<int>(i) + 1;
      return tracks[i];
    }
  }
  throw InvalidArgument("--track " + k + ": no track of that number or file name in " + path);
}

Eigen::Vector3d Vec3(const nlohmann::json& j, const char* key, const std::string& where,
                     const std::string& path) {
  if (!j.contains(key) || !j.at(key).is_array() || j.at(key).size() != 3) {
    throw InputError(path, 0, "missing member " + where + "." + key + " (three numbers)");
  }
  const nlohmann::json& a = j.at(key);
  for (const auto& v : a) {
    if (!v.is_number()) throw InputError(path, 0, "member " + where + "." + key + ": not numbers");
  }
  return Eigen::Vector3d(a[0].get<double>(), a[1].get<double>(), a[2].get<double>());
}

// The flight of a fitted track: its coefficients (its own in a per-track fit), spin and launch
// state; the launch height is the fitted launch point above the track's ground.
FlightSpec ReplaySpec(const FlyOptions& o, FlyReplay* rp, std::string* coef_note,
                      std::ostream& err) {
  const SimSetup& s = o.setup;
  if (!HasCoefficients(s)) {
    throw InvalidArgument("--track needs --coefficients FILE (the JSON written by discfit)");
  }
  for (const char* k :
       {"speed", "beta-deg", "azimuth-deg", "height", "alpha-deg", "phi-deg", "spin-hz"}) {
    if (s.overrides.count(k)) {
      throw InvalidArgument(std::string("--") + k +
                            " cannot be combined with --track: the track's fitted launch is flown");
    }
  }
  if (!s.normal.empty()) throw InvalidArgument("--normal cannot be combined with --track");
  FlightSpec spec = BuildSpec(s);
  const CoefficientFile cf = SetupCoefficients(s);
  const std::string path = CoefficientsName(s);
  const nlohmann::json tracks =
      cf.extra.contains("tracks") ? cf.extra.at("tracks") : nlohmann::json(nullptr);
  const nlohmann::json& t = FindTrack(tracks, o.track, path, &rp->index);
  const std::string where = "tracks[" + std::to_string(rp->index - 1) + "]";
  rp->active = true;
  rp->file = t.value("file", "");
  // A per-track fit: the track's own coefficients (explicit options still win).
  nlohmann::json coef_json = ToJson(cf).at("coefficients");
  std::string coef_where = "the fit's shared coefficients";
  if (t.contains("coefficients")) {
    const CoefficientFile own = FromJson({{"coefficients", t.at("coefficients")}}, path);
    coef_json = t.at("coefficients");
    coef_where = "track " + std::to_string(rp->index) + "'s own fit";
    const std::pair<const char*, double*> set[] = {
        {"cd", &spec.model.coef.c_d}, {"cm", &spec.model.coef.c_m}, {"e", &spec.model.coef.e}};
    const double vals[3] = {own.c_d.value, own.c_m.value, own.e.value};
    for (int i = 0; i < 3; ++i) {
      if (!s.overrides.count(set[i].first)) *set[i].second = vals[i];
    }
  }
  if (!t.contains("spin_hz") || !t.at("spin_hz").is_number()) {
    throw InputError(path, 0, "missing member " + where + ".spin_hz");
  }
  spec.model.disc.spin_hz = t.at("spin_hz").get<double>();
  if (t.contains("disc")) {  // the track's own morphology (its metadata), explicit options win
    const nlohmann::json& d = t.at("disc");
    const std::pair<const char*, std::pair<const char*, double*>> own[] = {
        {"mass", {keys::kMass, &spec.model.disc.mass_kg}},
        {"radius", {keys::kRadius, &spec.model.disc.radius_m}},
        {"thickness", {keys::kThickness, &spec.model.disc.thickness_m}}};
    for (const auto& [option, member] : own) {
      if (!d.contains(member.first) || !d.at(member.first).is_number()) {
        throw InputError(path, 0, "missing member " + where + ".disc." + member.first);
      }
      if (!s.overrides.count(option)) *member.second = d.at(member.first).get<double>();
    }
  }
  const Eigen::Vector3d r0 = Vec3(t, "r0_m", where, path), v0 = Vec3(t, "v0_m_s", where, path);
  if (!t.contains("landing") || !t.at("landing").contains("ground_y_m")) {
    throw InputError(path, 0,
                     where +
                         " has no ground: rerun discfit with --ground-height H (or give the "
                         "tracks '# launch_height_m:' metadata)");
  }
  rp->landing = t.at("landing");
  rp->ground_y_m = rp->landing.at("ground_y_m").get<double>();
  rp->t0_s = t.value("t0_s", 0.0);
  // The simulation starts at (0, height, 0) above its ground y = 0 and rotates by the azimuth
  // about y; the track frame is that shifted to the launch point and the track's ground.
  auto& l = spec.launch;
  l.height_m = r0.y() - rp->ground_y_m;
  if (l.height_m < 0) {
    throw InputError(path, 0,
                     where + ": the fitted launch point lies " + FormatSig(-l.height_m) +
                         " m below the track's ground (y = " + FormatSig(rp->ground_y_m) + ")");
  }
  l.speed_m_s = v0.norm();
  l.beta_rad = std::atan2(v0.y(), std::hypot(v0.x(), v0.z()));
  l.azimuth_rad = std::atan2(-v0.z(), v0.x());
  if (spec.formulation == Formulation::kVector) {
    l.use_normal = true;
    l.normal = Vec3(t, "n0", where, path);
  } else {
    l.alpha0_rad = t.value(keys::kAlpha0, 0.0) * kDegToRad;
    l.phi0_rad = t.value(keys::kPhi0, 270.0) * kDegToRad;
  }
  rp->offset = Eigen::Vector3d(r0.x(), rp->ground_y_m, r0.z());
  spec.Validate();
  *coef_note = DescribeCoefficients(s, coef_json, coef_where, spec, err);
  return spec;
}

// The observed points of the replayed track, for the figures. The coefficient file records each
// track's path as discfit was given it: tried as it stands (relative to the working folder) and
// relative to the coefficient file's folder. Without it the figures are drawn with a note.
FlightOverlay ObservedOverlay(const FlyReplay& rp, const std::string& coefficients_file,
                              std::ostream& err) {
  FlightOverlay ov;
  ov.ground_y_m = rp.ground_y_m;
  const std::filesystem::path recorded(rp.file);
  std::vector<std::filesystem::path> tried = {recorded};
  if (recorded.is_relative()) {
    tried.push_back(std::filesystem::path(coefficients_file).parent_path() / recorded);
  }
  std::string why = "no track file recorded in " + coefficients_file;
  for (const std::filesystem::path& p : tried) {
    if (rp.file.empty() || !std::filesystem::is_regular_file(p)) continue;
    try {
      const TrackTable t = ReadTrackCsv(p.string());
      if (!t.HasColumn("t_s") || !t.HasColumn("x_m") || !t.HasColumn("y_m")) {
        why = "track file " + p.string() + " has no t_s, x_m, y_m columns (not in metres)";
        break;
      }
      const auto ts = t.Values("t_s"), xs = t.Values("x_m"), ys = t.Values("y_m");
      const std::vector<double> zs = t.HasColumn("z_m") ? t.Values("z_m") : std::vector<double>();
      for (std::size_t k = 0; k < ts.size(); ++k) {
        ov.observed.push_back({ts[k], xs[k], ys[k], zs.empty() ? 0.0 : zs[k]});
      }
      ov.observed_label = "observed (" + p.filename().string() + ", " +
                          std::to_string(ov.observed.size()) + " points)";
      return ov;
    } catch (const Error& e) {
      why = "track file " + p.string() + " cannot be read: " + e.what();
      break;
    }
  }
  if (!rp.file.empty() && ov.observed.empty() && why.rfind("no track file", 0) == 0) {
    why = "track file " + rp.file + " not found";
    if (tried.size() > 1) why += " (nor as " + tried.back().string() + ")";
  }
  ov.note = "observed points not drawn: " + why;
  err << "discsim: note: " << ov.note << "\n";
  return ov;
}

}  // namespace

FlyPlan PlanFly(const FlyOptions& o, std::ostream& err) {
  FlyPlan p;
  std::vector<std::string> warnings;
  FlyReplay& rp = p.replay;
  p.spec = [&] {
    if (!o.track.empty()) return ReplaySpec(o, &rp, &p.coef_note, err);
    FlightSpec sp = BuildSpec(o.setup, &warnings);
    if (HasCoefficients(o.setup)) {
      const CoefficientFile cf = SetupCoefficients(o.setup);
      p.coef_note = DescribeCoefficients(o.setup, ToJson(cf).at("coefficients"),
                                         "the fit's shared coefficients", sp, err);
      p.coef_note += "\n  launch: preset " + o.setup.preset +
                     " and options, not a fitted track (--track K replays track K's fitted launch)";
    }
    return sp;
  }();
  for (const std::string& w : warnings) err << "discsim: warning: " << w << "\n";
  p.io = BuildIntegrator(o.setup);
  p.req.dt_s = o.dt_s;
  p.req.times_s = o.times_s;
  for (std::size_t i = 0; i < o.times_s.size(); ++i) {
    if (rp.active) p.req.times_s[i] -= rp.t0_s;  // track clock -> flight clock
    if (!std::isfinite(p.req.times_s[i]) || p.req.times_s[i] < 0 ||
        (i > 0 && !(p.req.times_s[i] > p.req.times_s[i - 1]))) {
      throw InvalidArgument(
          "--times: expected increasing finite times >= " +
          std::string(rp.active ? "the track's first time " + FormatDouble(rp.t0_s)
                                : std::string("0")) +
          ", got " + FormatDouble(o.times_s[i]) + " at position " + std::to_string(i + 1));
    }
  }
  return p;
}

FlightResult FlyPlanned(const FlyPlan& p, bool sampled) {
  FlightResult r = Simulate(p.spec, p.io, sampled ? &p.req : nullptr);
  if (p.replay.active) {
    // Into the track's own coordinates and clock, so that the samples overlay its points.
    for (Sample& smp : r.trajectory) {
      smp.r += p.replay.offset;
      smp.t_s += p.replay.t0_s;
    }
  }
  return r;
}

namespace {

Eigen::Vector3d LandingPoint(const FlyPlan& p, const FlightResult& r) {
  return Eigen::AngleAxisd(p.spec.launch.azimuth_rad, Eigen::Vector3d::UnitY()) *
             Eigen::Vector3d(r.downrange_m, 0, r.lateral_m) +
         p.replay.offset;
}

}  // namespace

nlohmann::json ReplayJson(const FlyPlan& p, const FlightResult& r) {
  const FlyReplay& rp = p.replay;
  if (!rp.active) return nullptr;
  const Eigen::Vector3d lp = LandingPoint(p, r);
  return {{"index", rp.index},
          {"file", rp.file},
          {"t0_s", rp.t0_s},
          {"ground_y_m", rp.ground_y_m},
          {"landing_time_s", rp.t0_s + r.flight_time_s},
          {"landing_point_m", {lp.x(), lp.y(), lp.z()}},
          {"discfit_landing", rp.landing}};
}

int RunFly(const FlyOptions& o, std::ostream& out, std::ostream& err) {
  const FlyPlan plan = PlanFly(o, err);
  const FlightSpec& spec = plan.spec;
  const IntegratorOptions& io = plan.io;
  const FlyReplay& rp = plan.replay;
  const std::string& coef_note = plan.coef_note;
  if (!o.trajectory_csv.empty() && !(o.dt_s > 0 && std::isfinite(o.dt_s))) {
    throw InvalidArgument("--dt = " + std::to_string(o.dt_s) + ": must be > 0");
  }
  if (!o.plot_prefix.empty()) o.plot.Validate();
  const bool want_traj = !o.trajectory_csv.empty();
  const bool sampled = want_traj || !o.plot_prefix.empty();
  const FlightResult r = FlyPlanned(plan, sampled);
  const Eigen::Vector3d landing_point = LandingPoint(plan, r);
  const bool failed = !r.landed && r.status.rfind("no landing", 0) != 0;
  if (failed) {
    err << "discsim: error: integration failed: " << r.status << "\n";
    return 1;
  }
  const auto params = DescribeSetup(o.setup, spec, io);
  if (want_traj) {
    TrackTable t = TrajectoryTable(r);
    t.metadata = {{"format", "discflight-track 1"},
                  {"tool", "discsim fly"},
                  {"version", disc::Version()},
                  {"command", o.command_line},
                  {"frame", rp.active ? "track " + std::to_string(rp.index) + " (" + rp.file +
                                            "): its own coordinates and clock; ground y = " +
                                            FormatDouble(rp.ground_y_m)
                                      : std::string("lab: x downrange (azimuth 0), y up, z "
                                                    "lateral; origin below launch")}};
    for (const auto& kv : params) t.metadata.push_back(kv);
    t.metadata.emplace_back("landed", r.landed ? "yes" : "no");
    t.metadata.emplace_back("flight_time_s", FormatDouble(r.flight_time_s));
    t.metadata.emplace_back("range_m", FormatDouble(r.range_m));
    t.metadata.emplace_back(
        "sampling", o.times_s.empty() ? "every " + FormatDouble(o.dt_s) + " s" : "at --times");
    WriteTrackCsv(o.trajectory_csv, t);
  }
  std::vector<std::string> figures;
  if (!o.plot_prefix.empty()) {
    const auto& l = spec.launch;
    std::ostringstream title;
    const auto n = TitleNumber;
    title << "model " << FormulationName(spec.formulation) << ", preset " << o.setup.preset;
    if (rp.active) {
      // The launch of a fitted track: its spin axis is a vector (phi0 is not a launch option).
      title << ", replay of track " << rp.index << " (" << rp.file << ")\nC_D "
            << n(spec.model.coef.c_d) << ", C_M " << n(spec.model.coef.c_m) << ", e "
            << n(spec.model.coef.e) << "\nbeta0 " << n(l.beta_rad / kDegToRad) << " deg, spin "
            << n(spec.model.disc.spin_hz) << " Hz, V0 " << n(l.speed_m_s) << " m/s, h "
            << n(l.height_m) << " m above the ground";
    } else {
      title << ", phi0 " << n(l.phi0_rad / kDegToRad) << " deg, beta0 " << n(l.beta_rad / kDegToRad)
            << " deg, spin " << n(spec.model.disc.spin_hz) << " Hz, V0 " << n(l.speed_m_s)
            << " m/s, h " << n(l.height_m) << " m";
    }
    const FlightOverlay overlay =
        rp.active ? ObservedOverlay(rp, o.setup.coefficients_file, err) : FlightOverlay();
    figures =
        PlotFlight(r, spec.model.disc.mass_kg, title.str(), o.plot_prefix, o.plot, err, overlay);
  }
  if (o.json) {
    nlohmann::json j;
    if (!figures.empty()) j["figures"] = figures;
    j["landed"] = r.landed;
    j["status"] = r.status;
    j["flight_time_s"] = r.flight_time_s;
    j["range_m"] = r.range_m;
    j["downrange_m"] = r.downrange_m;
    j["lateral_m"] = r.lateral_m;
    j["apex_height_m"] = r.apex_height_m;
    j["apex_time_s"] = r.apex_time_s;
    j["landing_velocity_m_s"] = {r.landing_velocity.x(), r.landing_velocity.y(),
                                 r.landing_velocity.z()};
    j["landing_alpha_deg"] = r.landing_alpha_rad / kDegToRad;
    j["landing_phi_deg"] = r.landing_phi_rad / kDegToRad;
    j["steps"] = r.steps;
    j["rhs_evals"] = r.rhs_evals;
    if (!coef_note.empty()) j["coefficients_source"] = coef_note;
    if (rp.active) j["track"] = ReplayJson(plan, r);
    if (want_traj) j["trajectory_csv"] = o.trajectory_csv;
    j["parameters"] = SetupJson(o.setup, spec, io);
    j["version"] = disc::Version();
    out << j.dump(2) << "\n";
  } else {
    out << std::fixed;
    out << "discsim fly: model " << FormulationName(spec.formulation) << ", preset "
        << o.setup.preset << ", " << IntegratorName(io.kind) << " (rtol " << std::scientific
        << std::setprecision(1) << io.rtol << ")" << std::fixed << "\n";
    out << std::setprecision(4);
    if (!coef_note.empty()) out << "  " << coef_note << "\n";
    if (rp.active) {
      out << "  replay        track " << rp.index << " (" << rp.file
          << ") from its fitted launch, track coordinates; ground y = " << rp.ground_y_m
          << " m, first observation t = " << rp.t0_s << " s\n";
      out << "  landing point (" << landing_point.x() << ", " << landing_point.y() << ", "
          << landing_point.z() << ") m at t = " << rp.t0_s + r.flight_time_s << " s\n";
    }
    if (r.landed) {
      out << "  landed        after " << r.flight_time_s << " s\n";
    } else {
      out << "  NOT LANDED    " << r.status << "\n";
    }
    out << "  range         " << r.range_m << " m   (sqrt(x^2+z^2) at landing)\n";
    out << "  downrange     " << r.downrange_m << " m\n";
    out << "  lateral       " << r.lateral_m << " m\n";
    out << "  apex          " << r.apex_height_m << " m at t = " << r.apex_time_s << " s\n";
    out << "  landing speed " << r.landing_velocity.norm() << " m/s  (vy " << r.landing_velocity.y()
        << " m/s)\n";
    out << "  landing alpha " << std::setprecision(2) << r.landing_alpha_rad / kDegToRad
        << " deg, phi " << r.landing_phi_rad / kDegToRad << " deg\n";
    out << "  cost          " << r.steps << " steps, " << r.rhs_evals << " RHS evaluations\n";
    for (const std::string& f : figures) out << "  figure        " << f << "\n";
    if (want_traj) {
      out << "  trajectory    " << o.trajectory_csv << " (" << r.trajectory.size() << " samples)\n";
    }
  }
  if (!r.landed) err << "discsim: warning: " << r.status << "\n";
  return 0;
}

int RunPlotSweep(const PlotSweepOptions& o, std::ostream& out, std::ostream& err) {
  if (o.plot_prefix.empty()) throw InvalidArgument("--plot: a figure prefix is required");
  for (const std::string& f : PlotSweep(o.sweep_csv, o.plot_prefix, o.plot, err)) {
    out << "figure " << f << "\n";
  }
  return 0;
}

std::vector<double> ParseGrid(const std::string& spec, const std::string& option) {
  auto bad = [&](const std::string& why) {
    return InvalidArgument("--" + option + " '" + spec + "': " + why +
                           " (expected start:stop:step, a list a,b,c, or one value)");
  };
  auto num = [&](const std::string& tok) {
    double v;
    if (!ParseFiniteDouble(tok, &v)) throw bad("'" + tok + "' is not a finite number");
    return v;
  };
  // Splits at `sep`, keeping empty fields ("1,2," has three, the last empty).
  auto split = [](const std::string& s, char sep) {
    std::vector<std::string> parts(1);
    for (char c : s) {
      if (c == sep) {
        parts.emplace_back();
      } else {
        parts.back() += c;
      }
    }
    return parts;
  };
  std::vector<double> out;
  if (spec.empty()) throw bad("empty");
  if (spec.find(':') != std::string::npos) {
    const std::vector<std::string> parts = split(spec, ':');
    if (parts.size() != 3) throw bad("a range needs exactly start:stop:step");
    const double a = num(parts[0]), b = num(parts[1]), st = num(parts[2]);
    if (!(st > 0)) throw bad("step must be > 0");
    if (b < a) throw bad("stop is below start");
    // Mathematica's Range: a, a+st, ... up to b, b included when it lies on the grid.
    const double n = std::floor((b - a) / st + 1e-9);
    if (n > 1e7) throw bad("more than 10 million values");
    for (long i = 0; i <= static_cast<long>(n); ++i) out.push_back(a + i * st);
  } else {
    for (const std::string& p : split(spec, ',')) {
      if (p.empty()) throw bad("an empty value in the list");
      out.push_back(num(p));
    }
  }
  if (out.empty()) throw bad("no values");
  return out;
}

}  // namespace disc
