#include "fitting/fit.h"

#include <ceres/ceres.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <memory>
#include <optional>
#include <sstream>

#include "core/error.h"
#include "core/format.h"
#include "core/parallel.h"
#include "core/robust.h"
#include "fitting/fit_stages.h"
#include "model/dynamics.h"
#include "model/rk.h"

namespace disc {

// ------------------------------------------------------------------------------ names, checks

const char* const kLaunchParameterNames[kNumLaunchParameters] = {
    "C_D", "C_M", "e", "x0", "y0", "z0", "vx0", "vy0", "vz0", "alpha0", "phi0", "spin_hz"};

SpinSense ParseSpinSense(const std::string& name) {
  if (name == "backspin") return SpinSense::kBackspin;
  if (name == "topspin") return SpinSense::kTopspin;
  if (name == "both") return SpinSense::kBoth;
  throw InvalidArgument("spin sense '" + name + "': expected backspin, topspin or both");
}
std::string SpinSenseName(SpinSense s) {
  switch (s) {
    case SpinSense::kBackspin:
      return "backspin";
    case SpinSense::kTopspin:
      return "topspin";
    case SpinSense::kBoth:
      return "both";
  }
  return "?";
}
OrientationMode ParseOrientationMode(const std::string& name) {
  if (name == "auto") return OrientationMode::kAuto;
  if (name == "fit") return OrientationMode::kFit;
  if (name == "fixed") return OrientationMode::kFixed;
  throw InvalidArgument("orientation '" + name + "': expected auto, fit or fixed");
}
std::string OrientationModeName(OrientationMode m) {
  switch (m) {
    case OrientationMode::kAuto:
      return "auto";
    case OrientationMode::kFit:
      return "fit";
    case OrientationMode::kFixed:
      return "fixed";
  }
  return "?";
}
LossKind ParseLossKind(const std::string& name) {
  if (name == "none") return LossKind::kNone;
  if (name == "huber") return LossKind::kHuber;
  if (name == "cauchy") return LossKind::kCauchy;
  if (name == "auto") return LossKind::kAuto;
  throw InvalidArgument("loss '" + name + "': expected auto, none, huber or cauchy");
}
std::string LossKindName(LossKind k) {
  switch (k) {
    case LossKind::kNone:
      return "none";
    case LossKind::kHuber:
      return "huber";
    case LossKind::kCauchy:
      return "cauchy";
    case LossKind::kAuto:
      return "auto";
  }
  return "?";
}

void Track::Validate(std::size_t min_points) const {
  const std::string who = "track " + (name.empty() ? std::string("(unnamed)") : name);
  if (t_s.size() != r_m.size()) {
    throw InvalidArgument(who + ": " + std::to_string(t_s.size()) + " times but " +
                          std::to_string(r_m.size()) + " positions");
  }
  if (t_s.size() < min_points) {
    throw InvalidArgument(who + ": " + std::to_string(t_s.size()) +
                          " points: must be >= " + std::to_string(min_points));
  }
  for (std::size_t i = 0; i < t_s.size(); ++i) {
    if (!std::isfinite(t_s[i]) || !r_m[i].allFinite()) {
      throw InvalidArgument(who + ": sample " + std::to_string(i) + " is not finite");
    }
    if (i > 0 && !(t_s[i] > t_s[i - 1])) {
      throw InvalidArgument(who + ": t_s[" + std::to_string(i) + "] = " + FormatSig(t_s[i]) +
                            ": time must be strictly increasing");
    }
  }
  if (!sigma_m.empty() && sigma_m.size() != t_s.size()) {
    throw InvalidArgument(who + ": " + std::to_string(sigma_m.size()) + " sigma_m values but " +
                          std::to_string(t_s.size()) + " times");
  }
  for (std::size_t i = 0; i < sigma_m.size(); ++i) {
    if (!(std::isfinite(sigma_m[i]) && sigma_m[i] > 0)) {
      throw InvalidArgument(who + ": sigma_m[" + std::to_string(i) +
                            "] = " + FormatSig(sigma_m[i]) + ": must be a finite number > 0");
    }
  }
  const std::pair<const char*, double> morph[] = {
      {"mass_kg", mass_kg}, {"radius_m", radius_m}, {"thickness_m", thickness_m}};
  for (const auto& [key, v] : morph) {
    if (!(v >= 0) || !std::isfinite(v)) {
      throw InvalidArgument(who + ": " + key + " = " + FormatSig(v) +
                            ": must be a finite number > 0 (or 0: the options' morphology)");
    }
  }
  if (!(spin_hz >= 0) || !std::isfinite(spin_hz)) {
    throw InvalidArgument(who + ": spin_hz = " + FormatSig(spin_hz) +
                          ": must be >= 0 (0 = default)");
  }
}

void FitOptions::Validate() const {
  disc.Validate();
  air.Validate();
  auto need = [](bool ok, const std::string& field, double v, const std::string& rule) {
    if (!ok) throw InvalidArgument("FitOptions." + field + " = " + FormatSig(v) + ": " + rule);
  };
  need(std::isfinite(start.c_d) && start.c_d > 0, "start.c_d", start.c_d, "must be > 0");
  need(std::isfinite(start.c_m), "start.c_m", start.c_m, "must be finite");
  need(start.e > 0 && start.e <= 1, "start.e", start.e, "must be in (0, 1]");
  need(std::isfinite(alpha0_rad) && std::abs(alpha0_rad) < kPi / 2, "alpha0_rad", alpha0_rad,
       "must be in (-pi/2, pi/2)");
  need(std::isfinite(phi0_rad), "phi0_rad", phi0_rad, "must be finite");
  need(loss_scale_m > 0 && std::isfinite(loss_scale_m), "loss_scale_m", loss_scale_m,
       "must be > 0");
  need(rtol > 0 && rtol < 1, "rtol", rtol, "must be in (0, 1)");
  need(atol > 0 && std::isfinite(atol), "atol", atol, "must be > 0");
  need(max_iterations >= 1, "max_iterations", max_iterations, "must be >= 1");
  need(num_threads >= 1, "num_threads", num_threads, "must be >= 1");
  need(min_points >= 3, "min_points", static_cast<double>(min_points), "must be >= 3");
  need(max_relative_stderr > 0, "max_relative_stderr", max_relative_stderr, "must be > 0");
  need(rank_tolerance > 0 && rank_tolerance < 1, "rank_tolerance", rank_tolerance,
       "must be in (0, 1)");
}

// ------------------------------------------------------------------------------ the shooting model

namespace {

using fit_internal::NormalFromAnglesT;

// Integrates one track and calls emit(i, position) at each observation time t[i] (t[0] is the
// start). Throws IntegrationError (and InvalidArgument for a zero start velocity).
template <typename T, typename Emit>
void Shoot(Formulation form, const ModelConstants<T>& k, const Vec3T<T>& r0, const Vec3T<T>& v0,
           const T& alpha0, const T& phi0, const std::vector<double>& t, const RkOptions& rk,
           Emit&& emit) {
  const std::size_t n = t.size();
  std::size_t next = 0;
  const double t0 = t.front();
  while (next < n && t[next] <= t0) emit(next++, r0);
  if (next == n) return;
  if (!(ScalarOf(v0.squaredNorm()) > 0)) throw IntegrationError("initial velocity is zero");
  auto run = [&](auto rhs, auto s0, int pos) {
    constexpr int N = decltype(rhs)::kSize;
    auto obs = [&](const DenseSegment<T, N>& seg) {
      const double tend = seg.t0 + seg.h;
      const double slack = 1e-12 * std::max(1.0, std::abs(tend));
      while (next < n && t[next] <= tend + slack) {
        const Vec3T<T> r = seg.template EvalSegment<3>(pos, std::min(t[next], tend));
        emit(next++, r);
      }
      return next < n;
    };
    IntegrateDopri5<T, N>(rhs, t0, s0, t.back(), rk, obs);
  };
  if (form == Formulation::kVector) {
    Eigen::Matrix<T, 9, 1> s;
    s << r0, v0, NormalFromAnglesT<T>(v0, alpha0, phi0);
    run(VectorRhs<T>{k}, s, 0);
  } else {
    Eigen::Matrix<T, 8, 1> s;
    s << alpha0, phi0, r0, v0;  // MODEL.md §2 state layout
    run(ThesisRhs<T>{k, form == Formulation::kThesisAtan2}, s, 2);
  }
  if (next < n) throw IntegrationError("integration stopped before the last observation");
}

// RMS of every given Track::sigma_m over all tracks (points of tracks without sigma_m keep
// weight 1, i.e. count as this sigma); 1 when no track has sigma_m.
double SigmaReference(const std::vector<Track>& tracks) {
  double s2 = 0;
  std::size_t n = 0;
  for (const Track& t : tracks) {
    for (double s : t.sigma_m) s2 += s * s;
    n += t.sigma_m.size();
  }
  return n > 0 ? std::sqrt(s2 / static_cast<double>(n)) : 1.0;
}

// The robust loss per point, exactly: the point's residual vector d (its norm squared s) is
// returned as f(s) d with f = sqrt(rho(s) / s), so that the sum of squares the solver minimises
// is sum rho(s_i), the M-estimate, in one solve (no reweighting rounds). Huber: rho(s) = s for
// s <= k^2, 2 k sqrt(s) - k^2 beyond; Cauchy: rho(s) = k^2 log(1 + s / k^2). f is 1 at s = 0
// and continuously differentiable (at s = k^2 too, for Huber).
template <typename T>
T RobustFactor(const T& s, double k, bool cauchy) {
  using std::log;
  using std::sqrt;
  const double k2 = k * k;
  if (cauchy) {
    const T x = s / k2;
    if (ScalarOf(x) < 1e-12) return T(1.0) - x / 4.0;
    return sqrt(log(T(1.0) + x) / x);
  }
  if (ScalarOf(s) <= k2) return T(1.0);
  return sqrt((T(2.0 * k) * sqrt(s) - T(k2)) / s);
}

struct ShootingResidual {
  const Track* track;
  double loss_scale_m;  // > 0: robust loss at this scale (TrackSetup::loss_scale_m)
  bool cauchy;          // the loss is Cauchy's, else Huber's
  double sigma_ref;     // Track::sigma_m is divided by it (see fit.h)
  int dims;
  Formulation form;
  double mass, radius, thickness, rho, g;
  RkOptions rk;

  // Parameter blocks: C_D, C_M, e (1 each), initial state [x y z vx vy vz] (6),
  // orientation [alpha0 phi0] (2), spin in Hz (1).
  template <typename T>
  bool operator()(const T* c_d, const T* c_m, const T* e, const T* x0, const T* orient,
                  const T* spin, T* residuals) const {
    const ModelConstants<T> k{mass, radius, thickness, 2.0 * kPi * spin[0], c_d[0], c_m[0],
                              e[0], rho,    g};
    const Vec3T<T> r0(x0[0], x0[1], x0[2]), v0(x0[3], x0[4], x0[5]);
    try {
      Shoot<T>(form, k, r0, v0, orient[0], orient[1], track->t_s, rk,
               [&](std::size_t i, const Vec3T<T>& p) {
                 const double w = track->sigma_m.empty() ? 1.0 : sigma_ref / track->sigma_m[i];
                 T* r = residuals + dims * i;
                 T s2(0.0);
                 for (int d = 0; d < dims; ++d) {
                   r[d] = T(w) * (p[d] - T(track->r_m[i][d]));
                   s2 += r[d] * r[d];
                 }
                 if (loss_scale_m > 0) {
                   const T f = RobustFactor(s2, loss_scale_m, cauchy);
                   for (int d = 0; d < dims; ++d) r[d] *= f;
                 }
               });
    } catch (const Error&) {
      return false;  // Ceres treats the point as infeasible and shrinks the step
    }
    for (std::size_t i = 0; i < dims * track->t_s.size(); ++i) {
      if (!std::isfinite(ScalarOf(residuals[i]))) return false;
    }
    return true;
  }
};

using AutoDiffShooting =
    ceres::AutoDiffCostFunction<ShootingResidual, ceres::DYNAMIC, 1, 1, 1, 6, 2, 1>;
using NumericShooting = ceres::NumericDiffCostFunction<ShootingResidual, ceres::CENTRAL,
                                                       ceres::DYNAMIC, 1, 1, 1, 6, 2, 1>;

// Ends a solve once C_M has sat on its bound 0 for two accepted steps (RunPrefit).
class CmBoundCallback : public ceres::IterationCallback {
 public:
  explicit CmBoundCallback(const double* c_m) : c_m_(c_m) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary& it) override {
    if (!it.step_is_successful) return ceres::SOLVER_CONTINUE;
    run_ = *c_m_ == 0.0 ? run_ + 1 : 0;
    if (run_ >= 2) {
      hit_ = true;
      return ceres::SOLVER_TERMINATE_SUCCESSFULLY;
    }
    return ceres::SOLVER_CONTINUE;
  }
  bool hit() const { return hit_; }

 private:
  const double* c_m_;
  int run_ = 0;
  bool hit_ = false;
};

// Ends a solve when FitOptions::keep_going says so.
class KeepGoingCallback : public ceres::IterationCallback {
 public:
  explicit KeepGoingCallback(const std::function<bool()>& f) : f_(f) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary&) override {
    if (f_ && !f_()) stopped_ = true;
    return stopped_ ? ceres::SOLVER_ABORT : ceres::SOLVER_CONTINUE;
  }
  bool stopped() const { return stopped_; }

 private:
  const std::function<bool()>& f_;
  bool stopped_ = false;
};

RkOptions MakeRk(const FitOptions& o) {
  RkOptions rk;
  rk.rtol = o.rtol;
  rk.atol = o.atol;
  rk.max_steps = 100000;
  return rk;
}

using fit_internal::Params;
using fit_internal::TrackSetup;

struct Column {
  int block_kind;  // 0..2 coefficient, 3 state, 4 orientation, 5 spin
  int track;       // -1 for coefficients
  std::string name;
};

const char* kCoefNames[3] = {"C_D", "C_M", "e"};

class FitProblem {
 public:
  FitProblem(const std::vector<Track>& tracks, const FitOptions& o, Params* p,
             const std::vector<TrackSetup>& setup, const std::array<bool, 3>& coef_free,
             const std::vector<std::vector<double>>* = nullptr)
      : tracks_(tracks), o_(o), p_(p), setup_(setup), coef_free_(coef_free) {
    ceres::Problem::Options po;
    po.manifold_ownership = ceres::TAKE_OWNERSHIP;
    problem_ = std::make_unique<ceres::Problem>(po);
    for (const Track& t : tracks) disc_.push_back(OptionsForTrack(o, t).disc);
    for (std::size_t i = 0; i < tracks.size(); ++i) AddTrack(i);
    for (int c = 0; c < 3; ++c) {
      if (!coef_free_[c]) problem_->SetParameterBlockConstant(p_->coef(c));
    }
    if (coef_free_[0]) problem_->SetParameterLowerBound(&p_->c_d, 0, 1e-9);  // C_D > 0
    // C_M >= 0: its direction is the spin sense's (n x v); a fit that wants the other direction
    // is the other sense (FitTracks tries it).
    if (coef_free_[1]) problem_->SetParameterLowerBound(&p_->c_m, 0, 0.0);
    if (coef_free_[2]) {
      problem_->SetParameterLowerBound(&p_->e, 0, 1e-3);  // 0 < e <= 1
      problem_->SetParameterUpperBound(&p_->e, 0, 1.0);
    }
    BuildColumns();
  }

  ceres::Solver::Summary Solve(double function_tolerance, bool stop_at_cm_bound = false) {
    ceres::Solver::Options so;
    so.minimizer_type = ceres::TRUST_REGION;
    so.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
    so.linear_solver_type = tracks_.size() <= 3 ? ceres::DENSE_QR : ceres::SPARSE_NORMAL_CHOLESKY;
    so.max_num_iterations = o_.max_iterations;
    so.function_tolerance = function_tolerance;
    so.parameter_tolerance = 1e-10;
    so.gradient_tolerance = 1e-14;
    so.num_threads = o_.num_threads;
    so.logging_type = ceres::SILENT;
    so.minimizer_progress_to_stdout = false;
    KeepGoingCallback keep_going(o_.keep_going);
    if (o_.keep_going) so.callbacks.push_back(&keep_going);
    CmBoundCallback cm_bound(&p_->c_m);
    if (stop_at_cm_bound && coef_free_[1]) {
      so.update_state_every_iteration = true;
      so.callbacks.push_back(&cm_bound);
    }
    ceres::Solver::Summary summary;
    ceres::Solve(so, problem_.get(), &summary);
    if (keep_going.stopped()) throw FitError("fit interrupted");
    cm_bound_hit_ = cm_bound.hit();
    return summary;
  }
  bool cm_bound_hit() const { return cm_bound_hit_; }

  // d cost / d C_M at the current parameters (C_M must be free in this problem).
  double CmGradient() {
    ceres::Problem::EvaluateOptions eo;
    eo.parameter_blocks = {&p_->c_m};
    eo.num_threads = o_.num_threads;
    double cost = 0;
    std::vector<double> g;
    if (!problem_->Evaluate(eo, &cost, nullptr, &g, nullptr) || g.size() != 1) return 0;
    return g[0];
  }

  // J^T J of the Jacobian (weighted, tangent space) of the free parameters, in `columns()`
  // order, accumulated from the sparse Jacobian (each row touches one track's few columns).
  bool NormalMatrix(Eigen::MatrixXd* jtj) {
    ceres::Problem::EvaluateOptions eo;
    eo.parameter_blocks = free_blocks_;
    eo.num_threads = o_.num_threads;
    ceres::CRSMatrix crs;
    double cost = 0;
    if (!problem_->Evaluate(eo, &cost, nullptr, nullptr, &crs)) return false;
    if (crs.num_cols != static_cast<int>(columns_.size())) return false;
    jtj->setZero(crs.num_cols, crs.num_cols);
    for (int r = 0; r < crs.num_rows; ++r) {
      for (int a = crs.rows[r]; a < crs.rows[r + 1]; ++a) {
        for (int b = crs.rows[r]; b < crs.rows[r + 1]; ++b) {
          (*jtj)(crs.cols[a], crs.cols[b]) += crs.values[a] * crs.values[b];
        }
      }
    }
    return true;
  }

  double Cost() {
    double cost = 0;
    ceres::Problem::EvaluateOptions eo;
    eo.num_threads = o_.num_threads;
    problem_->Evaluate(eo, &cost, nullptr, nullptr, nullptr);
    return cost;
  }

  // Covariance of the free coefficients (unscaled, i.e. (J^T J)^-1 blocks) and spin variances.
  // Returns false when Ceres reports the problem rank deficient.
  bool CeresCovariance(Eigen::MatrixXd* cov, std::vector<double>* spin_var) {
    ceres::Covariance::Options co;
    co.algorithm_type = ceres::SPARSE_QR;
    co.num_threads = o_.num_threads;
    ceres::Covariance covariance(co);
    std::vector<const double*> blocks;
    for (int c = 0; c < 3; ++c) {
      if (coef_free_[c]) blocks.push_back(p_->coef(c));
    }
    for (std::size_t i = 0; i < p_->spin.size(); ++i) {
      if (setup_[i].spin_fitted) blocks.push_back(&p_->spin[i]);
    }
    std::vector<std::pair<const double*, const double*>> pairs;
    for (std::size_t a = 0; a < blocks.size(); ++a) {
      for (std::size_t b = a; b < blocks.size(); ++b) pairs.emplace_back(blocks[a], blocks[b]);
    }
    if (pairs.empty()) return true;
    if (!covariance.Compute(pairs, problem_.get())) return false;
    int nc = 0;
    for (int c = 0; c < 3; ++c) nc += coef_free_[c];
    cov->setZero(nc, nc);
    for (int a = 0; a < nc; ++a) {
      for (int b = 0; b < nc; ++b) {
        double v = 0;
        covariance.GetCovarianceBlock(blocks[a], blocks[b], &v);
        (*cov)(a, b) = v;
      }
    }
    spin_var->assign(p_->spin.size(), -1);
    for (std::size_t i = 0; i < p_->spin.size(); ++i) {
      if (setup_[i].spin_fitted) {
        double v = 0;
        covariance.GetCovarianceBlock(&p_->spin[i], &p_->spin[i], &v);
        (*spin_var)[i] = v;
      }
    }
    return true;
  }

  const std::vector<Column>& columns() const { return columns_; }
  std::size_t num_residuals() const {
    std::size_t m = 0;
    for (const Track& t : tracks_) m += (t.has_z ? 3 : 2) * t.t_s.size();
    return m;
  }

 private:
  void AddTrack(std::size_t i) {
    const Track& t = tracks_[i];
    const int dims = t.has_z ? 3 : 2;
    auto* f = new ShootingResidual{&t,
                                   setup_[i].loss_scale_m,
                                   setup_[i].cauchy,
                                   SigmaReference(tracks_),
                                   dims,
                                   o_.formulation,
                                   disc_[i].mass_kg,
                                   disc_[i].radius_m,
                                   disc_[i].thickness_m,
                                   o_.air.rho_kg_m3,
                                   o_.air.g_m_s2,
                                   MakeRk(o_)};
    const int m = dims * static_cast<int>(t.t_s.size());
    ceres::CostFunction* cf = nullptr;
    if (o_.numeric_jacobian) {
      cf = new NumericShooting(f, ceres::TAKE_OWNERSHIP, m);
    } else {
      cf = new AutoDiffShooting(f, m);
    }
    // No Ceres loss here: a loss on this block would act on the whole track's squared norm, not
    // on single points; the robust loss is applied per point by reweighting (FitTracks).
    problem_->AddResidualBlock(cf, nullptr, &p_->c_d, &p_->c_m, &p_->e, p_->x0[i].data(),
                               p_->orient[i].data(), &p_->spin[i]);
    if (!t.has_z) {
      // 2-D: the flight stays in the camera plane (z0 = vz0 = 0, planar orientation).
      problem_->SetManifold(p_->x0[i].data(), new ceres::SubsetManifold(6, {2, 5}));
    }
    if (setup_[i].bounded) {
      for (int k = 0; k < 6; ++k) {
        if (!t.has_z && (k == 2 || k == 5)) continue;
        problem_->SetParameterLowerBound(p_->x0[i].data(), k, setup_[i].lower[k]);
        problem_->SetParameterUpperBound(p_->x0[i].data(), k, setup_[i].upper[k]);
      }
    }
    if (!setup_[i].orientation_fitted) problem_->SetParameterBlockConstant(p_->orient[i].data());
    if (!setup_[i].spin_fitted) {
      problem_->SetParameterBlockConstant(&p_->spin[i]);
    } else {
      problem_->SetParameterLowerBound(&p_->spin[i], 0, 1.0);
    }
  }

  void BuildColumns() {
    for (int c = 0; c < 3; ++c) {
      if (coef_free_[c]) {
        free_blocks_.push_back(p_->coef(c));
        columns_.push_back({c, -1, kCoefNames[c]});
      }
    }
    for (std::size_t i = 0; i < tracks_.size(); ++i) {
      const std::string tn = "track " + std::to_string(i + 1) + " ";
      free_blocks_.push_back(p_->x0[i].data());
      const char* sn[6] = {"x0", "y0", "z0", "vx0", "vy0", "vz0"};
      for (int k = 0; k < 6; ++k) {
        if (!tracks_[i].has_z && (k == 2 || k == 5)) continue;
        columns_.push_back({3, static_cast<int>(i), tn + sn[k]});
      }
      if (setup_[i].orientation_fitted) {
        free_blocks_.push_back(p_->orient[i].data());
        columns_.push_back({4, static_cast<int>(i), tn + "alpha0"});
        columns_.push_back({4, static_cast<int>(i), tn + "phi0"});
      }
      if (setup_[i].spin_fitted) {
        free_blocks_.push_back(&p_->spin[i]);
        columns_.push_back({5, static_cast<int>(i), tn + "spin"});
      }
    }
  }

  const std::vector<Track>& tracks_;
  const FitOptions& o_;
  std::vector<DiscParams> disc_;  // each track's morphology (OptionsForTrack)
  Params* p_;
  std::vector<TrackSetup> setup_;
  std::array<bool, 3> coef_free_;
  std::unique_ptr<ceres::Problem> problem_;
  std::vector<double*> free_blocks_;
  std::vector<Column> columns_;
  bool cm_bound_hit_ = false;
};

// Per track, the covariance of [C_D, C_M, e, x0 .. vz0, alpha0, phi0, spin] (TrackFit::
// launch_covariance) from jtj_pinv, the pseudo-inverse of J^T J (JacobianAnalysis::PseudoInverse),
// scaled by sigma2; held parameters get zero rows and columns.
std::vector<Eigen::MatrixXd> LaunchCovariances(const std::vector<Column>& cols,
                                               const Eigen::MatrixXd& jtj_pinv, double sigma2,
                                               std::size_t num_tracks) {
  const Eigen::MatrixXd pinv = jtj_pinv * sigma2;
  // Launch index of each column, and the coefficient columns.
  std::vector<int> index(cols.size(), -1);
  std::vector<int> state_count(num_tracks, 0);
  std::vector<int> orient_count(num_tracks, 0);
  std::vector<std::size_t> coef_cols;
  for (std::size_t c = 0; c < cols.size(); ++c) {
    const Column& col = cols[c];
    if (col.block_kind <= 2) {
      index[c] = col.block_kind;
      coef_cols.push_back(c);
    } else if (col.block_kind == 3) {
      index[c] = 3 + state_count[col.track]++;  // corrected below for 2-D tracks
    } else if (col.block_kind == 4) {
      index[c] = 9 + orient_count[col.track]++;
    } else {
      index[c] = 11;
    }
  }
  // A 2-D track has four state columns: x0 y0 vx0 vy0.
  const int planar[4] = {3, 4, 6, 7};
  for (std::size_t c = 0; c < cols.size(); ++c) {
    if (cols[c].block_kind == 3 && state_count[cols[c].track] == 4) {
      index[c] = planar[index[c] - 3];
    }
  }
  std::vector<Eigen::MatrixXd> out(
      num_tracks, Eigen::MatrixXd::Zero(kNumLaunchParameters, kNumLaunchParameters));
  for (std::size_t i = 0; i < num_tracks; ++i) {
    std::vector<std::size_t> mine = coef_cols;
    for (std::size_t c = 0; c < cols.size(); ++c) {
      if (cols[c].block_kind > 2 && cols[c].track == static_cast<int>(i)) mine.push_back(c);
    }
    for (std::size_t a : mine) {
      for (std::size_t b : mine) out[i](index[a], index[b]) = pinv(a, b);
    }
  }
  return out;
}

double SenseSign(SpinSense s) { return s == SpinSense::kTopspin ? -1.0 : 1.0; }

// Per column: -1 for a coefficient, else its track (AnalyzeScaledJacobian's arrow blocks).
std::vector<int> ColumnTracks(const std::vector<Column>& cols) {
  std::vector<int> t(cols.size());
  for (std::size_t c = 0; c < cols.size(); ++c) t[c] = cols[c].block_kind <= 2 ? -1 : cols[c].track;
  return t;
}

BallisticOptions BallisticOpts(const FitOptions& o, double spin_axis_sign) {
  BallisticOptions b;
  b.g_m_s2 = o.air.g_m_s2;
  b.spin_axis_sign = spin_axis_sign;
  return b;
}

double StartPhi(const FitOptions& o, SpinSense s) {
  if (o.phi0_given) return o.phi0_rad;
  return (s == SpinSense::kTopspin ? 90.0 : 270.0) * kDegToRad;  // MODEL.md §2
}

void InitTrackParams(const Track& t, const BallisticEstimate& b, const FitOptions& o,
                     const TrackSetup& setup, std::array<double, 6>* x0,
                     std::array<double, 2>* orient, double* spin) {
  for (int d = 0; d < 3; ++d) {
    (*x0)[d] = b.r0[d];
    (*x0)[3 + d] = b.v0[d];
  }
  if (!t.has_z) (*x0)[2] = (*x0)[5] = 0.0;
  double alpha = o.alpha0_rad;
  // Fitting from exactly 0 would start on the kink of |sin alpha| in the drag area (MODEL.md
  // §14.2); start at the notebooks' 0.1° instead (MODEL.md §7).
  if (setup.orientation_fitted && alpha == 0.0) alpha = 0.1 * kDegToRad;
  (*orient)[0] = alpha;
  (*orient)[1] = StartPhi(o, setup.sense);
  *spin = t.spin_hz > 0 ? t.spin_hz : o.disc.spin_hz;
}

}  // namespace

std::vector<Eigen::Vector3d> PredictTrack(const FitOptions& options, const Coefficients& coef,
                                          double spin_hz, const Eigen::Vector3d& r0,
                                          const Eigen::Vector3d& v0, double alpha0_rad,
                                          double phi0_rad, const std::vector<double>& t_s) {
  if (t_s.empty()) return {};
  ModelParams mp;
  mp.disc = options.disc;
  mp.disc.spin_hz = spin_hz;
  mp.coef = coef;
  mp.air = options.air;
  const ModelConstants<double> k = MakeConstants<double>(mp);
  std::vector<Eigen::Vector3d> out(t_s.size(), Eigen::Vector3d::Zero());
  Shoot<double>(options.formulation, k, r0, v0, alpha0_rad, phi0_rad, t_s, MakeRk(options),
                [&](std::size_t i, const Vec3T<double>& p) { out[i] = p; });
  return out;
}

// ------------------------------------------------------------------------------ the fit

namespace {

struct Outcome {
  ceres::Solver::Summary summary;
  double seconds = 0;
  bool cm_bound_hit = false;      // stopped with C_M at its bound 0 (stop_at_cm_bound)
  double inlier_ss = 0;           // sum of squared residual coordinates over the inliers
  std::size_t inlier_coords = 0;  // their number of coordinates
};

// Robust-loss weight of one point with residual norm r (Huber or Cauchy, scale k): the IRLS
// weight rho'(r^2), so that the weighted least-squares fixed point is the M-estimate.
double LossWeight(LossKind kind, double r, double k) {
  switch (kind) {
    case LossKind::kHuber:
      return r <= k ? 1.0 : k / r;
    case LossKind::kCauchy:
      return 1.0 / (1.0 + (r / k) * (r / k));
    case LossKind::kNone:
    case LossKind::kAuto:  // resolved to Cauchy per track (TrackSetup::loss_scale_m)
      break;
  }
  return 1.0;
}

// Relative cost change at which a solve stops: the fits that give the results stop at 1e-10.
// The pre-fits, whose costs only decide between starts, spin senses and orientation setups, stop
// once an iteration changes chi^2 = 2 cost / sigma^2 by less than about 0.01: at a cost of
// m sigma^2 / 2 for m residual coordinates that is a relative change of 0.01 / m (between 1e-10
// and 1e-5). Their linear tails (slowly determined directions, and a trust region that shrinks
// while the model overpredicts the decrease) otherwise take dozens of iterations more: 90 -> 49
// for a coaster track's spin-sense trial, 67 -> 53 for its orientation pre-fit. The formulation
// check, whose coefficient difference enters a standard error in quadrature, stops at 1e-7 (the
// coefficients to sqrt(1e-7 m) standard errors, 0.04 for a joint fit of 50 seed tracks).
constexpr double kFunctionTolerance = 1e-10, kCheckFunctionTolerance = 1e-7;
double PrefitTolerance(double coordinates) {
  return std::clamp(0.01 / std::max(coordinates, 1.0), kFunctionTolerance, 1e-5);
}

// Residual coordinates of the tracks (2 per point in the camera plane, 3 in 3-D).
double Coordinates(const std::vector<Track>& tracks) {
  double m = 0;
  for (const Track& t : tracks) m += (t.has_z ? 3.0 : 2.0) * static_cast<double>(t.t_s.size());
  return m;
}

// The options of a pre-fit: the integrator at rtol 1e-7 and atol 1e-9 m when the fit's own are
// tighter. Its global error then stays near a micrometre over a flight of metres, about 2 % of a
// seed track's 50 um noise (a chi^2 change of order 0.1, alike for the fits it compares), and the
// Dormand-Prince steps drop by (10)^(1/5) ~ 1.6 from the default 1e-8.
FitOptions PrefitOptions(const FitOptions& o) {
  FitOptions p = o;
  p.rtol = std::max(o.rtol, 1e-7);
  p.atol = std::max(o.atol, 1e-9);
  return p;
}

// Solves once (the robust loss is exact in the residuals, RobustFactor), then records each
// point's robust-loss weight rho'(s) at the solution (its square root in *sqrt_w), and the sum of
// squared residual coordinates and their count over the inliers (weight >= 0.5; all points
// without a loss), from which the residual variance is estimated (Outcome). It stops at
// a relative cost change of function_tolerance (above).
Outcome RunSolve(const std::vector<Track>& tracks, const FitOptions& o, Params* p,
                 const std::vector<TrackSetup>& setup, const std::array<bool, 3>& free,
                 std::unique_ptr<FitProblem>* keep,
                 std::vector<std::vector<double>>* sqrt_w = nullptr,
                 double function_tolerance = kFunctionTolerance, bool stop_at_cm_bound = false) {
  const auto t0 = std::chrono::steady_clock::now();
  Outcome out;
  std::vector<std::vector<double>> local;
  if (!sqrt_w) sqrt_w = &local;
  sqrt_w->resize(tracks.size());
  for (std::size_t i = 0; i < tracks.size(); ++i) (*sqrt_w)[i].assign(tracks[i].t_s.size(), 1.0);
  // Start values inside the bounds (Ceres refuses an infeasible start).
  if (free[1] && !(p->c_m >= 0)) p->c_m = 1e-3;
  for (std::size_t i = 0; i < tracks.size(); ++i) {
    if (!setup[i].bounded) continue;
    for (int k = 0; k < 6; ++k) {
      p->x0[i][k] = std::clamp(p->x0[i][k], setup[i].lower[k], setup[i].upper[k]);
    }
  }
  auto fp = std::make_unique<FitProblem>(tracks, o, p, setup, free);
  out.summary = fp->Solve(function_tolerance, stop_at_cm_bound);
  out.cm_bound_hit = fp->cm_bound_hit();
  const double sigma_ref = SigmaReference(tracks);
  const Coefficients coef{p->c_d, p->c_m, p->e};
  for (std::size_t i = 0; i < tracks.size() && std::isfinite(out.summary.final_cost); ++i) {
    const Track& t = tracks[i];
    std::vector<Eigen::Vector3d> pred;
    try {
      pred = PredictTrack(OptionsForTrack(o, t), coef, p->spin[i],
                          Eigen::Vector3d(p->x0[i][0], p->x0[i][1], p->x0[i][2]),
                          Eigen::Vector3d(p->x0[i][3], p->x0[i][4], p->x0[i][5]), p->orient[i][0],
                          p->orient[i][1], t.t_s);
    } catch (const Error&) {
      continue;
    }
    for (std::size_t k = 0; k < t.t_s.size(); ++k) {
      Eigen::Vector3d d = pred[k] - t.r_m[k];
      if (!t.has_z) d.z() = 0;
      if (!t.sigma_m.empty()) d *= sigma_ref / t.sigma_m[k];
      const LossKind kind = setup[i].cauchy ? LossKind::kCauchy : LossKind::kHuber;
      const double w =
          setup[i].loss_scale_m > 0 ? LossWeight(kind, d.norm(), setup[i].loss_scale_m) : 1.0;
      (*sqrt_w)[i][k] = std::sqrt(w);
      if (w >= 0.5) {
        out.inlier_ss += d.squaredNorm();
        out.inlier_coords += t.has_z ? 3 : 2;
      }
    }
  }
  for (auto& q : p->orient) fit_internal::WrapOrientation(&q[0], &q[1]);
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (keep) *keep = std::move(fp);
  return out;
}

// A pre-fit: RunSolve with PrefitOptions, C_M's bound 0 handled as an active set. Ceres projects
// a step that crosses a bound back onto it, while its trust region is judged by the decrease the
// unprojected step predicts; with C_M pressed against 0 (a track fitted with the spin sense its
// Magnus push opposes) the step quality stays low, the region shrinks and the solve crawls. So
// once C_M has sat at 0 for two iterations the solve stops there and goes on with C_M held at 0,
// and if the cost then falls with C_M after all (d cost / d C_M < 0, the bound not active), one
// more solve with C_M free follows. Measured on bench_fitting's 50 3-D tracks, the spin-sense
// trials of the other sense: 1555 -> 549 iterations, every trial ending at the same or a lower
// cost (0.93x on average, down to 0.2x: the crawl had stopped short of the optimum).
Outcome RunPrefit(const std::vector<Track>& tracks, const FitOptions& o, Params* p,
                  const std::vector<TrackSetup>& setup, const std::array<bool, 3>& free,
                  double function_tolerance) {
  const FitOptions po = PrefitOptions(o);
  Outcome out = RunSolve(tracks, po, p, setup, free, nullptr, nullptr, function_tolerance,
                         /*stop_at_cm_bound=*/true);
  if (!out.cm_bound_hit) return out;
  std::array<bool, 3> held = free;
  held[1] = false;
  p->c_m = 0;
  out = RunSolve(tracks, po, p, setup, held, nullptr, nullptr, function_tolerance);
  FitProblem with_cm(tracks, po, p, setup, free);
  if (with_cm.CmGradient() < 0) {
    out = RunSolve(tracks, po, p, setup, free, nullptr, nullptr, function_tolerance);
  }
  return out;
}

// Residual variance per coordinate at a solve's optimum with np free parameters: over the
// inliers when a robust loss acts (the down-weighted points would inflate 2 cost / (m - p)),
// else 2 cost / (m - p).
double ResidualVariance(const Outcome& out, std::size_t m, std::size_t np, bool robust) {
  if (robust && out.inlier_coords > np) {
    return out.inlier_ss / static_cast<double>(out.inlier_coords - np);
  }
  return m > np ? 2.0 * out.summary.final_cost / static_cast<double>(m - np) : 0.0;
}

bool AnyRobust(const std::vector<TrackSetup>& setup) {
  for (const TrackSetup& su : setup) {
    if (su.loss_scale_m > 0) return true;
  }
  return false;
}

bool Converged(const ceres::Solver::Summary& s) {
  return s.termination_type == ceres::CONVERGENCE && std::isfinite(s.final_cost);
}

}  // namespace

// ------------------------------------------------------------------------------ the stages

// C = 2 m k / (rho A) with the edge-on area (ballistic/ballistic.h).
double BallisticCoefficient(double k_per_m, const FitOptions& o) {
  return CoefficientFromBallistic(k_per_m, o.disc.mass_kg,
                                  EdgeOnArea(o.disc.radius_m, o.disc.thickness_m), o.air.rho_kg_m3);
}

namespace {

// The 95 % interval of a coefficient bounded below by 0 (C_D, C_M, e) from its value and standard
// error (delta method), so that it stays inside the bounds: for C_D and C_M that of the logarithm;
// for e (upper_one) the envelope of the intervals of log e and of 1/e (in which the induced drag
// pi^2 sin^2(alpha) / e is linear): the lower end of the first, the upper end of the second, at
// most 1. On the test bed (bench_fit_testbed 10 - 2 16, 222 reliable fits of e) the log interval
// held the truth in 204, the 1/e one in 209 (better below the truth, worse near e = 1), the
// envelope in 213. Equal to value +- 1.96 stderr to first order in the relative error.
void SetBoundedInterval(CoefficientEstimate* e, bool upper_one) {
  constexpr double kZ = 1.959963984540054;
  if (upper_one && e->value > 0) {
    const double k = 1.0 / e->value, sk = e->std_error / (e->value * e->value);
    e->ci95_low = e->value * std::exp(-kZ * e->std_error / e->value);
    e->ci95_high = k - kZ * sk > 1.0 ? 1.0 / (k - kZ * sk) : 1.0;
    return;
  }
  if (e->value > 0) {
    const double rel = e->std_error / e->value;
    e->ci95_low = e->value * std::exp(-kZ * rel);
    e->ci95_high = e->value * std::exp(kZ * rel);
  } else {
    e->ci95_low = 0;
    e->ci95_high = kZ * e->std_error;
  }
  if (upper_one) e->ci95_high = std::min(e->ci95_high, 1.0);
}

}  // namespace

// fitting/fit_stages.h. Inside each stage, references to the state carry the names the code had
// as one function (res, ball, setup, p, free, ...).
namespace fit_internal {

namespace {

// The fast path of AnalyzeScaledJacobian (fit_stages.h): the inverse of the column-scaled arrow
// matrix `a`, or an empty matrix when `a` is not an arrow of column_track's blocks or the inverse
// does not certify cond(a) <= kCertifiedCondition. With the coefficients' columns first (k of
// them) and each track's block D_i coupled to them by B_i (k x m_i), W_i = D_i^-1 B_i^T and the
// Schur complement S = C - sum B_i W_i:
//   a^-1 = [ S^-1          -S^-1 W^T                  ]
//          [ -W S^-1       blockdiag(D_i^-1) + W S^-1 W^T ],  W = the W_i stacked.
Eigen::MatrixXd CertifiedArrowInverse(const Eigen::MatrixXd& a,
                                      const std::vector<int>& column_track) {
  const int n = static_cast<int>(a.rows());
  if (n == 0 || static_cast<int>(column_track.size()) != n) return {};
  std::vector<int> shared;
  std::vector<std::vector<int>> blocks;  // columns per track, in the tracks' first-seen order
  std::vector<int> block_of(n, -1);
  {
    std::vector<int> track_block;
    for (int c = 0; c < n; ++c) {
      const int t = column_track[c];
      if (t < 0) {
        shared.push_back(c);
        continue;
      }
      if (t >= static_cast<int>(track_block.size())) track_block.resize(t + 1, -1);
      if (track_block[t] < 0) {
        track_block[t] = static_cast<int>(blocks.size());
        blocks.emplace_back();
      }
      block_of[c] = track_block[t];
      blocks[track_block[t]].push_back(c);
    }
  }
  // An arrow: no two tracks' columns coupled.
  for (int r = 0; r < n; ++r) {
    if (block_of[r] < 0) continue;
    for (int c = 0; c < n; ++c) {
      if (block_of[c] >= 0 && block_of[c] != block_of[r] && a(r, c) != 0.0) return {};
    }
  }
  const int k = static_cast<int>(shared.size());
  std::vector<int> order = shared;  // the permuted order: coefficients, then track by track
  Eigen::MatrixXd s = a(shared, shared);
  Eigen::MatrixXd w(n - k, k);  // the W_i stacked
  Eigen::MatrixXd lower = Eigen::MatrixXd::Zero(n - k, n - k);
  int row = 0;
  for (const std::vector<int>& cols : blocks) {
    const int m = static_cast<int>(cols.size());
    const Eigen::LLT<Eigen::MatrixXd> llt(a(cols, cols));
    if (llt.info() != Eigen::Success) return {};
    lower.block(row, row, m, m) = llt.solve(Eigen::MatrixXd::Identity(m, m));
    if (k > 0) {
      const Eigen::MatrixXd b = a(shared, cols);
      w.middleRows(row, m) = llt.solve(b.transpose());
      s.noalias() -= b * w.middleRows(row, m);
    }
    order.insert(order.end(), cols.begin(), cols.end());
    row += m;
  }
  Eigen::MatrixXd permuted(n, n);
  if (k > 0) {
    const Eigen::LLT<Eigen::MatrixXd> llt_s(s);
    if (llt_s.info() != Eigen::Success) return {};
    const Eigen::MatrixXd s_inv = llt_s.solve(Eigen::MatrixXd::Identity(k, k));
    const Eigen::MatrixXd g = -w * s_inv;  // the lower-left block
    lower.noalias() -= g * w.transpose();
    permuted.topLeftCorner(k, k) = s_inv;
    permuted.bottomLeftCorner(n - k, k) = g;
    permuted.topRightCorner(k, n - k) = g.transpose();
  }
  permuted.bottomRightCorner(n - k, n - k) = lower;
  Eigen::MatrixXd inv(n, n);
  inv(order, order) = permuted;
  // lambda_max(a) <= ||a||_inf; a positive definite, so lambda_max(a^-1) = 1 / lambda_min(a) <=
  // min(trace a^-1, ||a^-1||_inf).
  const double norm_a = a.cwiseAbs().rowwise().sum().maxCoeff();
  const double norm_inv = std::min(inv.trace(), inv.cwiseAbs().rowwise().sum().maxCoeff());
  if (!inv.allFinite() || !(norm_a * norm_inv <= kCertifiedCondition)) return {};
  return inv;
}

}  // namespace

JacobianAnalysis AnalyzeScaledJacobian(const Eigen::MatrixXd& jtj, double rank_tolerance,
                                       const std::vector<int>& column_track) {
  JacobianAnalysis a;
  a.norms = jtj.diagonal().cwiseMax(0.0).cwiseSqrt();
  a.inv_norms = a.norms.unaryExpr([](double v) { return v > 0 ? 1.0 / v : 0.0; });
  const Eigen::MatrixXd scaled = a.inv_norms.asDiagonal() * jtj * a.inv_norms.asDiagonal();
  if (!column_track.empty() && rank_tolerance * rank_tolerance * kCertifiedCondition < 1.0) {
    const Eigen::MatrixXd inv = CertifiedArrowInverse(scaled, column_track);
    if (inv.size() > 0) {
      a.certified = true;
      a.inverse = a.inv_norms.asDiagonal() * inv * a.inv_norms.asDiagonal();
      return a;
    }
  }
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(scaled);
  a.eigenvalues = es.eigenvalues();
  a.eigenvectors = es.eigenvectors();
  a.max_eigenvalue = a.eigenvalues.size() ? std::max(a.eigenvalues.maxCoeff(), 1e-300) : 1e-300;
  a.null.resize(a.eigenvalues.size());
  for (int q = 0; q < a.eigenvalues.size(); ++q) {
    a.null[q] = !(a.eigenvalues[q] > rank_tolerance * rank_tolerance * a.max_eigenvalue);
  }
  return a;
}

double JacobianAnalysis::Ratio(int q) const {
  return std::sqrt(std::max(eigenvalues[q], 0.0) / max_eigenvalue);
}

Eigen::MatrixXd JacobianAnalysis::PseudoInverse() const {
  if (certified) return inverse;
  Eigen::VectorXd li(eigenvalues.size());
  for (int q = 0; q < li.size(); ++q) li[q] = null[q] ? 0.0 : 1.0 / eigenvalues[q];
  return inv_norms.asDiagonal() * eigenvectors * li.asDiagonal() * eigenvectors.transpose() *
         inv_norms.asDiagonal();
}

double JacobianAnalysis::PseudoInverseDiagonal(int c, bool* in_null) const {
  if (in_null) *in_null = false;
  if (certified) return inverse(c, c);
  double var = 0;
  for (int q = 0; q < eigenvalues.size(); ++q) {
    const double v = eigenvectors(c, q);
    if (null[q]) {
      if (in_null && std::abs(v) >= 0.2) *in_null = true;
      continue;
    }
    var += v * v / eigenvalues[q];
  }
  return var * inv_norms[c] * inv_norms[c];
}

bool JacobianAnalysis::WellConditioned() const {
  return certified ||
         (eigenvalues.size() > 0 && eigenvalues[0] >= max_eigenvalue / kCertifiedCondition);
}

void PoolBallistic(const FitOptions& o, FitState* state) {
  FitState& res = *state;
  const std::vector<BallisticEstimate>& ball = res.ball;
  res.ballistic = BallisticEstimate();
  res.start = o.start;
  std::vector<double> kd, km;
  for (const auto& b : ball) {
    if (b.valid) {
      kd.push_back(b.k_d_per_m);
      km.push_back(b.k_m_per_m);
    }
  }
  if (kd.size() == 1) {
    for (const auto& b : ball) {
      if (b.valid) res.ballistic = b;  // one track: its estimate, standard errors and all
    }
  } else if (!kd.empty()) {
    res.ballistic.valid = true;
    res.ballistic.k_d_per_m = Median(kd);
    res.ballistic.k_m_per_m = Median(km);
    for (const auto& b : ball) {
      if (b.valid) res.ballistic.points += b.points, res.ballistic.outliers += b.outliers;
    }
    res.ballistic.note = "median over " + std::to_string(kd.size()) + " track(s)";
  } else {
    res.ballistic.note = "no track gave a ballistic estimate";
  }
  const double c_d = BallisticCoefficient(res.ballistic.k_d_per_m, o);
  if (o.ballistic_start && o.fit_c_d && res.ballistic.valid && c_d > 0) res.start.c_d = c_d;
  if (o.ballistic_start && o.fit_c_m && res.ballistic.valid) {
    res.start.c_m = BallisticCoefficient(res.ballistic.k_m_per_m, o);
  }
}

void WrapOrientation(double* alpha_rad, double* phi_rad) {
  double a = std::remainder(*alpha_rad, 2.0 * kPi);  // [-pi, pi]
  double p = *phi_rad;
  if (a > kPi / 2) {
    a = kPi - a;
    p += kPi;
  } else if (a < -kPi / 2) {
    a = -kPi - a;
    p += kPi;
  }
  p = std::fmod(p, 2.0 * kPi);
  if (p < 0) p += 2.0 * kPi;
  if (!(p < 2.0 * kPi)) p = 0.0;
  *alpha_rad = a;
  *phi_rad = p;
}

namespace {

// Start of a fitted C_M (bounded below by 0) for spin sense s: the ballistic k_M counts along
// backspin's n x v, so it flips with the sense; a start at or below the bound starts just above.
double StartCm(const FitState& st, const FitOptions& o, SpinSense s) {
  const double c = s == SpinSense::kTopspin && o.ballistic_start ? -st.start.c_m : st.start.c_m;
  return o.fit_c_m ? std::clamp(c, 1e-3, 10.0) : c;
}

// Start of a fitted C_D for a disc at angle of attack alpha: the ballistic drag converted with
// the drag area and induced drag of that attitude (MODEL.md §5), not the edge-on area alone (a
// disc flying face-on has ~ pi R / 2 d times the edge-on area). Kept in [0.02, 5].
double StartCd(const FitState& st, const FitOptions& o, double alpha) {
  if (!o.fit_c_d) return st.start.c_d;
  if (!o.ballistic_start || !st.ballistic.valid) return std::clamp(st.start.c_d, 0.02, 5.0);
  const double r = o.disc.radius_m, d = o.disc.thickness_m;
  const double sa = std::abs(std::sin(alpha)), ca = std::abs(std::cos(alpha));
  const double area = kPi * r * r * sa + 2.0 * d * r * ca;
  const double c =
      CoefficientFromBallistic(st.ballistic.k_d_per_m, o.disc.mass_kg, area, o.air.rho_kg_m3) -
      kPi * kPi * sa * sa / st.start.e;
  return std::clamp(c, 0.02, 5.0);
}

void ResetCoefficients(FitState* state, const FitOptions& o) {
  state->p.c_d = o.fit_c_d ? std::clamp(state->start.c_d, 0.02, 5.0) : state->start.c_d;
  state->p.c_m = o.fit_c_m ? std::clamp(state->start.c_m, 1e-3, 10.0) : state->start.c_m;
  state->p.e = state->start.e;
}

// The box around the ballistic launch state that the fit stays in: the position within 5 % of
// the track's extent (+ 10 x the tracking noise + 1 mm) of the ballistic start, each velocity
// component within 25 % of the ballistic speed + 0.5 m/s.
void SetLaunchBounds(const Track& t, const BallisticEstimate& b, TrackSetup* su) {
  double extent = 0;
  for (const Eigen::Vector3d& r : t.r_m) extent = std::max(extent, (r - t.r_m.front()).norm());
  const double pos = 0.05 * extent + 10.0 * std::max(b.noise_m, 0.0) + 1e-3;
  const double vel = 0.25 * b.v0.norm() + 0.5;
  // Around both the point-mass fit's launch and the polynomial one (what the track shows at
  // launch): when the point mass does not follow the track its v0 can be far off. Measured on
  // the coaster replica rep-coaster-22 (flat and banked, whose lift the point mass cannot
  // follow): ballistic vz0 -1.10 m/s, true +0.22; the bound around the ballistic value alone
  // held the fit at vz0 = 0.17 with 3.5 mm residuals for 1 mm noise.
  for (int d = 0; d < 3; ++d) {
    su->lower[d] = std::min(b.r0[d], b.r0_polynomial[d]) - pos;
    su->upper[d] = std::max(b.r0[d], b.r0_polynomial[d]) + pos;
    su->lower[3 + d] = std::min(b.v0[d], b.v0_polynomial[d]) - vel;
    su->upper[3 + d] = std::max(b.v0[d], b.v0_polynomial[d]) + vel;
  }
  if (!t.has_z) su->lower[2] = su->upper[2] = su->lower[5] = su->upper[5] = 0.0;
  su->bounded = true;
}

// The robust-loss scale of a track: the given scale (huber, cauchy), 3 x the tracking noise per
// coordinate x sqrt(dims) (auto), 0 (none, or auto without a noise estimate).
double LossScale(const FitOptions& o, const Track& t, const BallisticEstimate& b) {
  switch (o.loss) {
    case LossKind::kNone:
      return 0.0;
    case LossKind::kHuber:
    case LossKind::kCauchy:
      return o.loss_scale_m;
    case LossKind::kAuto:
      return b.noise_m > 0 ? 3.0 * b.noise_m * std::sqrt(t.has_z ? 3.0 : 2.0) : 0.0;
  }
  return 0.0;
}

}  // namespace

FitState BallisticStarts(const std::vector<Track>& tracks, const FitOptions& o) {
  const std::size_t nt = tracks.size();
  FitState res;
  std::vector<TrackSetup>& setup = res.setup;
  std::vector<BallisticEstimate>& ball = res.ball;
  setup.resize(nt);
  ball.resize(nt);
  // Per-track setup and ballistic estimates, the tracks on o.num_threads threads (each writes
  // its own slots).
  ParallelFor(nt, o.num_threads, [&](std::size_t i) {
    setup[i].orientation_fitted = o.orientation == OrientationMode::kFit ||
                                  (o.orientation == OrientationMode::kAuto && tracks[i].has_z);
    setup[i].spin_fitted = o.fit_spin;
    setup[i].sense =
        o.spin_sense == SpinSense::kTopspin ? SpinSense::kTopspin : SpinSense::kBackspin;
    ball[i] = EstimateBallistic(tracks[i].t_s, tracks[i].r_m, tracks[i].has_z,
                                BallisticOpts(o, SenseSign(setup[i].sense)));
    if (!(ball[i].v0.norm() > 0)) {
      throw FitError("track " + tracks[i].name +
                     ": no start velocity from the polynomial fit (is the track moving?)");
    }
    setup[i].loss_scale_m = LossScale(o, tracks[i], ball[i]);
    setup[i].cauchy = o.loss == LossKind::kCauchy;
    SetLaunchBounds(tracks[i], ball[i], &setup[i]);
  });
  // Pooled ballistic estimate (medians over the tracks) and the start values taken from it.
  PoolBallistic(o, &res);
  if (o.ballistic_start && o.fit_c_d &&
      !(res.ballistic.valid && BallisticCoefficient(res.ballistic.k_d_per_m, o) > 0)) {
    res.notes.push_back("ballistic C_D estimate unusable (" +
                        FormatSig(BallisticCoefficient(res.ballistic.k_d_per_m, o)) +
                        "); C_D started at " + FormatSig(o.start.c_d));
  }

  res.free = {o.fit_c_d, o.fit_c_m, o.fit_e};
  Params& p = res.p;
  p.x0.resize(nt);
  p.orient.resize(nt);
  p.spin.resize(nt);
  ResetCoefficients(&res, o);
  for (std::size_t i = 0; i < nt; ++i) {
    InitTrackParams(tracks[i], ball[i], o, setup[i], &p.x0[i], &p.orient[i], &p.spin[i]);
  }
  res.sense_notes.assign(nt, std::string());
  res.spin_notes.assign(nt, std::string());
  res.start_notes.assign(nt, std::string());
  res.phi_override.assign(nt, std::nan(""));
  res.alone.assign(nt, {});
  return res;
}

namespace {

// Per-coordinate residual scale of one single-track fit, robust to outliers: 1.4826 x the median
// absolute residual coordinate. HUGE_VAL when the prediction fails.
double RobustSigma(const Track& t, const FitOptions& o, const Params& q) {
  std::vector<Eigen::Vector3d> pred;
  try {
    pred = PredictTrack(OptionsForTrack(o, t), {q.c_d, q.c_m, q.e}, q.spin[0],
                        Eigen::Vector3d(q.x0[0][0], q.x0[0][1], q.x0[0][2]),
                        Eigen::Vector3d(q.x0[0][3], q.x0[0][4], q.x0[0][5]), q.orient[0][0],
                        q.orient[0][1], t.t_s);
  } catch (const Error&) {
    return HUGE_VAL;
  }
  std::vector<double> a;
  for (std::size_t k = 0; k < t.t_s.size(); ++k) {
    for (int d = 0; d < (t.has_z ? 3 : 2); ++d) a.push_back(std::abs(pred[k][d] - t.r_m[k][d]));
  }
  return 1.4826 * Median(a);
}

}  // namespace

void OrientationMultiStart(const std::vector<Track>& tracks, const FitOptions& o, FitState* state) {
  FitState& res = *state;
  const std::size_t nt = tracks.size();
  std::vector<TrackSetup>& setup = res.setup;
  const std::vector<BallisticEstimate>& ball = res.ball;
  const std::array<bool, 3>& free = res.free;
  Params& p = res.p;
  std::vector<std::string>& start_notes = res.start_notes;
  std::vector<double>& phi_override = res.phi_override;
  // Each track is fitted alone (e held) from start values of the attitude tried (C_D from the
  // ballistic drag with that attitude's area). A 2-D track in OrientationMode::kAuto is first
  // fitted with the orientation held in the camera plane and then with it fitted; it keeps the
  // fitted orientation when that lowers chi^2 by more than 9 (2 more parameters: p ~ 0.01).
  // A track whose orientation is fitted and whose residuals stay above twice the tracking-noise
  // estimate gets a multi-start over phi0 (the start + 90, 180, 270 degrees, and the azimuth of
  // the cross-velocity acceleration) and alpha0 (start, 20, 50 degrees), keeping the best
  // (MODEL.md §14.7: flights are sensitive to the orientation, and a far start can end in a local
  // minimum). The starts run o.num_threads at a time, and the multi-start stops at the first
  // round whose best start leaves residuals within 1.5 times the tracking noise (the minimum the
  // data allow is found). Deterministic: the same starts in the same rounds, the best by cost
  // (ties: the earlier start).
  // Several tracks (a joint fit) run on o.num_threads threads, one track per thread (each writes
  // only its own slots), each track's starts then one at a time: the result does not depend on
  // the thread count. A single track runs its starts o.num_threads at a time instead.
  const double kDecisive = 9.0;
  const bool across = nt > 1 && o.num_threads > 1;
  FitOptions oi = o;
  if (across) oi.num_threads = 1;
  // One track, with the options `ot` its solves run with (oi: the stage's, or one thread).
  const auto one_track = [&](std::size_t i, const FitOptions& ot) {
    if (ot.phi0_given) return;
    // A 2-D track starts from its fit held in the camera plane: in kAuto to decide, with the
    // orientation fitted (kFit) as the start of that fit (from the default attitude the fit of a
    // tilted seed often needs the whole multi-start).
    const bool auto_2d = ot.orientation == OrientationMode::kAuto && !tracks[i].has_z;
    const bool decide = !tracks[i].has_z && (auto_2d || setup[i].orientation_fitted);
    if (!setup[i].orientation_fitted && !decide) return;
    const double m = (tracks[i].has_z ? 3.0 : 2.0) * tracks[i].t_s.size();
    auto prefit = [&](const TrackSetup& su, double alpha, double phi,
                      const std::array<double, 6>& x0, Params* q) {
      q->c_d = su.orientation_fitted ? StartCd(res, ot, alpha) : p.c_d;
      q->c_m = StartCm(res, ot, su.sense);
      q->e = res.start.e;
      q->x0 = {x0};
      q->orient = {{alpha, phi}};
      q->spin = {p.spin[i]};
      const Outcome out =
          RunPrefit({tracks[i]}, ot, q, {su}, {free[0], free[1], false}, PrefitTolerance(m));
      return std::isfinite(out.summary.final_cost) && out.summary.termination_type != ceres::FAILURE
                 ? out.summary.final_cost
                 : HUGE_VAL;
    };
    // The fit the track ends with, for DecideSpinSense (the same problem: one track, e held).
    const auto keep = [&](SpinSense sense, const Params& q, double cost) {
      if (std::isfinite(cost))
        res.alone[i][sense == SpinSense::kBackspin ? 0 : 1] = {true, q, cost};
    };
    Params best;
    double cost0 = HUGE_VAL;
    const double alpha_fit = ot.alpha0_rad == 0.0 ? 0.1 * kDegToRad : ot.alpha0_rad;
    if (decide) {
      // Held in the camera plane, each sense that is to be tried.
      TrackSetup held = setup[i];
      held.orientation_fitted = false;
      Params qh;
      double ch = HUGE_VAL;
      std::vector<SpinSense> senses;
      for (SpinSense s : {SpinSense::kBackspin, SpinSense::kTopspin}) {
        if (ot.spin_sense == SpinSense::kBoth || s == setup[i].sense) senses.push_back(s);
      }
      std::vector<Params> qs(senses.size());
      std::vector<double> cs(senses.size(), HUGE_VAL);
      ParallelFor(senses.size(), ot.num_threads, [&](std::size_t k) {
        TrackSetup su = held;
        su.sense = senses[k];
        cs[k] = prefit(su, ot.alpha0_rad, StartPhi(ot, senses[k]), p.x0[i], &qs[k]);
      });
      for (std::size_t k = 0; k < senses.size(); ++k) {
        if (cs[k] < ch) ch = cs[k], qh = qs[k];
      }
      if (!std::isfinite(ch)) return;
      TrackSetup fitted = setup[i];
      fitted.orientation_fitted = true;
      // From the held fit's state and attitude (its phi0 tells the sense).
      const double c = prefit(fitted, alpha_fit, qh.orient[0][1], qh.x0[0], &best);
      const double s2 = 2.0 * std::min(c, ch) / std::max(m - 8.0, 1.0);
      const double dchi2 = 2.0 * (ch - c) / std::max(s2, 1e-300);
      const double sigma_held = RobustSigma(tracks[i], ot, qh);
      if (auto_2d && !(dchi2 > kDecisive)) {
        start_notes[i] = "orientation held in the camera plane (residuals " +
                         FormatSig(sigma_held, 3) + " m, tracking noise " +
                         FormatSig(ball[i].noise_m, 3) + " m): fitting it lowered chi^2 by only " +
                         FormatSig(dchi2, 3);
        for (std::size_t k = 0; k < senses.size(); ++k) keep(senses[k], qs[k], cs[k]);
        return;
      }
      setup[i].orientation_fitted = true;
      start_notes[i] =
          std::string(auto_2d ? "orientation fitted" : "orientation fitted (as asked)") +
          ": held in the camera plane it left residuals of " + FormatSig(sigma_held, 3) +
          " m (tracking noise " + FormatSig(ball[i].noise_m, 3) + " m; chi^2 lower by " +
          FormatSig(dchi2, 3) + " when fitted)";
      cost0 = c;
      p.x0[i] = best.x0[0];
      p.orient[i] = best.orient[0];
      phi_override[i] = best.orient[0][1];
    } else {
      cost0 = prefit(setup[i], p.orient[i][0], p.orient[i][1], p.x0[i], &best);
    }
    const double sigma0 = RobustSigma(tracks[i], ot, best);
    if (!(ball[i].noise_m > 0) || sigma0 <= 2.0 * ball[i].noise_m) {
      keep(setup[i].sense, best, cost0);
      return;
    }
    double best_cost = cost0;
    const std::array<double, 2> from = p.orient[i];
    std::vector<double> phis;
    for (int k = 1; k < 4; ++k) phis.push_back(from[1] + k * kPi / 2);
    if (ball[i].valid && ball[i].k_m_stderr_per_m > 0 &&
        std::abs(ball[i].k_m_per_m) > 2.0 * ball[i].k_m_stderr_per_m) {
      // Azimuth of the spin axis whose Magnus force (C_M > 0, n x v) is the fitted push
      // s k_M (m x v) (MODEL.md §14.2 at alpha 0), in the V-aligned axes at v0 (MODEL.md §14.1).
      const double push_sign = SenseSign(setup[i].sense) * ball[i].k_m_per_m;
      double alpha_m = 0, phi_m = 0;
      AnglesFromNormal(ball[i].v0, push_sign >= 0 ? ball[i].magnus_axis : -ball[i].magnus_axis,
                       &alpha_m, &phi_m);
      phis.push_back(phi_m);
    }
    bool improved = false;
    std::vector<std::array<double, 2>> starts;
    for (double alpha : {from[0], 20.0 * kDegToRad, 50.0 * kDegToRad}) {
      for (double phi : phis) starts.push_back({alpha, phi});
      if (alpha == from[0]) phis.push_back(from[1]);  // the start phi0 with the other alpha0
    }
    // Done when the best start's residuals are within 1.5 x the tracking noise (a robust scale:
    // outliers do not count).
    const double enough_m = 1.5 * ball[i].noise_m;
    const std::size_t round = static_cast<std::size_t>(std::max(1, ot.num_threads));
    bool done = false;
    for (std::size_t first = 0; first < starts.size() && !done; first += round) {
      const std::size_t n = std::min(round, starts.size() - first);
      std::vector<Params> qs(n);
      std::vector<double> cs(n, HUGE_VAL);
      ParallelFor(n, ot.num_threads, [&](std::size_t k) {
        cs[k] = prefit(setup[i], starts[first + k][0], starts[first + k][1], res.p.x0[i], &qs[k]);
      });
      bool better = false;
      for (std::size_t k = 0; k < n; ++k) {
        if (cs[k] < best_cost) {
          best_cost = cs[k];
          best = qs[k];
          improved = better = true;
        }
      }
      done = better && RobustSigma(tracks[i], ot, best) <= enough_m;
    }
    if (improved) {
      start_notes[i] +=
          std::string(start_notes[i].empty() ? "" : "; ") +
          "multi-start: the first start left residuals of " + FormatSig(sigma0, 3) +
          " m (tracking noise " + FormatSig(ball[i].noise_m, 3) +
          " m); started from alpha0 = " + FormatSig(best.orient[0][0] / kDegToRad, 4) +
          " deg, phi0 = " + FormatSig(best.orient[0][1] / kDegToRad, 4) + " deg (cost " +
          FormatSig(best_cost, 4) + " against " + FormatSig(cost0, 4) + ")";
      phi_override[i] = best.orient[0][1];
      p.x0[i] = best.x0[0];
      p.orient[i] = best.orient[0];
    }
    keep(setup[i].sense, best, best_cost);  // the best start's fit (the first when none was better)
  };
  ParallelFor(nt, across ? o.num_threads : 1, [&](std::size_t i) { one_track(i, oi); });
}

void DecideSpinSense(const std::vector<Track>& tracks, const FitOptions& o, FitState* state) {
  FitState& res = *state;
  const std::size_t nt = tracks.size();
  std::vector<TrackSetup>& setup = res.setup;
  std::vector<BallisticEstimate>& ball = res.ball;
  const std::array<bool, 3>& free = res.free;
  Params& p = res.p;
  std::vector<std::string>& sense_notes = res.sense_notes;
  const std::vector<double>& phi_override = res.phi_override;
  if (o.spin_sense == SpinSense::kBoth) {
    // Try both spin senses (MODEL.md §14.7). First each track alone; a track is decided when the
    // two fits differ by more than 9 in chi^2 (2 delta-cost / sigma^2). The undecided tracks then
    // take one common sense, chosen by joint fits of all tracks with them as backspin and as
    // topspin; if those do not differ significantly either, the sense with C_M >= 0 is kept.
    constexpr double kDecisive = 9.0;
    std::vector<std::array<Params, 2>> best(nt);
    std::vector<std::array<double, 2>> cost(nt);
    std::vector<std::array<bool, 2>> ok(nt);
    std::vector<int> pick(nt, -1);
    std::array<bool, 3> pre = free;
    pre[2] = false;  // e held, as in stage 1 below
    // Several tracks: one track per thread (each writes only its own slots), its two senses one
    // after the other; a single track: the two senses at once on two threads.
    const bool across = nt > 1 && o.num_threads > 1;
    FitOptions oi = o;
    if (across) oi.num_threads = 1;
    ParallelFor(nt, across ? o.num_threads : 1, [&](std::size_t i) {
      std::vector<Track> one = {tracks[i]};
      const double m = Coordinates(one);
      // The orientation stage's fits, as they were before the trials: the two senses may run at
      // once, and neither starts from what the other writes.
      const std::array<FitState::AloneFit, 2> cached = res.alone[i];
      ParallelFor(2, oi.num_threads, [&](std::size_t sk) {
        const int s = static_cast<int>(sk);
        if (cached[s].valid) {  // fitted already, by the orientation stage
          ok[i][s] = true;
          cost[i][s] = cached[s].cost;
          best[i][s] = cached[s].q;
          return;
        }
        std::vector<TrackSetup> su = {setup[i]};
        su[0].sense = s == 0 ? SpinSense::kBackspin : SpinSense::kTopspin;
        Params q;
        const FitState::AloneFit& other = cached[1 - s];
        if (other.valid && su[0].orientation_fitted) {
          // From the other sense's fit with the normal reversed, -n = n(-alpha, phi + pi): the
          // same spin vector and so the same Magnus push at the start; the fit then shows what
          // the other precession does. Measured on bench_fitting's 3-D tracks: about 85 ms a
          // trial against 120 ms from the cold start below.
          q = other.q;
          q.orient[0] = {-q.orient[0][0], q.orient[0][1] + kPi};
        } else {
          q.c_m = StartCm(res, o, su[0].sense);
          q.e = res.start.e;
          q.x0.resize(1);
          q.orient.resize(1);
          q.spin.resize(1);
          InitTrackParams(tracks[i], ball[i], o, su[0], &q.x0[0], &q.orient[0], &q.spin[0]);
          const bool override = !std::isnan(phi_override[i]);
          if (override) q.orient[0] = p.orient[i];
          if (s == 1 && (o.phi0_given || override)) {
            // A given phi0 is the backspin-side start; the opposite sense is -n = n(-alpha, phi
            // + pi).
            q.orient[0] = {-q.orient[0][0], q.orient[0][1] + kPi};
          }
          q.c_d = su[0].orientation_fitted ? StartCd(res, o, q.orient[0][0]) : p.c_d;
        }
        // Stops at 10 x a pre-fit's tolerance, an iteration's chi^2 change of about 0.1: the trial
        // only decides at delta chi^2 > 9 between the senses, and the linear tail left undone
        // is a few times the last change. Measured on bench_fitting's 50 3-D tracks: 1941 ->
        // 1554 iterations over the 50 trials, their chi^2 higher by 0.02-0.08; with C_M's bound
        // as an active set (RunPrefit) 549.
        const Outcome out = RunPrefit(one, oi, &q, su, pre, 10.0 * PrefitTolerance(m));
        ok[i][s] =
            std::isfinite(out.summary.final_cost) && out.summary.termination_type != ceres::FAILURE;
        cost[i][s] = out.summary.final_cost;
        best[i][s] = q;
      });
      for (int s = 0; s < 2; ++s) {
        if (ok[i][s]) res.alone[i][s] = {true, best[i][s], cost[i][s]};
      }
      if (ok[i][0] && ok[i][1]) {
        const double s2 = 2.0 * std::min(cost[i][0], cost[i][1]) / std::max(m - 10.0, 1.0);
        const double dchi2 = 2.0 * std::abs(cost[i][0] - cost[i][1]) / std::max(s2, 1e-300);
        sense_notes[i] = "tried both: cost backspin " + FormatSig(cost[i][0]) + ", topspin " +
                         FormatSig(cost[i][1]) + " (delta chi^2 " + FormatSig(dchi2) + ")";
        if (dchi2 > kDecisive) {
          pick[i] = cost[i][0] <= cost[i][1] ? 0 : 1;
          sense_notes[i] += ": decided by this track";
        }
      } else if (ok[i][0] || ok[i][1]) {
        pick[i] = ok[i][0] ? 0 : 1;
        sense_notes[i] = std::string(ok[i][0] ? "topspin" : "backspin") + " fit failed";
      } else {
        pick[i] = 0;
        sense_notes[i] = "both senses failed alone";
      }
    });
    std::vector<std::size_t> undecided;
    for (std::size_t i = 0; i < nt; ++i) {
      if (pick[i] < 0) undecided.push_back(i);
    }
    // Each track's parameters from its fit alone along its sense (undecided tracks: along
    // `sense`), and C_D, C_M from the means of those fits.
    const auto from_alone = [&](int sense, Params* q) {
      double cd = 0, cm = 0;
      for (std::size_t i = 0; i < nt; ++i) {
        const int k = pick[i] >= 0 ? pick[i] : sense;
        q->x0[i] = best[i][k].x0[0];
        q->orient[i] = best[i][k].orient[0];
        q->spin[i] = best[i][k].spin[0];
        cd += best[i][k].c_d / nt;
        cm += best[i][k].c_m / nt;
      }
      if (free[0]) q->c_d = cd;
      if (free[1]) q->c_m = cm;
    };
    double jcost[2] = {0, 0};
    bool jok[2] = {false, false};
    Params jq[2];  // the joint fits of the undecided tracks as backspin and as topspin
    if (nt == 1 && !undecided.empty()) {
      // One track: the joint fits below would be its two fits alone again.
      pick[0] = 0;
      sense_notes[0] +=
          ": the data cannot tell the spin sense (delta chi^2 < 9); kept backspin, the usual sense "
          "of a launched seed";
    } else if (!undecided.empty()) {
      ParallelFor(2, o.num_threads, [&](std::size_t sk) {
        const int s = static_cast<int>(sk);
        std::vector<TrackSetup> su = setup;
        Params& q = jq[s];
        q = p;
        for (std::size_t i = 0; i < nt; ++i) {
          su[i].sense =
              (pick[i] >= 0 ? pick[i] : s) == 0 ? SpinSense::kBackspin : SpinSense::kTopspin;
        }
        from_alone(s, &q);
        const Outcome out = RunPrefit(tracks, o, &q, su, pre, PrefitTolerance(Coordinates(tracks)));
        jok[s] =
            std::isfinite(out.summary.final_cost) && out.summary.termination_type != ceres::FAILURE;
        jcost[s] = out.summary.final_cost;
      });
      const double m = Coordinates(tracks);
      int s_pick = 0;
      std::string how;
      if (jok[0] && jok[1]) {
        const double s2 = 2.0 * std::min(jcost[0], jcost[1]) / std::max(m - 10.0 * nt, 1.0);
        const double dchi2 = 2.0 * std::abs(jcost[0] - jcost[1]) / std::max(s2, 1e-300);
        how = "joint fit with the " + std::to_string(undecided.size()) +
              " undecided track(s) as backspin: cost " + FormatSig(jcost[0]) +
              ", as topspin: " + FormatSig(jcost[1]) + " (delta chi^2 " + FormatSig(dchi2) + ")";
        if (dchi2 > kDecisive) {
          s_pick = jcost[0] <= jcost[1] ? 0 : 1;
        } else {
          s_pick = 0;  // backspin, the usual sense of a launched seed
          how +=
              ": the data cannot tell the spin sense (delta chi^2 < 9); kept backspin, the "
              "usual sense of a launched seed";
        }
      } else {
        s_pick = jok[1] && !jok[0] ? 1 : 0;
        how = "joint fit failed for one sense";
      }
      for (std::size_t i : undecided) {
        pick[i] = s_pick;
        sense_notes[i] += "; not decisive alone; " + how;
      }
    }
    for (std::size_t i = 0; i < nt; ++i) {
      setup[i].sense = pick[i] == 0 ? SpinSense::kBackspin : SpinSense::kTopspin;
      if (setup[i].sense == SpinSense::kTopspin) {
        ball[i] = EstimateBallistic(tracks[i].t_s, tracks[i].r_m, tracks[i].has_z,
                                    BallisticOpts(o, -1.0));
      }
    }
    PoolBallistic(o, &res);  // the ballistic k_M of each track now counts along its chosen sense
    ResetCoefficients(&res, o);
    // The next solve (ProbeE's stage 1, or the full fit) starts from the joint fit with the
    // chosen senses when one ran (the same problem at the pre-fit tolerance), else from the
    // tracks' fits alone. From the pooled ballistic start instead, stage 1 on bench_fitting's 50
    // 3-D tracks began at 66x the optimum's cost and took 12 iterations.
    if (nt > 1 && !undecided.empty() && jok[pick[undecided[0]]]) {
      p = jq[pick[undecided[0]]];
      p.e = res.start.e;
    } else {
      from_alone(0, &p);  // every track is decided here
    }
  }
  // One track: the next solve (e held, or the full fit) starts from the track's fit alone along
  // its sense, the same problem as ProbeE's stage 1, which otherwise repeats the descent from the
  // ballistic start (80 iterations for a coaster track).
  if (nt == 1) {
    const FitState::AloneFit& a = res.alone[0][setup[0].sense == SpinSense::kBackspin ? 0 : 1];
    if (a.valid) {
      p.x0[0] = a.q.x0[0];
      p.orient[0] = a.q.orient[0];
      p.spin[0] = a.q.spin[0];
      if (free[0]) p.c_d = a.q.c_d;
      if (free[1]) p.c_m = a.q.c_m;
    }
  }
}

void ProbeE(const std::vector<Track>& tracks, const FitOptions& o, FitState* state) {
  FitState& res = *state;
  const std::vector<TrackSetup>& setup = res.setup;
  std::array<bool, 3>& free = res.free;
  std::array<std::string, 3>& fix_reason = res.fix_reason;
  Params& p = res.p;
  std::vector<std::vector<double>> weights;  // sqrt of the robust-loss weights; outlives fp
  std::unique_ptr<FitProblem> fp;
  Outcome out;
  if (free[2]) {
    // Stage 1: e held at its start value. Induced drag is a small correction that the data often
    // cannot determine, and a solve with a free, undetermined e wanders along its bounds. At the
    // stage-1 optimum, check whether e would be determined (its effect on the predictions and
    // its predicted standard error); only then free it (stage 2, warm-started).
    std::array<bool, 3> stage1 = free;
    stage1[2] = false;
    // To the pre-fit tolerance: the full fit (SolveIdentifiable) always follows from here and
    // converges to kFunctionTolerance; the probe below needs the optimum only to a chi^2 change
    // of about 0.01.
    out =
        RunSolve(tracks, o, &p, setup, stage1, &fp, &weights, PrefitTolerance(Coordinates(tracks)));
    res.solve_time_s += out.seconds;
    res.iterations += static_cast<int>(out.summary.iterations.size());
    res.initial_cost = out.summary.initial_cost;
    res.first_solve = false;
    if (std::isfinite(out.summary.final_cost) && out.summary.termination_type != ceres::FAILURE) {
      FitProblem probe(tracks, o, &p, setup, free, &weights);
      Eigen::MatrixXd jtj;
      const std::size_t m = probe.num_residuals(), np = probe.columns().size();
      const double s2 = ResidualVariance(out, m, np, AnyRobust(setup));
      if (probe.NormalMatrix(&jtj)) {
        int ce = -1;
        for (std::size_t c = 0; c < probe.columns().size(); ++c) {
          if (probe.columns()[c].block_kind == 2) ce = static_cast<int>(c);
        }
        const double norm_e = std::sqrt(std::max(jtj(ce, ce), 0.0));
        const double sigma = std::sqrt(std::max(s2, 1e-24));
        if (norm_e * std::max(p.e, 1e-3) < 1e-6 * sigma) {
          free[2] = false;
          fix_reason[2] =
              "no effect on the predicted positions: changing it by 100 % moves them by < 1e-6 "
              "of the residual scale (the angle of attack stays ~0, so the induced-drag term "
              "pi^2 sin^2(alpha)/e vanishes)";
        } else {
          // Predicted standard error of e from the pseudo-inverse.
          const JacobianAnalysis ja =
              AnalyzeScaledJacobian(jtj, o.rank_tolerance, ColumnTracks(probe.columns()));
          bool singular = false;
          const double se = std::sqrt(ja.PseudoInverseDiagonal(ce, &singular) * s2);
          if (singular) {
            free[2] = false;
            fix_reason[2] =
                "rank deficiency at the e-fixed optimum: the data cannot separate e "
                "from the other parameters";
          } else if (!(se <= o.max_relative_stderr * p.e)) {
            free[2] = false;
            fix_reason[2] = "relative standard error too large: predicted +- " + FormatSig(se) +
                            " at e = " + FormatSig(p.e) + " (" + FormatSig(100.0 * se / p.e) +
                            " % > " + FormatSig(100.0 * o.max_relative_stderr) +
                            " %): the tracks barely constrain it (too short, or angle of attack "
                            "near 0)";
          }
        }
      }
    }
  }
}

FinalFit SolveIdentifiable(const std::vector<Track>& tracks, const FitOptions& o, FitState* state) {
  FitState& res = *state;
  std::vector<TrackSetup>& setup = res.setup;
  std::array<bool, 3>& free = res.free;
  std::array<std::string, 3>& fix_reason = res.fix_reason;
  std::vector<std::string>& spin_notes = res.spin_notes;
  Params& p = res.p;
  FinalFit fin;
  // Solve; then drop coefficients the data cannot determine (rank deficiency or huge relative
  // standard error), hold them at their start value and solve again.
  std::vector<std::vector<double>>& weights = fin.weights;  // outlives fp
  std::unique_ptr<FitProblem> fp;
  Outcome out;
  Eigen::MatrixXd& cov = fin.cov;
  std::vector<double>& spin_var = fin.spin_var;
  std::vector<int>& cov_coefs = fin.cov_coefs;
  double& sigma2 = fin.sigma2;
  if (o.loss == LossKind::kAuto) {
    for (TrackSetup& su : setup) su.cauchy = true;  // from the Huber optimum of the stages
  }
  const Params initial = p;  // warm start for every later round
  for (int round = 0; round < 4; ++round) {
    out = RunSolve(tracks, o, &p, setup, free, &fp, &weights);
    res.solve_time_s += out.seconds;
    res.iterations += static_cast<int>(out.summary.iterations.size());
    if (res.first_solve) {
      res.initial_cost = out.summary.initial_cost;
      res.first_solve = false;
    }
    if (out.summary.termination_type == ceres::FAILURE || !std::isfinite(out.summary.final_cost)) {
      throw FitError("the solver failed: " + out.summary.message +
                     " (every start integration failed? check the track and the morphology)");
    }
    res.c_m_at_bound = res.c_m_at_bound || (free[1] && p.c_m <= 1e-9);
    const std::size_t m = fp->num_residuals();
    const std::size_t np = fp->columns().size();
    sigma2 = ResidualVariance(out, m, np, AnyRobust(setup));

    Eigen::MatrixXd jtj;
    bool changed = false;
    std::optional<JacobianAnalysis> ja;  // of this round's optimum, for checks (2) and (3)
    Eigen::MatrixXd pinv;                // ja's PseudoInverse(), once needed
    if (fp->NormalMatrix(&jtj)) {
      ja = AnalyzeScaledJacobian(jtj, o.rank_tolerance, ColumnTracks(fp->columns()));
      const auto& cols = fp->columns();
      const double sigma = std::sqrt(std::max(sigma2, 1e-24));
      const Eigen::VectorXd& norms = ja->norms;
      // (1) No measurable effect: changing the coefficient by 100 % of its value moves the
      // predictions by far less than the residual scale.
      for (std::size_t c = 0; c < cols.size(); ++c) {
        const int k = cols[c].block_kind;
        if (k == 5 && norms[c] * p.spin[cols[c].track] < 1e-6 * sigma) {
          // The spin acts only through the precession, i.e. not at all at angle of attack 0.
          setup[cols[c].track].spin_fitted = false;
          spin_notes[cols[c].track] =
              "not identifiable: no effect on the predicted positions (angle of attack ~0, no "
              "precession); held at " +
              FormatSig(initial.spin[cols[c].track]) + " Hz";
          changed = true;
        }
        if (k > 2) continue;
        const double scale = std::max(std::abs(*p.coef(k)), 1e-3);
        if (norms[c] * scale < 1e-6 * sigma) {
          free[k] = false;
          changed = true;
          fix_reason[k] =
              std::string(
                  "no effect on the predicted positions: changing it by 100 % moves them "
                  "by < 1e-6 of the residual scale") +
              (k == 2
                   ? " (the angle of attack stays ~0, so the induced-drag term pi^2 sin^2(alpha)/e "
                     "vanishes)"
                   : "");
        }
      }
      if (!changed) {
        // (2) Rank deficiency of the column-scaled Jacobian.
        for (int q = 0; q < ja->eigenvalues.size(); ++q) {
          if (!ja->null[q]) continue;
          const double ratio = ja->Ratio(q);
          const Eigen::VectorXd vec = ja->eigenvectors.col(q);
          // Name the parameters this null direction involves.
          std::vector<std::pair<double, int>> parts;
          for (int c = 0; c < vec.size(); ++c) parts.push_back({std::abs(vec[c]), c});
          std::sort(parts.rbegin(), parts.rend());
          for (const auto& [w, c] : parts) {
            const int k = cols[c].block_kind;
            if (w < 0.2 || k > 2 || !free[k]) continue;
            std::string with;
            for (const auto& [w2, c2] : parts) {
              if (c2 != c && w2 >= 0.2) with += (with.empty() ? "" : ", ") + cols[c2].name;
            }
            free[k] = false;
            changed = true;
            fix_reason[k] = "rank deficiency: the data cannot separate it" +
                            (with.empty() ? std::string() : " from " + with) +
                            " (singular-value ratio " + FormatSig(ratio) + ")";
          }
        }
      }
    }
    if (!changed) {
      // (3) Covariance of the free coefficients, then the relative-stderr test.
      cov_coefs.clear();
      for (int c = 0; c < 3; ++c) {
        if (free[c]) cov_coefs.push_back(c);
      }
      cov.resize(0, 0);
      // The coefficients' block of the pseudo-inverse of J^T J (in cov_coefs order: the free
      // coefficients' columns come first, in order) and the spins' variances.
      const auto from_pinv = [&](bool spins) {
        if (pinv.size() == 0) pinv = ja->PseudoInverse();
        const auto& cols = fp->columns();
        std::vector<int> idx;
        for (std::size_t c = 0; c < cols.size(); ++c) {
          if (cols[c].block_kind <= 2) idx.push_back(static_cast<int>(c));
          if (spins && cols[c].block_kind == 5) spin_var[cols[c].track] = pinv(c, c);
        }
        cov.setZero(idx.size(), idx.size());
        for (std::size_t a = 0; a < idx.size(); ++a) {
          for (std::size_t b = 0; b < idx.size(); ++b) cov(a, b) = pinv(idx[a], idx[b]);
        }
      };
      bool have_cov = false;
      if (ja && ja->WellConditioned()) {
        // Well conditioned (certified by the arrow inverse, or the column-scaled J^T J's smallest
        // eigenvalue above 1e-8 of its largest: no null direction, and the pseudo-inverse is the
        // inverse to ~1e-8): the covariance from the analysis already made instead of Ceres's
        // second factorisation
        // (SPARSE_QR of J, serial: 64 of the ~1100 ms of bench_fitting's 50-track 3-D fit on 2
        // threads). The two agreed to 1.4e-10 of the standard errors squared over 191 fits of
        // bench_fit_testbed and bench_fitting's joint fits (condition down to 1e-6).
        spin_var.assign(p.spin.size(), -1.0);
        from_pinv(true);
        have_cov = true;
      } else {
        have_cov = fp->CeresCovariance(&cov, &spin_var);
      }
      if (!have_cov && !cov_coefs.empty() && ja) {
        // The full problem is rank deficient in some per-track direction that does not involve
        // the coefficients (e.g. phi0 at alpha0 = 0): use the pseudo-inverse of J^T J.
        from_pinv(false);
        have_cov = true;
        res.notes.push_back(
            "covariance from the pseudo-inverse of J^T J: some per-track parameter is not "
            "determined by the data (Ceres reported a rank-deficient problem)");
      }
      if (!have_cov) {
        for (int c : cov_coefs) {
          free[c] = false;
          changed = true;
          fix_reason[c] = "covariance could not be computed (rank-deficient Jacobian)";
        }
      } else {
        cov *= sigma2;
        for (std::size_t a = 0; a < cov_coefs.size(); ++a) {
          const int c = cov_coefs[a];
          const double se = std::sqrt(std::max(cov(a, a), 0.0));
          const double val = *p.coef(c);
          if (!(se <= o.max_relative_stderr * std::abs(val))) {
            free[c] = false;
            changed = true;
            fix_reason[c] = "relative standard error too large: " + FormatSig(val) + " +- " +
                            FormatSig(se) + " (" +
                            FormatSig(100.0 * se / std::max(std::abs(val), 1e-300)) + " % > " +
                            FormatSig(100.0 * o.max_relative_stderr) +
                            " %): the tracks barely constrain it (too short, or angle of attack "
                            "near 0)";
          }
        }
      }
    }
    if (!changed) {
      if (ja) {
        if (pinv.size() == 0) pinv = ja->PseudoInverse();
        fin.launch_cov = LaunchCovariances(fp->columns(), pinv, sigma2, tracks.size());
      }
      break;
    }
    // Restart from the initial values with the dropped coefficients held at their given values
    // (preset or options: a ballistic start of a coefficient the data cannot fix means nothing).
    p = initial;
    const double given[3] = {o.start.c_d, o.start.c_m, o.start.e};
    for (int c = 0; c < 3; ++c) {
      if (!free[c]) *p.coef(c) = given[c];
    }
  }
  fin.converged = Converged(out.summary);
  fin.termination = out.summary.message;
  fin.final_cost = out.summary.final_cost;
  fin.num_residuals = fp->num_residuals();
  fin.num_parameters = fp->columns().size();
  return fin;
}

FitResult AssembleResult(const std::vector<Track>& tracks, const FitOptions& o,
                         const FitState& state, const FinalFit& final_fit) {
  const std::size_t nt = tracks.size();
  const std::vector<TrackSetup>& setup = state.setup;
  const std::array<bool, 3>& free = state.free;
  const std::array<std::string, 3>& fix_reason = state.fix_reason;
  const std::vector<std::string>& sense_notes = state.sense_notes;
  const std::vector<std::string>& spin_notes = state.spin_notes;
  const std::vector<std::string>& start_notes = state.start_notes;
  const std::vector<BallisticEstimate>& ball = state.ball;
  const Params& p = state.p;
  const Eigen::MatrixXd& cov = final_fit.cov;
  const std::vector<int>& cov_coefs = final_fit.cov_coefs;
  const std::vector<double>& spin_var = final_fit.spin_var;
  const std::vector<std::vector<double>>& weights = final_fit.weights;
  const double sigma2 = final_fit.sigma2;
  FitResult res;
  res.jacobian = o.numeric_jacobian ? "central differences" : "autodiff";
  res.start = state.start;
  res.ballistic = state.ballistic;
  res.notes = state.notes;
  res.solve_time_s = state.solve_time_s;
  res.iterations = state.iterations;
  res.initial_cost = state.initial_cost;
  // Assemble the result.
  res.converged = final_fit.converged;
  res.termination = final_fit.termination;
  res.final_cost = final_fit.final_cost;
  res.num_residuals = final_fit.num_residuals;
  res.num_parameters = final_fit.num_parameters;
  res.residual_sigma_m = std::sqrt(sigma2);

  // Per-track results, and whether the model follows each track (issue 10): inlier residuals
  // within twice the tracking noise, no systematic runs, no launch parameter at its bound.
  const Coefficients fitted{p.c_d, p.c_m, p.e};
  double sum2 = 0;
  std::size_t npts = 0;
  double ac_num = 0, ac_den = 0;  // lag-1 autocorrelation of the inlier residuals, pooled
  std::size_t ac_pairs = 0;
  for (std::size_t i = 0; i < nt; ++i) {
    const Track& t = tracks[i];
    TrackFit tf;
    tf.name = t.name;
    tf.dims = t.has_z ? 3 : 2;
    tf.n_points = t.t_s.size();
    tf.r0 = Eigen::Vector3d(p.x0[i][0], p.x0[i][1], p.x0[i][2]);
    tf.v0 = Eigen::Vector3d(p.x0[i][3], p.x0[i][4], p.x0[i][5]);
    tf.alpha0_rad = p.orient[i][0];
    tf.phi0_rad = p.orient[i][1];
    WrapOrientation(&tf.alpha0_rad, &tf.phi0_rad);
    tf.n0 = NormalFromAnglesT<double>(tf.v0, tf.alpha0_rad, tf.phi0_rad);
    tf.orientation_fitted = setup[i].orientation_fitted;
    tf.spin_hz = p.spin[i];
    tf.spin_source = setup[i].spin_fitted ? "fitted" : t.spin_source;
    if (!spin_notes[i].empty()) {
      tf.spin_source = (t.spin_source.empty() ? std::string("default") : t.spin_source) +
                       "; fitting it: " + spin_notes[i];
    }
    if (setup[i].spin_fitted && i < spin_var.size() && spin_var[i] >= 0) {
      tf.spin_stderr_hz = std::sqrt(spin_var[i] * sigma2);
    }
    tf.spin_sense = setup[i].sense;
    tf.spin_sense_note = sense_notes[i];
    tf.start_note = start_notes[i];
    tf.input_note = t.input_note;
    tf.disc = OptionsForTrack(o, t).disc;
    tf.disc.spin_hz = tf.spin_hz;
    tf.morphology_source = t.morphology_source;
    tf.t0_s = t.t_s.front();
    tf.t_s = t.t_s;
    tf.observed = t.r_m;
    tf.ballistic = ball[i];
    if (i < final_fit.launch_cov.size()) tf.launch_covariance = final_fit.launch_cov[i];
    try {
      tf.predicted = PredictTrack(OptionsForTrack(o, t), fitted, tf.spin_hz, tf.r0, tf.v0,
                                  tf.alpha0_rad, tf.phi0_rad, t.t_s);
    } catch (const Error& err) {
      throw FitError("track " + t.name +
                     ": prediction at the final parameters failed: " + err.what());
    }
    double s2 = 0, s2_in = 0, wcost = 0;
    std::size_t n_in = 0;
    std::vector<Eigen::Vector3d> inlier;  // residuals of the inliers, in time order
    for (std::size_t k = 0; k < t.t_s.size(); ++k) {
      if (!t.has_z) {
        tf.observed[k].z() = 0;
        tf.predicted[k].z() = 0;
      }
      const Eigen::Vector3d d = tf.predicted[k] - tf.observed[k];
      const double r = d.norm();
      const double w = weights[i][k] * weights[i][k];
      tf.weight.push_back(w);
      s2 += r * r;
      wcost += 0.5 * w * r * r;
      if (w >= 0.5) {
        s2_in += r * r;
        ++n_in;
        inlier.push_back(d);
      }
      tf.max_residual_m = std::max(tf.max_residual_m, r);
    }
    tf.cost = wcost;
    tf.rms_residual_m = std::sqrt(s2 / t.t_s.size());
    tf.n_downweighted = t.t_s.size() - n_in;
    tf.rms_inlier_residual_m = n_in ? std::sqrt(s2_in / n_in) : 0.0;
    const double per_coord = tf.rms_inlier_residual_m / std::sqrt(static_cast<double>(tf.dims));
    std::vector<std::string> why;
    if (tf.ballistic.noise_m > 0 && per_coord > 2.0 * tf.ballistic.noise_m) {
      why.push_back("residuals of " + FormatSig(per_coord, 3) +
                    " m per coordinate, more than twice the tracking-noise estimate " +
                    FormatSig(tf.ballistic.noise_m, 3) + " m");
    }
    // Runs test (Wald-Wolfowitz) on the signs of each coordinate's inlier residuals: too few runs
    // means residuals that follow a pattern the model does not.
    double num = 0, den = 0, z_min = HUGE_VAL;
    for (int c = 0; c < tf.dims; ++c) {
      double n_pos = 0, n_neg = 0, runs = 0;
      for (std::size_t k = 0; k < inlier.size(); ++k) {
        const double v = inlier[k][c];
        den += v * v;
        if (k > 0) num += v * inlier[k - 1][c];
        (v >= 0 ? n_pos : n_neg) += 1;
        if (k == 0 || (v >= 0) != (inlier[k - 1][c] >= 0)) runs += 1;
      }
      const double n = n_pos + n_neg;
      if (n_pos < 2 || n_neg < 2) continue;
      const double mu = 2.0 * n_pos * n_neg / n + 1.0;
      const double var = (mu - 1.0) * (mu - 2.0) / (n - 1.0);
      if (var > 0) z_min = std::min(z_min, (runs - mu) / std::sqrt(var));
    }
    tf.residual_autocorrelation = den > 0 ? num / den : 0.0;
    ac_num += num;
    ac_den += den;
    ac_pairs += inlier.size() > 1 ? tf.dims * (inlier.size() - 1) : 0;
    // Systematic residuals: a lag-1 autocorrelation above 0.5. Tracking errors are often mildly
    // correlated (motion blur, pixel phase: the real seed track in ../shared/data has 0.39, and
    // too few runs for white noise, z = -3.6); the covariance inflation below covers that. A
    // smooth misfit of the size of the noise already gives about 0.5, and white noise of 100
    // points stays below 0.3.
    if (tf.residual_autocorrelation > 0.5) {
      why.push_back("systematic residuals (lag-1 autocorrelation " +
                    FormatSig(tf.residual_autocorrelation, 2) +
                    " > 0.5; runs test z = " + FormatSig(z_min, 3) + ")");
    }
    const char* sn[6] = {"x0", "y0", "z0", "vx0", "vy0", "vz0"};
    for (int k = 0; k < 6; ++k) {
      if (!setup[i].bounded || (!t.has_z && (k == 2 || k == 5))) continue;
      const double span = setup[i].upper[k] - setup[i].lower[k];
      if (p.x0[i][k] <= setup[i].lower[k] + 1e-6 * span ||
          p.x0[i][k] >= setup[i].upper[k] - 1e-6 * span) {
        why.push_back(std::string("the launch ") + sn[k] + " " + FormatSig(p.x0[i][k], 4) +
                      " stopped at its bound (the track's ballistic launch " +
                      FormatSig(k < 3 ? ball[i].r0[k] : ball[i].v0[k - 3], 4) +
                      "): the model wants a launch that the track does not show");
      }
    }
    tf.model_follows = why.empty();
    for (const std::string& w : why) {
      tf.misfit_note += (tf.misfit_note.empty() ? "" : "; ") + w;
    }
    if (!tf.model_follows) {
      res.notes.push_back("track " + t.name + ": the model does not follow it: " + tf.misfit_note +
                          " (a local minimum, a model misfit or correlated tracking errors)");
    }
    sum2 += s2;
    npts += t.t_s.size();
    res.tracks.push_back(std::move(tf));
  }
  res.rms_residual_m = std::sqrt(sum2 / std::max<std::size_t>(npts, 1));

  // Correlated residuals carry less information than their count: inflate the covariance by the
  // AR(1) factor (1 + rho) / (1 - rho) of the pooled lag-1 autocorrelation, when it is
  // significant (rho > 2 / sqrt(pairs)); at most 50.
  double inflation = 1.0;
  const double rho = ac_den > 0 ? ac_num / ac_den : 0.0;
  if (ac_pairs > 0 && rho > 2.0 / std::sqrt(static_cast<double>(ac_pairs))) {
    inflation = std::min((1.0 + rho) / std::max(1.0 - rho, 1e-9), 50.0);
    res.notes.push_back("residuals are correlated from point to point (lag-1 autocorrelation " +
                        FormatSig(rho, 3) + "): standard errors inflated by " +
                        FormatSig(std::sqrt(inflation), 3));
  }
  res.covariance_inflation = inflation;
  for (TrackFit& tf : res.tracks) {
    if (tf.launch_covariance.size()) tf.launch_covariance *= inflation;
    if (tf.spin_stderr_hz >= 0) tf.spin_stderr_hz *= std::sqrt(inflation);
  }

  // Coefficients: values, intervals that respect the bounds, identifiable and reliable.
  std::string unreliable;
  if (!res.converged) unreliable = "the fit did not converge (" + final_fit.termination + ")";
  std::size_t n_misfit = 0;
  std::string misfit_names;
  for (const TrackFit& tf : res.tracks) {
    if (tf.model_follows) continue;
    if (++n_misfit <= 3) misfit_names += (misfit_names.empty() ? "" : ", ") + tf.name;
  }
  if (n_misfit > 0) {
    unreliable += std::string(unreliable.empty() ? "" : "; ") + "the model does not follow " +
                  std::to_string(n_misfit) + " of " + std::to_string(nt) + " track(s) (" +
                  misfit_names + (n_misfit > 3 ? ", ..." : "") + ": see the tracks' misfit notes)";
  }
  CoefficientEstimate* ce[3] = {&res.c_d, &res.c_m, &res.e};
  const double start_vals[3] = {o.start.c_d, o.start.c_m, o.start.e};
  const bool asked[3] = {o.fit_c_d, o.fit_c_m, o.fit_e};
  for (int c = 0; c < 3; ++c) {
    CoefficientEstimate& e = *ce[c];
    e.name = kCoefNames[c];
    e.value = *p.coef(c);
    e.fitted = asked[c];
    if (!asked[c]) {
      e.note = "fixed at the given value";
    } else if (!free[c]) {
      e.identifiable = false;
      e.value = start_vals[c];
      e.note = "not identifiable: " + fix_reason[c] + "; held at the given value " +
               FormatSig(start_vals[c]) + " (preset or option)";
    } else if (!unreliable.empty()) {
      e.reliable = false;
      e.note = "NOT RELIABLE: " + unreliable;
    }
  }
  res.cov_names.clear();
  for (std::size_t a = 0; a < cov_coefs.size(); ++a)
    res.cov_names.push_back(kCoefNames[cov_coefs[a]]);
  res.covariance = cov * inflation;
  res.correlation = cov;
  for (int a = 0; a < cov.rows(); ++a) {
    CoefficientEstimate& e = *ce[cov_coefs[a]];
    e.std_error = std::sqrt(std::max(res.covariance(a, a), 0.0));
    // C_D > 0, C_M >= 0, 0 < e <= 1: the interval of the logarithm (delta method), so that it
    // stays inside the bounds; e's upper end at most 1. Equal to value +- 1.96 stderr to first
    // order in the relative standard error.
    SetBoundedInterval(&e, cov_coefs[a] == 2);
    for (int b = 0; b < cov.cols(); ++b) {
      const double d = std::sqrt(cov(a, a) * cov(b, b));
      res.correlation(a, b) = d > 0 ? cov(a, b) / d : 0.0;
    }
  }
  if (!res.converged) {
    std::string hint = final_fit.termination;
    if (hint.find("iteration") != std::string::npos ||
        hint.find("Maximum number") != std::string::npos) {
      hint += ": the solver stopped at the iteration limit (" + std::to_string(o.max_iterations) +
              ") before the fit settled; try --max-iterations " +
              std::to_string(2 * o.max_iterations) +
              ", and check the residual plot: a track the model does not follow keeps the "
              "solver wandering";
    }
    res.notes.push_back("NOT CONVERGED: " + hint);
  }
  return res;
}

}  // namespace fit_internal

namespace {

// The formulations of the model differ once the disc flies tilted (MODEL.md §14.3: the thesis
// forms leave out the rotation of the V-aligned frame), and a track of 60 ms that one of them
// follows to the noise is often followed as well by another with other coefficients: the data
// cannot tell which physics holds, and an interval of one formulation alone would be
// confidently wrong for the other. So when a fitted orientation leaves the plane (|alpha0| > 1
// degree), the final fit is repeated with each of the other two formulations, warm-started, and
// each coefficient's standard error includes the largest difference in quadrature:
// sqrt(se^2 + delta^2), noted in the coefficient's note. (With thesis-atan2 alone as the check
// of a vector fit, e's intervals held the truth for 40 of 53 thesis-made replica tracks.)
void FormulationCheck(const std::vector<Track>& tracks, const FitOptions& o,
                      const fit_internal::FitState& state, FitResult* r) {
  bool tilted = false;
  for (std::size_t i = 0; i < tracks.size(); ++i) {
    tilted = tilted || (state.setup[i].orientation_fitted &&
                        std::abs(r->tracks[i].alpha0_rad) > 1.0 * kDegToRad);
  }
  if (!tilted) return;
  std::vector<Formulation> alts;
  for (Formulation f : {Formulation::kVector, Formulation::kThesisAtan2, Formulation::kThesis}) {
    if (f != o.formulation) alts.push_back(f);
  }
  std::vector<fit_internal::Params> qs(alts.size(), state.p);
  std::vector<double> chi2(alts.size(), 0.0);
  std::vector<std::string> failed(alts.size());
  ParallelFor(alts.size(), o.num_threads, [&](std::size_t k) {
    FitOptions alt = o;
    alt.formulation = alts[k];
    try {
      const Outcome out = RunSolve(tracks, PrefitOptions(alt), &qs[k], state.setup, state.free,
                                   nullptr, nullptr, kCheckFunctionTolerance);
      if (out.summary.termination_type == ceres::FAILURE ||
          !std::isfinite(out.summary.final_cost)) {
        failed[k] = out.summary.message;
      }
      chi2[k] = 2.0 * out.summary.final_cost;
    } catch (const Error& e) {
      failed[k] = e.what();
    }
  });
  std::string gives;  // "thesis-atan2 gives C_D 0.45, ...; thesis gives ..."
  for (std::size_t k = 0; k < alts.size(); ++k) {
    if (!failed[k].empty()) {
      r->notes.push_back(std::string("formulation check with ") + FormulationName(alts[k]) +
                         " failed: " + failed[k]);
    }
  }
  CoefficientEstimate* ce[3] = {&r->c_d, &r->c_m, &r->e};
  std::vector<std::string> per_alt(alts.size());
  for (int c = 0; c < 3; ++c) {
    CoefficientEstimate& e = *ce[c];
    if (!e.fitted || !e.identifiable || e.std_error < 0) continue;
    // The largest difference from the other formulations: the data were made by some physics
    // that none of the three need be, and their spread is the measure of the model-form error.
    double delta = 0;
    std::string values;
    for (std::size_t k = 0; k < alts.size(); ++k) {
      if (!failed[k].empty()) continue;
      const double d = *qs[k].coef(c) - e.value;
      if (std::abs(d) > std::abs(delta)) delta = d;
      values += (values.empty() ? "" : ", ") + FormulationName(alts[k]) + " " +
                FormatSig(*qs[k].coef(c), 4);
      per_alt[k] += (per_alt[k].empty() ? "" : ", ") + e.name + " " + FormatSig(*qs[k].coef(c), 4);
    }
    if (values.empty()) continue;
    e.std_error = std::hypot(e.std_error, delta);
    SetBoundedInterval(&e, c == 2);
    e.note += (e.note.empty() ? "" : "; ") + std::string("the other formulations give ") + values +
              "; the standard error includes the largest difference " + FormatSig(delta, 3) +
              " (model form, MODEL.md §14.3)";
  }
  for (std::size_t k = 0; k < alts.size(); ++k) {
    if (per_alt[k].empty()) continue;
    gives += (gives.empty() ? "" : "; ") + FormulationName(alts[k]) + " gives " + per_alt[k] +
             " (chi^2 " + FormatSig(chi2[k], 4) + ")";
  }
  if (!gives.empty()) {
    r->notes.push_back("the disc flew tilted, where the formulations differ: " + gives +
                       " against chi^2 " + FormatSig(2.0 * r->final_cost, 4) + " with " +
                       FormulationName(o.formulation) +
                       "; standard errors and intervals include the largest difference");
  }
}

FitResult FitOnce(const std::vector<Track>& tracks, const FitOptions& o) {
  // The stages of fitting/fit_stages.h, in the order of the procedure in fit.h.
  std::vector<std::pair<std::string, double>> times;
  auto t = std::chrono::steady_clock::now();
  auto lap = [&](const char* stage) {
    const auto now = std::chrono::steady_clock::now();
    times.emplace_back(stage, std::chrono::duration<double>(now - t).count());
    t = now;
  };
  fit_internal::FitState state = fit_internal::BallisticStarts(tracks, o);
  lap("ballistic starts");
  fit_internal::OrientationMultiStart(tracks, o, &state);
  lap("orientation");
  fit_internal::DecideSpinSense(tracks, o, &state);
  lap("spin sense");
  fit_internal::ProbeE(tracks, o, &state);
  lap("e probe");
  const fit_internal::FinalFit final_fit = fit_internal::SolveIdentifiable(tracks, o, &state);
  lap("full fit");
  FitResult r = fit_internal::AssembleResult(tracks, o, state, final_fit);
  r.c_m_at_bound = state.c_m_at_bound;
  lap("assemble");
  FormulationCheck(tracks, o, state, &r);
  lap("formulation check");
  r.stage_time_s = std::move(times);
  return r;
}

}  // namespace

FitOptions OptionsForTrack(const FitOptions& options, const Track& track) {
  FitOptions o = options;
  if (track.mass_kg > 0) o.disc.mass_kg = track.mass_kg;
  if (track.radius_m > 0) o.disc.radius_m = track.radius_m;
  if (track.thickness_m > 0) o.disc.thickness_m = track.thickness_m;
  return o;
}

std::optional<DiscParams> CommonMorphology(const FitOptions& options,
                                           const std::vector<Track>& tracks) {
  if (tracks.empty()) return std::nullopt;
  const DiscParams first = OptionsForTrack(options, tracks.front()).disc;
  for (const Track& t : tracks) {
    const DiscParams d = OptionsForTrack(options, t).disc;
    if (d.mass_kg != first.mass_kg || d.radius_m != first.radius_m ||
        d.thickness_m != first.thickness_m) {
      return std::nullopt;
    }
  }
  return first;
}

FitResult FitTracks(const std::vector<Track>& tracks, const FitOptions& options) {
  options.Validate();
  if (tracks.empty()) throw InvalidArgument("FitTracks: no tracks given");
  for (const Track& t : tracks) t.Validate(options.min_points);
  // Tracks that all carry the same morphology of their own: it is the fit's (the pooled ballistic
  // start values convert with it too). Tracks that differ keep theirs in residuals and
  // predictions; the start values then convert with the options' morphology.
  FitOptions o = options;
  if (const std::optional<DiscParams> common = CommonMorphology(options, tracks)) o.disc = *common;
  for (const Track& t : tracks) OptionsForTrack(o, t).disc.Validate();
  FitResult r = FitOnce(tracks, o);
  if (o.spin_sense == SpinSense::kBoth || !o.fit_c_m || !r.c_m_at_bound) return r;
  // C_M >= 0 along the declared sense stopped at 0: the data may want the other direction, i.e.
  // the other sense. Fit that too and keep it when it is clearly better (delta chi^2 > 9).
  FitOptions other = o;
  other.spin_sense =
      o.spin_sense == SpinSense::kBackspin ? SpinSense::kTopspin : SpinSense::kBackspin;
  if (o.phi0_given) {
    other.alpha0_rad = -o.alpha0_rad;  // n(-alpha, phi + 180 deg) = -n
    other.phi0_rad = o.phi0_rad + kPi;
  }
  const std::string asked = SpinSenseName(o.spin_sense), want = SpinSenseName(other.spin_sense);
  FitResult r2;
  try {
    r2 = FitOnce(tracks, other);
  } catch (const Error&) {
    r.notes.push_back("C_M stopped at its bound 0 with the declared " + asked + "; the fit as " +
                      want + " failed");
    return r;
  }
  const double s2 = r2.residual_sigma_m * r2.residual_sigma_m;
  const double dchi2 = s2 > 0 ? 2.0 * (r.final_cost - r2.final_cost) / s2 : 0.0;
  if (r2.converged && dchi2 > 9.0) {
    r2.notes.push_back(
        "the data want " + want + ", against the declared " + asked + ": as " + asked +
        " the Magnus coefficient stopped at its bound C_M = 0 (C_M < 0 "
        "is the other sense); as " +
        want + " chi^2 is lower by " + FormatSig(dchi2, 3) + ". Reported as " + want + ".");
    r2.c_m_at_bound = true;
    return r2;
  }
  r.notes.push_back("C_M stopped at its bound 0 with the declared " + asked + "; as " + want +
                    " the fit is not clearly better (delta chi^2 " + FormatSig(dchi2, 3) + ")");
  return r;
}

}  // namespace disc
