// The stages of FitTracks (fitting/fit.h describes the procedure), declared so that tests can run
// each one on its own. Private to the fitting module: not part of its interface, and no Ceres
// type appears here. FitTracks runs them in this order:
//
//   FitState s = BallisticStarts(tracks, o);  // r0, v0, C_D, C_M starts from the ballistic route
//   OrientationMultiStart(tracks, o, &s);     // tracks whose default orientation start fits badly
//   DecideSpinSense(tracks, o, &s);           // SpinSense::kBoth: backspin or topspin per track
//   ProbeE(tracks, o, &s);                    // stage 1 (e held); is e determined there?
//   FinalFit f = SolveIdentifiable(tracks, o, &s);  // full fit, dropping what is not identifiable
//   FitResult r = AssembleResult(tracks, o, s, f);
//
// Every stage expects validated options and tracks (FitTracks checks them).
#pragma once

#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

#include "fitting/fit.h"
#include "model/dynamics.h"

namespace disc {
namespace fit_internal {

// MODEL.md §14.1 NormalFromAngles in the scalar type T (so that v0 and the angles carry
// derivatives): e1 = v/|v|, e3 = unit(y × e1), e2 = e3 × e1, n = sin a e1 + cos a (cos p e2 + sin p
// e3). Shared by the shooting residual and the landing prediction (fitting/landing.h).
template <typename T>
Vec3T<T> NormalFromAnglesT(const Vec3T<T>& v, const T& alpha, const T& phi) {
  using std::cos;
  using std::sin;
  using std::sqrt;
  const Vec3T<T> e1 = v / sqrt(v.squaredNorm());
  Vec3T<T> c(e1[2], T(0.0), -e1[0]);  // y × e1
  const double h = std::hypot(ScalarOf(e1[0]), ScalarOf(e1[2]));
  if (!(h > 1e-12)) c = Vec3T<T>(T(0.0), T(0.0), T(-1.0));  // vertical: heading +x (MODEL §14.1)
  const Vec3T<T> e3 = c / sqrt(c.squaredNorm());
  const Vec3T<T> e2 = e3.cross(e1);
  return sin(alpha) * e1 + cos(alpha) * (cos(phi) * e2 + sin(phi) * e3);
}

// Parameter storage of one fit; addresses stay fixed while a solver problem refers to them.
struct Params {
  double c_d = 0, c_m = 0, e = 0;
  std::vector<std::array<double, 6>> x0;      // per track: x y z vx vy vz
  std::vector<std::array<double, 2>> orient;  // per track: alpha0 phi0
  std::vector<double> spin;                   // per track, Hz
  double* coef(int i) { return i == 0 ? &c_d : i == 1 ? &c_m : &e; }
  const double* coef(int i) const { return i == 0 ? &c_d : i == 1 ? &c_m : &e; }
};

struct TrackSetup {
  bool orientation_fitted = false;
  bool spin_fitted = false;
  SpinSense sense = SpinSense::kBackspin;  // never kBoth
  // Scale of this track's robust loss (m, on the point's residual norm); 0: plain least squares.
  double loss_scale_m = 0;
  // The loss is Cauchy's (else Huber's). LossKind::kAuto: Huber for the starts and stages, Cauchy
  // from the full fit on, which then starts at the Huber optimum: a redescending loss from a
  // far start can settle on a minimum that explains only part of a track.
  bool cauchy = false;
  // Box around the ballistic and the polynomial launch states [x y z vx vy vz] that the fit
  // stays in (issue 10: the launch velocity within what the track shows, the position near the
  // first points; SetLaunchBounds).
  std::array<double, 6> lower{}, upper{};
  bool bounded = false;
};

// (alpha, phi) and (pi - alpha, phi + pi) give the same spin axis (MODEL.md §14.1): brings alpha
// into [-pi/2, pi/2] and phi into [0, 2 pi).
void WrapOrientation(double* alpha_rad, double* phi_rad);

// What the stages hand on to each other. Fields named as in FitResult mean the same.
struct FitState {
  std::vector<TrackSetup> setup;                  // per track
  std::vector<BallisticEstimate> ball;            // per track
  BallisticEstimate ballistic;                    // pooled over tracks
  Coefficients start;                             // start values actually used
  Params p;                                       // current parameters
  std::array<bool, 3> free = {true, true, true};  // C_D, C_M, e fitted (and still identifiable)
  std::array<std::string, 3> fix_reason;          // why a coefficient was dropped
  std::vector<std::string> sense_notes, spin_notes, start_notes;  // per track
  std::vector<double> phi_override;  // per track: phi0 chosen by the multi-start, or NaN
  // Per track and spin sense (0 backspin, 1 topspin): the track's fit alone with e held that
  // OrientationMultiStart ended with, for the track's final orientation setup. DecideSpinSense
  // takes it as that sense's trial instead of fitting the same problem again.
  struct AloneFit {
    bool valid = false;
    Params q;  // one track's parameters
    double cost = 0;
  };
  std::vector<std::array<AloneFit, 2>> alone;
  bool c_m_at_bound = false;  // the last full solve left a fitted C_M at its bound 0
  std::vector<std::string> notes;
  // Over the solves that count (stage 1 and the full fits), not the per-track pre-fits.
  double solve_time_s = 0;
  int iterations = 0;
  double initial_cost = 0;
  bool first_solve = true;  // no counted solve yet (initial_cost not set)
};

// Per-track setup, ballistic estimates, the pooled estimate and start values (C_D, C_M from it
// when options.ballistic_start), and the initial parameters. Throws FitError for a track without
// a start velocity.
FitState BallisticStarts(const std::vector<Track>& tracks, const FitOptions& o);

// Pools state->ball into state->ballistic (medians over the tracks) and sets state->start.
void PoolBallistic(const FitOptions& o, FitState* state);

// Orientation-fitted tracks (without a given phi0) whose single-track fit from the default start
// leaves residuals above twice the tracking-noise estimate: multi-start over (alpha0, phi0); the
// best start replaces the track's x0 and orientation and is recorded in start_notes and
// phi_override.
void OrientationMultiStart(const std::vector<Track>& tracks, const FitOptions& o, FitState* state);

// With SpinSense::kBoth: fits each track both ways, decides a track when delta chi^2 > 9, the
// rest by joint fits; sets setup[i].sense, the track's parameters, sense_notes, and re-pools the
// ballistic estimates. Does nothing for the other spin senses.
void DecideSpinSense(const std::vector<Track>& tracks, const FitOptions& o, FitState* state);

// When e is free: the fit with e held (stage 1, counted in the solve statistics), then whether e
// would be determined at that optimum (effect on the predictions, null direction, predicted
// relative standard error). If not, free[2] = false with the reason in fix_reason[2].
void ProbeE(const std::vector<Track>& tracks, const FitOptions& o, FitState* state);

// The final solve: no Ceres types, only what the result needs.
struct FinalFit {
  bool converged = false;
  std::string termination;
  double final_cost = 0;
  std::size_t num_residuals = 0, num_parameters = 0;
  double sigma2 = 0;                         // residual variance 2 cost / (m - p)
  Eigen::MatrixXd cov;                       // of the coefficients in cov_coefs, scaled by sigma2
  std::vector<int> cov_coefs;                // 0 C_D, 1 C_M, 2 e
  std::vector<double> spin_var;              // per track, unscaled; < 0 not fitted
  std::vector<std::vector<double>> weights;  // sqrt of the robust-loss weight of each point
  // Per track: TrackFit::launch_covariance (from the pseudo-inverse of the final J^T J, scaled
  // by sigma2); empty when not available.
  std::vector<Eigen::MatrixXd> launch_cov;
};

// The full fit (warm-started from state->p). A coefficient without effect, in a null direction
// of the column-scaled Jacobian, or with a relative standard error above max_relative_stderr is
// dropped (free = false, fix_reason) and held at its given value, and the rest refitted (at most
// 4 rounds); a fitted spin without effect is held likewise. Throws FitError when the solver fails.
FinalFit SolveIdentifiable(const std::vector<Track>& tracks, const FitOptions& o, FitState* state);

// Coefficient estimates, covariance, correlation and per-track results (predictions, residuals,
// weights, notes). Throws FitError when a prediction at the final parameters fails.
FitResult AssembleResult(const std::vector<Track>& tracks, const FitOptions& o,
                         const FitState& state, const FinalFit& final_fit);

// The one column-scaled analysis of J^T J (J: Jacobian of the free parameters): with D =
// diag(column norms of J), the eigen-decomposition of A = D^-1 J^T J D^-1, whose eigenvalues are
// the squared singular values of the column-scaled Jacobian. A zero column gets scale 0 and so
// lies in a null direction.
//
// Fast path, when column_track is given (per column: -1 for a coefficient, else its track): the
// J^T J of a fit is an arrow matrix, the coefficients' columns coupled to every track's, each
// track's columns to the coefficients' and its own only. Its inverse follows from one Cholesky
// factorisation per track's block and one of the coefficients' Schur complement, O(n^2) instead
// of the eigen-decomposition's O(n^3) (77 ms, serial, for the 503 columns of a 50-track 3-D
// fit). It is taken when that inverse certifies A well conditioned: A positive definite (every
// factorisation succeeds), lambda_max(A) <= ||A||_inf and lambda_min(A) >= 1 / min(trace A^-1,
// ||A^-1||_inf), so that cond(A) <= kCertifiedCondition. Then no direction is null (for a
// rank_tolerance below 1/sqrt(kCertifiedCondition)) and the pseudo-inverse is the inverse; else
// (not an arrow, not certified, or a larger rank_tolerance) the eigen-decomposition as above.
struct JacobianAnalysis {
  Eigen::VectorXd norms;         // column norms of J: sqrt(diag(J^T J))
  Eigen::VectorXd inv_norms;     // 1 / norms, 0 for a zero column
  Eigen::VectorXd eigenvalues;   // of the column-scaled J^T J, ascending; empty if certified
  Eigen::MatrixXd eigenvectors;  // one column per eigenvalue; empty if certified
  double max_eigenvalue = 0;     // largest eigenvalue, at least 1e-300; unset if certified
  // Per eigenvalue: lambda <= rank_tolerance^2 * max_eigenvalue, i.e. a singular-value ratio
  // below rank_tolerance.
  std::vector<bool> null;
  // The fast path was taken: cond(A) <= kCertifiedCondition, and `inverse` is (J^T J)^-1.
  bool certified = false;
  Eigen::MatrixXd inverse;
  // Singular-value ratio sqrt(max(lambda, 0) / max_eigenvalue) of direction q.
  double Ratio(int q) const;
  // Pseudo-inverse of J^T J from the directions that are not null.
  Eigen::MatrixXd PseudoInverse() const;
  // The diagonal element c of that pseudo-inverse; *in_null (if given) is set when a null
  // direction involves column c (|component| >= 0.2 of its unit eigenvector).
  double PseudoInverseDiagonal(int c, bool* in_null = nullptr) const;
  // Well conditioned: certified, or the eigen-decomposition's smallest eigenvalue at least
  // 1/kCertifiedCondition of the largest.
  bool WellConditioned() const;
};
constexpr double kCertifiedCondition = 1e8;
JacobianAnalysis AnalyzeScaledJacobian(const Eigen::MatrixXd& jtj, double rank_tolerance,
                                       const std::vector<int>& column_track = {});

}  // namespace fit_internal
}  // namespace disc
