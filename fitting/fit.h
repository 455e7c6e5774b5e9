// Shooting fit of the aerodynamic coefficients (C_D, C_M, e) to observed flights (issue 3).
//
// Each track is predicted by integrating the chosen formulation (model/dynamics.h, default the
// vector form of MODEL.md §14) from its own initial state at its first observed time; the
// residuals are predicted minus observed positions at the observed times, in metres: (x, y) for a
// 2-D track (camera plane, y up), (x, y, z) for a 3-D track. C_D, C_M and e are shared by all
// tracks; per track the initial position, velocity and orientation (and optionally the spin) are
// fitted. The solver is Ceres Levenberg-Marquardt with exact Jacobians (automatic differentiation
// through the templated Dormand-Prince integrator of model/rk.h), bounds C_D > 0 and 0 < e <= 1,
// and an optional robust loss. Standard errors come from the covariance scaled by the residual
// variance.
//
// Orientation: the spin axis n(0) is a point on the unit sphere, parametrised by the two angles
// (alpha0, phi0) of the V-aligned axes at the fitted initial velocity (MODEL.md §14.1 and §14.7:
// singular only when n is parallel to v0). phi0 near 270° is backspin, near 90° topspin; the spin
// sense is the sign of n, which a video does not show.
//
// A 2-D track is taken as a flight in the camera plane: z0 = vz0 = 0 and, by default, the
// orientation fixed at alpha0 = 0 with the spin axis normal to the plane (backspin or topspin);
// out-of-plane motion is not observed and not modelled then.
//
// Procedure: ballistic estimates give the start (r0, v0 and, for fitted coefficients, C_D and
// C_M); orientation-fitted tracks whose single-track fit from the default start leaves residuals
// above twice the tracking-noise estimate get a multi-start over (alpha0, phi0); with
// SpinSense::kBoth each track is fitted both ways and decided when delta chi^2 > 9, the rest
// jointly; then the fit with e held (stage 1), a check whether e is determined there, and the full
// fit. A fitted coefficient that has no effect on the predictions, lies in a null direction of the
// column-scaled Jacobian, or has a relative standard error above max_relative_stderr is reported
// not identifiable (with the reason) and held at its given value, and the rest is refitted.
// The robust loss acts per point, exactly (each point's residual vector is rescaled so that its
// squared norm is the loss), in the one solve.
//
// No Ceres type appears here: the solver can be swapped without touching callers.
#pragma once

#include <Eigen/Core>
#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "ballistic/ballistic.h"
#include "model/params.h"

namespace disc {

// One observed flight, SI units. Positions in a lab frame with y up (gravity along -y).
struct Track {
  std::string name;                  // for messages and output (usually the file path)
  std::vector<double> t_s;           // strictly increasing
  std::vector<Eigen::Vector3d> r_m;  // observed positions; z is used only when has_z
  bool has_z = false;
  double spin_hz = 0;       // > 0: this track's spin; 0: FitOptions.disc.spin_hz
  std::string spin_source;  // where spin_hz came from ("metadata", "option", ...), for output
  std::string input_note;   // what the reader left out or changed (e.g. flagged points), for output
  // This track's own morphology, e.g. the `# mass_kg:` metadata that disctrack writes; a field
  // <= 0 takes FitOptions.disc's. The coefficients are dimensionless and shared by a joint fit;
  // the morphology that turns them into forces need not be.
  double mass_kg = 0, radius_m = 0, thickness_m = 0;
  std::string morphology_source;  // where the three came from, for output; empty: FitOptions.disc
  // Per-point position standard deviation (m, each coordinate), e.g. disctrack's sigma_m column;
  // empty: unweighted. Residuals are divided by sigma_m / sigma_ref, sigma_ref the RMS of every
  // given sigma_m over all tracks (points of tracks without sigma_m count as sigma_ref), so equal
  // sigmas give exactly the unweighted fit and residuals keep their metre scale.
  std::vector<double> sigma_m;
  // Throws InvalidArgument naming the track, the field and the rule (sizes, finiteness,
  // increasing time, at least `min_points` samples, sigma_m empty or one finite value > 0 per
  // sample).
  void Validate(std::size_t min_points) const;
};

enum class SpinSense { kBackspin, kTopspin, kBoth };
SpinSense ParseSpinSense(const std::string& name);  // backspin|topspin|both; throws InvalidArgument
std::string SpinSenseName(SpinSense s);

enum class OrientationMode {
  // Fitted for 3-D tracks. For a 2-D track, decided by the data: held (in-plane spin axis normal
  // to the camera plane) when that fit reaches the tracking noise, fitted otherwise.
  kAuto,
  kFit,    // (alpha0, phi0) fitted per track
  kFixed,  // held at (alpha0_rad, phi0 of the spin sense or phi0_rad)
};
OrientationMode ParseOrientationMode(const std::string& name);  // auto|fit|fixed
std::string OrientationModeName(OrientationMode m);

// kAuto (the default): Huber for the starts and stages, then Cauchy from that optimum
// (redescending: a gross error has almost no pull, where Huber's bounded pull of many outliers
// still biases), per point, at a scale of 3 times each track's
// tracking-noise estimate (per coordinate, times sqrt of the dimensions); none for a track without
// a noise estimate.
enum class LossKind { kNone, kHuber, kCauchy, kAuto };
LossKind ParseLossKind(const std::string& name);  // none|huber|cauchy|auto
std::string LossKindName(LossKind k);

struct FitOptions {
  Formulation formulation = Formulation::kVector;
  DiscParams disc;  // morphology; spin_hz is the default spin of tracks without their own
  AirParams air;
  Coefficients start;  // start values of fitted coefficients, values of fixed ones
  bool fit_c_d = true, fit_c_m = true, fit_e = true;
  // Start fitted C_D and C_M from the ballistic estimates (§3.1 of the thesis) instead of `start`.
  bool ballistic_start = true;
  OrientationMode orientation = OrientationMode::kAuto;
  SpinSense spin_sense = SpinSense::kBoth;
  double alpha0_rad = 0.0;  // fixed value, or start (0.1° used when fitting from exactly 0)
  // false: phi0 from the spin sense (270° backspin, 90° topspin). With kBoth a given phi0 starts
  // the first fit and its opposite, n(-alpha0, phi0 + 180°) = -n, the second.
  bool phi0_given = false;
  double phi0_rad = 270.0 * kDegToRad;
  bool fit_spin = false;  // fit each track's spin rate
  // Robust loss per observed point, on the norm of its position residual (a Ceres loss would act
  // on a whole track at once): each point's residual vector is rescaled to the loss exactly.
  LossKind loss = LossKind::kAuto;
  double loss_scale_m = 1e-3;        // residual size where the robust loss starts to act
  double rtol = 1e-8, atol = 1e-10;  // integrator tolerances (model/rk.h)
  int max_iterations = 200;
  bool numeric_jacobian = false;  // central finite differences instead of autodiff (benchmark)
  int num_threads = 1;
  std::size_t min_points = 10;
  // A fitted coefficient whose relative standard error exceeds this is reported not identifiable.
  double max_relative_stderr = 0.5;  // i.e. the 95 % interval must not reach zero
  // Singular values of the column-scaled Jacobian below this fraction of the largest count as a
  // rank deficiency.
  double rank_tolerance = 1e-7;
  // Asked after every solver iteration (on the thread that called FitTracks, or a Ceres worker);
  // returning false stops the fit with FitError("fit interrupted"). Empty: never asked. Lets a
  // caller (the Python module) stop a long fit on Ctrl-C.
  std::function<bool()> keep_going;
  void Validate() const;  // throws InvalidArgument naming field, value and rule
};

struct CoefficientEstimate {
  std::string name;  // "C_D", "C_M", "e"
  double value = 0;
  double std_error = -1;  // < 0: not available (fixed or not identifiable)
  double ci95_low = 0, ci95_high = 0;
  bool fitted = false;
  bool identifiable = true;
  // false when the model does not follow a track that informs this coefficient (residuals well
  // above the tracking noise, or systematic residuals): the value and interval are not a
  // measurement then. The reason is in `note`.
  bool reliable = true;
  std::string note;  // reason when not identifiable or not reliable, origin of a fixed value
};

struct TrackFit {
  std::string name;
  int dims = 2;
  std::size_t n_points = 0;
  Eigen::Vector3d r0 = Eigen::Vector3d::Zero(), v0 = Eigen::Vector3d::Zero();
  Eigen::Vector3d n0 = Eigen::Vector3d::UnitZ();  // spin axis at the first observation
  double alpha0_rad = 0, phi0_rad = 0;
  bool orientation_fitted = false;
  double spin_hz = 0;
  std::string spin_source;
  double spin_stderr_hz = -1;
  DiscParams disc;                // the morphology this track was fitted with (OptionsForTrack)
  std::string morphology_source;  // Track::morphology_source
  SpinSense spin_sense = SpinSense::kBackspin;  // the sense used (never kBoth)
  std::string spin_sense_note;                  // how it was chosen when tried both ways
  std::string start_note;  // how the orientation start was chosen, when not the default
  std::string input_note;  // Track::input_note
  double t0_s = 0;
  std::vector<double> t_s;
  std::vector<Eigen::Vector3d> observed, predicted;  // z = 0 for 2-D tracks
  double rms_residual_m = 0;  // RMS over points of the 2-D or 3-D position residual norm
  double max_residual_m = 0;
  // Robust loss: weight of each point (1 without a loss), the number of points with weight < 0.5
  // and the RMS over the others (equal to rms_residual_m without a loss).
  std::vector<double> weight;
  std::size_t n_downweighted = 0;
  double rms_inlier_residual_m = 0;
  double cost = 0;  // this track's share of the final cost (weighted)
  // Does the model follow this track? false when the inlier residuals exceed twice the tracking
  // noise or the residuals are systematic (runs test); the reason in misfit_note.
  bool model_follows = true;
  std::string misfit_note;
  double residual_autocorrelation = 0;  // lag-1, of the inlier residuals, over the coordinates
  BallisticEstimate ballistic;
  // Covariance of this track's launch parameters with the coefficients, scaled by
  // residual_sigma_m², over the parameter vector of kLaunchParameterNames:
  // [C_D, C_M, e, x0, y0, z0, vx0, vy0, vz0, alpha0, phi0, spin_hz] (rad for the angles, Hz for
  // the spin). Rows and columns of held parameters (fixed or not identifiable coefficients, z0 and
  // vz0 of a 2-D track, a fixed orientation or spin) are zero. Empty (0 x 0) when no covariance
  // could be computed.
  Eigen::MatrixXd launch_covariance;
};

// Names of the launch-parameter vector of TrackFit::launch_covariance, in its order.
inline constexpr int kNumLaunchParameters = 12;
extern const char* const kLaunchParameterNames[kNumLaunchParameters];

struct FitResult {
  CoefficientEstimate c_d, c_m, e;
  std::vector<TrackFit> tracks;
  bool converged = false;
  std::string termination;  // Ceres termination message
  int iterations = 0;       // over all solves (stages, re-solves after dropping a coefficient)
  double initial_cost = 0, final_cost = 0;            // Ceres cost: ½ Σ ρ(r²)
  std::size_t num_residuals = 0, num_parameters = 0;  // p: free (tangent) parameters
  double residual_sigma_m = 0;  // sqrt(2 cost / (m - p)): per-coordinate residual scale
  double rms_residual_m = 0;    // over all tracks
  // Covariance and correlation of the fitted, identifiable coefficients, in `cov_names` order,
  // already scaled by residual_sigma_m².
  std::vector<std::string> cov_names;
  Eigen::MatrixXd covariance, correlation;
  // Factor (>= 1) by which the covariances were inflated for residuals correlated from point to
  // point (AR(1) factor of the pooled lag-1 autocorrelation); 1 when they are not.
  double covariance_inflation = 1.0;
  // The fit with the other spin sense than the one asked for, when a fitted C_M stopped at its
  // bound 0 and that sense fits better (FitTracks): the asked sense, for the record.
  bool c_m_at_bound = false;
  BallisticEstimate ballistic;  // pooled over tracks (median of the per-track values)
  Coefficients start;           // the start values actually used
  std::vector<std::string> notes;
  double solve_time_s = 0;
  // Wall time of each stage of the procedure (fit_stages.h), in the order run; for benchmarks.
  std::vector<std::pair<std::string, double>> stage_time_s;
  std::string jacobian;  // "autodiff" or "central differences"
};

// `options` with the disc morphology replaced by the track's own where it has one (fields > 0).
FitOptions OptionsForTrack(const FitOptions& options, const Track& track);
// The morphology (OptionsForTrack's disc) that all `tracks` share; empty when they differ.
std::optional<DiscParams> CommonMorphology(const FitOptions& options,
                                           const std::vector<Track>& tracks);

// C = 2 m k / (rho A) of the ballistic route (ballistic/ballistic.h) with the options' disc
// (mass, edge-on area 2 r d) and air density.
double BallisticCoefficient(double k_per_m, const FitOptions& options);

// Runs the fit. Throws InvalidArgument for bad options or tracks, FitError when the fit cannot
// start (every start integration fails). A fit that ran but did not converge returns
// converged = false.
FitResult FitTracks(const std::vector<Track>& tracks, const FitOptions& options);

// Predicted positions of one track at `t_s` (first time = start), for given coefficients and
// initial state; used by tests and the residual output. Throws IntegrationError.
std::vector<Eigen::Vector3d> PredictTrack(const FitOptions& options, const Coefficients& coef,
                                          double spin_hz, const Eigen::Vector3d& r0,
                                          const Eigen::Vector3d& v0, double alpha0_rad,
                                          double phi0_rad, const std::vector<double>& t_s);

}  // namespace disc
