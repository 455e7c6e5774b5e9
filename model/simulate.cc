#include "model/simulate.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "model/cvode_integrator.h"
#include "model/dynamics.h"
#include "model/rk.h"

namespace disc {

IntegratorKind ParseIntegrator(const std::string& name) {
  if (name == "rk45" || name == "rk") return IntegratorKind::kRungeKutta;
  if (name == "cvode") return IntegratorKind::kCvode;
  throw InvalidArgument("unknown integrator '" + name + "': expected rk45 or cvode");
}

std::string IntegratorName(IntegratorKind k) {
  return k == IntegratorKind::kCvode ? "cvode" : "rk45";
}

void IntegratorOptions::Validate() const {
  auto bad = [](const char* f, double v, const char* rule) {
    throw InvalidArgument(std::string("IntegratorOptions.") + f + " = " + std::to_string(v) + ": " +
                          rule);
  };
  if (!(std::isfinite(rtol) && rtol > 0 && rtol < 1)) bad("rtol", rtol, "must lie in (0, 1)");
  if (!(std::isfinite(atol) && atol > 0)) bad("atol", atol, "must be > 0");
  if (!(std::isfinite(t_max_s) && t_max_s > 0)) bad("t_max_s", t_max_s, "must be > 0");
  if (max_steps < 10) bad("max_steps", static_cast<double>(max_steps), "must be >= 10");
}

Eigen::VectorXd InitialState(const FlightSpec& spec) {
  const LaunchParams& l = spec.launch;
  // Launch frame: the launch direction is +x (MODEL.md §7); the azimuth is applied to outputs.
  const Eigen::Vector3d v0(l.speed_m_s * std::cos(l.beta_rad), l.speed_m_s * std::sin(l.beta_rad),
                           0.0);
  if (spec.formulation == Formulation::kVector) {
    Eigen::Vector3d n;
    if (l.use_normal) {
      // Lab-frame normal into the launch frame: rotate by -azimuth about y.
      n = Eigen::AngleAxisd(-l.azimuth_rad, Eigen::Vector3d::UnitY()) * l.normal.normalized();
    } else if (l.speed_m_s > 0) {
      n = NormalFromAngles(v0, l.alpha0_rad, l.phi0_rad);
    } else {
      throw InvalidArgument(
          "LaunchParams: at speed 0 the angles (alpha0, phi0) are undefined; give a normal");
    }
    Eigen::VectorXd s(9);
    s << 0, l.height_m, 0, v0, n;
    return s;
  }
  Eigen::VectorXd s(8);
  s << l.alpha0_rad, l.phi0_rad, 0, l.height_m, 0, v0;  // MODEL.md §7: phi0 exact
  return s;
}

namespace {

struct Layout {
  int pos, vel;
};

template <typename Rhs>
Layout LayoutOf() {
  return Rhs::kSize == 9 ? Layout{0, 3} : Layout{2, 5};
}

template <typename Rhs>
class FlightRecorder {
 public:
  using State = typename Rhs::State;
  FlightRecorder(const Rhs& rhs, const FlightSpec& spec, FlightResult* out)
      : rhs_(rhs),
        spec_(spec),
        out_(out),
        rot_(Eigen::AngleAxisd(spec.launch.azimuth_rad, Eigen::Vector3d::UnitY())) {}

  Sample MakeSample(double t, const State& s) const {
    const Layout lay = LayoutOf<Rhs>();
    Sample smp;
    smp.t_s = t;
    const Eigen::Vector3d r = s.template segment<3>(lay.pos);
    const Eigen::Vector3d v = s.template segment<3>(lay.vel);
    ForceBreakdown<double> f = rhs_.Forces(s);
    if constexpr (Rhs::kSize == 9) {
      smp.n = f.l_hat;
      if (v.norm() > 0) {
        AnglesFromNormal(v, smp.n, &smp.alpha_rad, &smp.phi_rad);
      }
    } else {
      smp.n = f.l_hat;
      smp.alpha_rad = s[0];
      smp.phi_rad = s[1];
    }
    smp.r = rot_ * r;
    smp.v = rot_ * v;
    smp.n = rot_ * smp.n;
    smp.lift = rot_ * f.lift;
    smp.drag = rot_ * f.drag;
    smp.magnus = rot_ * f.magnus;
    smp.gravity = Eigen::Vector3d(0, -spec_.model.disc.mass_kg * spec_.model.air.g_m_s2, 0);
    return smp;
  }

  void Apex(double t, double y) {
    if (y > out_->apex_height_m) {
      out_->apex_height_m = y;
      out_->apex_time_s = t;
    }
  }

  void Land(double t, const State& s) {
    const Layout lay = LayoutOf<Rhs>();
    out_->landed = true;
    out_->flight_time_s = t;
    const double x = s[lay.pos], z = s[lay.pos + 2];
    out_->range_m = std::hypot(x, z);  // MODEL.md §8: net horizontal distance
    out_->downrange_m = x;
    out_->lateral_m = z;
    const Eigen::Vector3d v = s.template segment<3>(lay.vel);
    out_->landing_velocity = rot_ * v;
    try {
      const Sample smp = MakeSample(t, s);
      out_->landing_alpha_rad = smp.alpha_rad;
      out_->landing_phi_rad = smp.phi_rad;
    } catch (const Error&) {
      // A thesis frame may be undefined exactly at landing; angles stay 0.
    }
  }

 private:
  const Rhs& rhs_;
  const FlightSpec& spec_;
  FlightResult* out_;
  Eigen::Matrix3d rot_;
};

std::vector<double> SampleTimes(const SampleRequest* req, double t_max) {
  std::vector<double> times;
  if (!req) return times;
  if (!req->times_s.empty()) {
    times = req->times_s;
    for (std::size_t i = 1; i < times.size(); ++i) {
      if (!(times[i] > times[i - 1])) {
        throw InvalidArgument("SampleRequest.times_s: times must be strictly increasing");
      }
    }
  } else if (req->dt_s > 0) {
    const long n = static_cast<long>(std::floor(t_max / req->dt_s + 1e-9));
    if (n > 50000000) throw InvalidArgument("SampleRequest.dt_s: too many samples");
    for (long i = 0; i <= n; ++i) times.push_back(i * req->dt_s);
  }
  return times;
}

template <typename Rhs>
void RunRk(const Rhs& rhs, const FlightSpec& spec, const IntegratorOptions& opt,
           const std::vector<double>& times, const SampleRequest* req, FlightResult* out) {
  using State = typename Rhs::State;
  const Layout lay = LayoutOf<Rhs>();
  const State s0 = InitialState(spec);
  FlightRecorder<Rhs> rec(rhs, spec, out);
  std::size_t next = 0;
  while (next < times.size() && times[next] <= 0.0) {
    out->trajectory.push_back(rec.MakeSample(0.0, s0));
    ++next;
  }
  RkOptions ro;
  ro.rtol = opt.rtol;
  ro.atol = opt.atol;
  ro.max_steps = opt.max_steps;
  RkStats st;
  const int iy = lay.pos + 1, ivy = lay.vel + 1;
  if (s0[iy] <= 0 && s0[ivy] <= 0) {  // launched at ground level, downwards: lands at once
    rec.Land(0.0, s0);
    return;
  }
  auto observer = [&](const DenseSegment<double, Rhs::kSize>& seg) {
    const double t1 = seg.t0 + seg.h;
    const double vy0 = seg.r1[ivy], vy1 = vy0 + seg.r2[ivy];
    if (vy0 > 0 && vy1 <= 0) {
      const double ta = LocateRoot(seg, ivy, seg.t0, t1);
      rec.Apex(ta, seg.EvalScalar(iy, ta));
    }
    const double y0 = seg.r1[iy], y1 = y0 + seg.r2[iy];
    double t_land = -1;
    if (y0 > 0 && y1 <= 0) t_land = LocateRoot(seg, iy, seg.t0, t1);
    const double t_stop = t_land >= 0 ? t_land : t1;
    while (next < times.size() && times[next] <= t_stop) {
      out->trajectory.push_back(rec.MakeSample(times[next], seg.Eval(times[next])));
      ++next;
    }
    if (t_land >= 0) {
      const State s = seg.Eval(t_land);
      rec.Land(t_land, s);
      if (req && req->include_landing) out->trajectory.push_back(rec.MakeSample(t_land, s));
      return false;
    }
    return true;
  };
  const double t_end =
      IntegrateDopri5<double, Rhs::kSize>(rhs, 0.0, s0, opt.t_max_s, ro, observer, &st);
  out->steps = st.steps;
  out->rhs_evals = st.rhs_evals;
  if (!out->landed) out->flight_time_s = t_end;
}

template <typename Rhs>
void RunCv(const Rhs& rhs, const FlightSpec& spec, const IntegratorOptions& opt,
           const std::vector<double>& times, const SampleRequest* req, FlightResult* out) {
  using State = typename Rhs::State;
  const Layout lay = LayoutOf<Rhs>();
  const Eigen::VectorXd s0 = InitialState(spec);
  FlightRecorder<Rhs> rec(rhs, spec, out);
  const int iy = lay.pos + 1, ivy = lay.vel + 1;
  if (s0[iy] <= 0 && s0[ivy] <= 0) {
    rec.Land(0.0, State(s0));
    return;
  }
  internal::CvodeCallbacks cb;
  cb.rhs = [&](const double* y, double* ydot) {
    Eigen::Map<State> out_dot(ydot);
    out_dot = rhs(State(Eigen::Map<const State>(y)));
  };
  cb.on_sample = [&](double t, const double* y) {
    out->trajectory.push_back(rec.MakeSample(t, Eigen::Map<const State>(y)));
  };
  cb.on_apex = [&](double t, const double* y) { rec.Apex(t, y[iy]); };
  cb.on_landing = [&](double t, const double* y) {
    const State s = Eigen::Map<const State>(y);
    rec.Land(t, s);
    if (req && req->include_landing) out->trajectory.push_back(rec.MakeSample(t, s));
  };
  const internal::CvodeStats st =
      internal::RunCvode(Rhs::kSize, s0.data(), iy, ivy, opt, times, cb);
  out->steps = st.steps;
  out->rhs_evals = st.rhs_evals;
  if (!out->landed) out->flight_time_s = st.t_end;
}

template <typename Rhs>
void Run(const Rhs& rhs, const FlightSpec& spec, const IntegratorOptions& opt,
         const SampleRequest* req, FlightResult* out) {
  const std::vector<double> times = SampleTimes(req, opt.t_max_s);
  if (opt.kind == IntegratorKind::kCvode) {
    RunCv(rhs, spec, opt, times, req, out);
  } else {
    RunRk(rhs, spec, opt, times, req, out);
  }
}

}  // namespace

FlightResult Simulate(const FlightSpec& spec, const IntegratorOptions& opt,
                      const SampleRequest* samples, bool throw_on_failure) {
  spec.Validate();
  opt.Validate();
  FlightResult out;
  out.apex_height_m = spec.launch.height_m;
  const ModelConstants<double> k = MakeConstants(spec.model);
  try {
    if (spec.formulation == Formulation::kVector) {
      Run(VectorRhs<double>{k}, spec, opt, samples, &out);
    } else {
      Run(ThesisRhs<double>{k, spec.formulation == Formulation::kThesisAtan2}, spec, opt, samples,
          &out);
    }
  } catch (const IntegrationError& e) {
    if (throw_on_failure) throw;
    out.landed = false;
    out.status = e.what();
    return out;
  }
  if (!out.landed) {
    out.status = "no landing within t_max = " + std::to_string(opt.t_max_s) + " s";
  }
  return out;
}

}  // namespace disc
