#include "tracking/centroid.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <vector>

namespace disc {
namespace {

// Parameters: centre offset from the start (0, 1), the outline's quadratic form
// rho^2 = A u^2 + 2 B u v + C v^2 about the centre (2, 3, 4; rho = 1 on the outline, well
// conditioned for a round seed, unlike axes and an angle), the edge's half-width (5), the seed
// level (6) and the background plane about the start (7, 8, 9).
constexpr int kParams = 10;
using Vec = Eigen::Matrix<double, kParams, 1>;
using Mat = Eigen::Matrix<double, kParams, kParams>;

struct Pixel {
  float dx, dy;  // from the start centre
  float d, g;    // residual and median background
};

// Edge step: 1 inside, 0 outside, a cubic (C1) step over [-1, 1] of t = distance / half-width
// (exposure blur and optics; its derivative, the edge profile, is a parabola: compact, as a
// box-filtered edge is, where a Gaussian edge has tails the pixels do not show).
inline double Step(double t) { return 0.5 - 0.75 * t + 0.25 * t * t * t; }
inline double StepSlope(double t) { return -0.75 * (1.0 - t * t); }

// The step everywhere (1 below t = -1, 0 above 1) and its integral (t below -1, 0 above 1).
inline double StepClamped(double t) { return t <= -1 ? 1.0 : t >= 1 ? 0.0 : Step(t); }
inline double StepIntegral(double t) {
  if (t <= -1) return t;
  if (t >= 1) return 0;
  const double t2 = t * t;
  return 0.5 * t - 0.375 * t2 + 0.0625 * t2 * t2 - 0.1875;
}

// The pixel's area: the step is averaged over the pixel where the edge crosses it, exactly along
// one axis and over kRows rows across the other. The step alone at the pixel's centre would
// stand for the pixel area too, but its profile is then the same for every direction of the
// edge, where the pixel's is a box for an edge along a pixel row and a triangle for a diagonal
// one: that difference alone moved the centre by up to 0.015 px with the pixel phase (3 px seed,
// no noise).
constexpr int kRows = 4;
// The edge's half-width is held at or above 0.8 of the row spacing: a narrower step between rows
// makes the model a staircase in the centre (pixel locking; the iteration then oscillates). A
// seed with a sharper edge is fitted with a slightly blurred one, a symmetric mismatch.
constexpr double kMinEdge = 0.2;

bool ValidShape(const Vec& q) {
  return q[2] > 0 && q[4] > 0 && q[2] * q[4] - q[3] * q[3] > 0 && q[5] <= 3.0;
}

// Sum of squared residuals at q; with `h`, `grad` also J^T J and J^T r (J: derivatives of the
// model). `contrast`: the coverage-weighted mean of L - background (> 0 for a seed).
//
// Coverage of a pixel: the distance from the outline is taken along the radius from the centre,
// e = r - r / rho (the outline's radius in that direction is r / rho), at the pixel's centre and
// to first order across the pixel (the edge straight within one pixel). The derivatives of the
// shape parameters leave out the turn of that first-order term with the parameters (a 1/radius
// effect on the sub-points' spread only): the fit then solves J'^T r = 0 with a J' that differs
// from J by a term uncorrelated with the noise, which costs no bias.
// The coverage of one pixel and the derivatives of the shape parameters (see Evaluate).
struct Cover {
  double c = 1;                 // coverage
  double dc_de = 0, dc_dw = 0;  // d c / d e (at the pixel's centre), d c / d w
  double ex = 0, ey = 0;        // d e / d x0, d e / d y0
  double fr = 0;                // d e / d rho / rho (for the quadratic form's derivatives)
};

inline Cover PixelCover(double u, double v, double A, double B, double C, double w, double inv_w) {
  Cover o;
  const double r = std::sqrt(u * u + v * v);
  if (r < 1e-9) return o;
  const double rho = std::sqrt(A * u * u + 2 * B * u * v + C * v * v);
  const double irho = 1 / rho;
  const double e = r - r * irho;
  // Far from the edge (e's range over one pixel is below 1.5 px unless the outline is a
  // needle): no derivative needed.
  if (e >= w + 1.5) {
    o.c = 0;
    return o;
  }
  if (e <= -(w + 1.5)) return o;
  const double ir = 1 / r;
  const double f = r * irho * irho;                   // d e / d rho
  const double g = 1 - irho;                          // d e / d r
  o.ex = -(g * u * ir + f * (A * u + B * v) * irho);  // d e / d x0 = -(d e / d pixel x)
  o.ey = -(g * v * ir + f * (B * u + C * v) * irho);
  o.fr = f * irho;
  const double across = 0.5 * (std::fabs(o.ex) + std::fabs(o.ey));  // e's range over the pixel
  if (e >= w + across) {
    o.c = 0;
    return o;
  }
  if (e <= -(w + across)) return o;
  // The pixel's area: exact along the axis in which e changes faster, kRows rows across the
  // other (the midpoint rule).
  const bool along_x = std::fabs(o.ex) >= std::fabs(o.ey);
  const double g_exact = along_x ? o.ex : o.ey, g_rows = along_x ? o.ey : o.ex;
  // The row's average of the step, t from t1 to t2 (its ends; t1 - t2 = g_exact / w, the same
  // for every row: one division per pixel).
  const double dt = g_exact * inv_w;
  if (std::fabs(dt) < 1e-3) {  // e constant along the rows
    double c = 0, dc_de = 0, dc_dw = 0;
    for (int b = 0; b < kRows; ++b) {
      const double t = (e - g_rows * ((b + 0.5) / kRows - 0.5)) * inv_w;
      c += StepClamped(t);
      const double sl = std::fabs(t) < 1 ? StepSlope(t) : 0.0;
      dc_de += sl * inv_w;
      dc_dw -= sl * t * inv_w;
    }
    o.c = c / kRows;
    o.dc_de = dc_de / kRows;
    o.dc_dw = dc_dw / kRows;
    return o;
  }
  double sp = 0, ss = 0, sst = 0;  // over the rows: p1 - p2, s1 - s2, s1 t1 - s2 t2
  for (int b = 0; b < kRows; ++b) {
    const double eb = e - g_rows * ((b + 0.5) / kRows - 0.5);
    const double t1 = (eb + 0.5 * g_exact) * inv_w, t2 = t1 - dt;
    const double s1 = StepClamped(t1), s2 = StepClamped(t2);
    sp += StepIntegral(t1) - StepIntegral(t2);
    ss += s1 - s2;
    sst += s1 * t1 - s2 * t2;
  }
  const double i_g = 1 / (g_exact * kRows);
  o.c = sp * w * i_g;  // sp / dt / kRows
  o.dc_de = ss * i_g;
  o.dc_dw = (sp - sst) * i_g;
  return o;
}

double Evaluate(const std::vector<Pixel>& px, const Vec& q, Mat* h, Vec* grad, double* contrast) {
  const double x0 = q[0], y0 = q[1], L = q[6];
  const double inv_w = 1 / q[5];
  double cost = 0, ck = 0, cs = 0;
  double H[kParams][kParams] = {};
  double G[kParams] = {};
  for (const Pixel& p : px) {
    const double plane = q[7] + q[8] * p.dx + q[9] * p.dy;
    const double k = L - p.g - plane;  // the seed's contrast over this pixel's background
    const double u = p.dx - x0, v = p.dy - y0;
    const Cover cv = PixelCover(u, v, q[2], q[3], q[4], q[5], inv_w);
    const double c = cv.c, dc_de = cv.dc_de, dc_dw = cv.dc_dw;
    const double res = p.d - (plane * (1 - c) + c * (L - p.g));
    cost += res * res;
    ck += c * k;
    cs += c;
    if (!h) continue;
    const double oc = 1 - c;
    if (dc_de == 0 && dc_dw == 0) {
      // Inside or outside the edge: the level or the plane alone (a sparse row of J).
      if (c == 1) {
        H[6][6] += 1;
        G[6] += res;
      } else {
        const double fr[3] = {oc, oc * p.dx, oc * p.dy};
        for (int i = 0; i < 3; ++i) {
          for (int j = i; j < 3; ++j) H[7 + i][7 + j] += fr[i] * fr[j];
          G[7 + i] += fr[i] * res;
          H[6][7 + i] += c * fr[i];
        }
        H[6][6] += c * c;
        G[6] += c * res;
      }
      continue;
    }
    const double kc = k * dc_de, fr = cv.fr;
    const double j[kParams] = {kc * cv.ex,
                               kc * cv.ey,
                               kc * fr * u * u * 0.5,
                               kc * fr * u * v,
                               kc * fr * v * v * 0.5,
                               k * dc_dw,
                               c,
                               oc,
                               oc * p.dx,
                               oc * p.dy};
    for (int i = 0; i < kParams; ++i) {
      for (int jj = i; jj < kParams; ++jj) H[i][jj] += j[i] * j[jj];
      G[i] += j[i] * res;
    }
  }
  if (h) {
    for (int i = 0; i < kParams; ++i) {
      (*grad)[i] = G[i];
      for (int jj = i; jj < kParams; ++jj) (*h)(i, jj) = (*h)(jj, i) = H[i][jj];
    }
  }
  if (contrast) *contrast = cs > 0 ? ck / cs : 0;
  return cost;
}

// The centre's diagonal entries of h^-1 (one LDLT, two solves; the standard errors and the stop
// rule need no more of the inverse).
void Centre(const Mat& h, double* h00, double* h11) {
  const Eigen::LDLT<Mat> ldlt(h);
  *h00 = ldlt.solve(Vec::Unit(0))[0];
  *h11 = ldlt.solve(Vec::Unit(1))[1];
}

}  // namespace

DiscCentre FitDiscCentre(const BlobPixels& pixels, const DiscStart& s, int max_iterations,
                         double max_shift_px) {
  DiscCentre out;
  const double a = s.semi_major_px, b = s.semi_minor_px;
  if (!(a > 0 && b > 0 && s.noise_var > 0)) return out;
  const double ct = std::cos(s.angle_rad), st = std::sin(s.angle_rad);
  // The fitted pixels: inside the outline grown by reach_px, without other blobs.
  const double ao = a + s.reach_px, bo = b + s.reach_px;
  std::vector<Pixel> px;
  px.reserve(static_cast<std::size_t>(pixels.rect.area()));
  for (int y = 0; y < pixels.rect.height; ++y) {
    const float* d = pixels.residual.ptr<float>(y);
    const float* g = pixels.background.ptr<float>(y);
    const unsigned char* o = pixels.other.empty() ? nullptr : pixels.other.ptr<unsigned char>(y);
    for (int x = 0; x < pixels.rect.width; ++x) {
      if (o && o[x]) continue;
      const double dx = pixels.rect.x + x - s.x_px, dy = pixels.rect.y + y - s.y_px;
      const double u = dx * ct + dy * st, v = -dx * st + dy * ct;
      if (u * u / (ao * ao) + v * v / (bo * bo) > 1) continue;
      px.push_back({static_cast<float>(dx), static_cast<float>(dy), d[x], g[x]});
    }
  }
  if (px.size() < 3 * kParams) return out;
  Vec q;
  Mat h, ht;
  Vec grad, gt;
  const DiscShape& warm = s.warm;
  if (warm.valid) {
    q << 0, 0, warm.form_a, warm.form_b, warm.form_c, std::max(warm.edge_px, kMinEdge), warm.level,
        warm.plane0, warm.plane_x, warm.plane_y;
  }
  if (!warm.valid || !ValidShape(q)) {
    q << 0, 0, ct * ct / (a * a) + st * st / (b * b), ct * st * (1 / (a * a) - 1 / (b * b)),
        st * st / (a * a) + ct * ct / (b * b), 0.2, 0, 0, 0, 0;
    Evaluate(px, q, &h, &grad, nullptr);
    // The level and the plane enter the model linearly: their least-squares values for the
    // start's outline in one step.
    const Eigen::Matrix4d hl = h.bottomRightCorner<4, 4>();
    const Eigen::Vector4d lin = hl.ldlt().solve(grad.tail<4>());
    if (!lin.allFinite()) return out;
    q.tail<4>() = lin;
  }
  double contrast = 0, contrast_t = 0;
  double cost = Evaluate(px, q, &h, &grad, &contrast);
  double lambda = 1e-3;
  bool converged = false;
  // The centre's entries of h^-1, and whether they are those of the current h.
  double h00 = 0, h11 = 0;
  bool h_current = false;
  int it = 0;
  for (; it < max_iterations && !converged; ++it) {
    // A step of the centre below a quarter of its standard error ends the iteration (at the
    // minimum the noise makes any step a tie).
    Centre(h, &h00, &h11);
    h_current = true;
    const double tiny = std::max(1e-4, 0.25 * std::sqrt(s.noise_var * std::max(h00, h11)));
    bool accepted = false;
    while (!accepted && lambda < 1e8) {
      Mat damped = h;
      damped.diagonal() *= 1 + lambda;
      Vec step = damped.ldlt().solve(grad);
      if (q[5] + step[5] < kMinEdge) {
        // The edge at its floor: the other parameters' step with the edge held there.
        const double s5 = kMinEdge - q[5];
        Vec rhs = grad - damped.col(5) * s5;
        damped.row(5).setZero();
        damped.col(5).setZero();
        damped(5, 5) = 1;
        rhs[5] = s5;
        step = damped.ldlt().solve(rhs);
      }
      if (!step.allFinite()) return out;
      const bool small = std::max(std::fabs(step[0]), std::fabs(step[1])) < tiny;
      Vec qt = q + step;
      qt[5] = std::max(qt[5], kMinEdge);
      if (small && lambda < 1e-2 && ValidShape(qt)) {
        // Converged: the last, negligible step is taken without another pass (the curvature
        // for the standard errors is that of the point before it).
        q = qt;
        converged = true;
        break;
      }
      if (ValidShape(qt)) {
        // The trial point's derivatives with its cost: an accepted step (the rule) needs no
        // second pass over the pixels.
        const double cost_t = Evaluate(px, qt, &ht, &gt, &contrast_t);
        if (cost_t <= cost) {
          q = qt;
          cost = cost_t;
          contrast = contrast_t;
          h = ht;
          grad = gt;
          h_current = false;
          lambda = std::max(1e-7, lambda * 0.25);
          accepted = true;
          converged = small;
          continue;
        }
      }
      if (small) {
        converged = true;
        break;
      }
      lambda *= 8;
    }
    if (!accepted && !converged) break;
  }
  if (!converged) return out;
  // The contrast and the cost are those of the last point evaluated: the final step is below a
  // quarter of the centre's standard error (a change of the cost far below its noise), and
  // another pass over the pixels for it would cost a third of a warm-started fit.
  if (!(contrast > 0) || std::hypot(q[0], q[1]) > max_shift_px) return out;
  // The fitted outline's semi-axes (eigenvalues 1 / axis^2 of the quadratic form): a seed's,
  // not a smear over the fitted region or a point.
  const double tr = 0.5 * (q[2] + q[4]);
  const double disc = std::sqrt(0.25 * (q[2] - q[4]) * (q[2] - q[4]) + q[3] * q[3]);
  const double minor = 1 / std::sqrt(tr + disc), major = 1 / std::sqrt(tr - disc);
  if (!(minor >= 0.25 && major <= a + s.reach_px)) return out;
  // The curvature's standard errors count the noise alone. A residual above the noise is the
  // model's mismatch (a motion-blurred stadium fitted by an ellipse, a sharp edge by the
  // floored step), which moves the centre with the pixel phase as noise would: the variances
  // are scaled by sqrt(chi2). Measured (tests/tracking/centroid_test.cc, 60 frames each), the
  // measured scatter / sigma_px: 2.5 px blur (mean chi2 6.7) 1.37 -> 0.86; render defaults with
  // 1 px blur (chi2 1.5) 1.11 -> 1.02; the bench's scenes (chi2 0.99-1.03) unchanged. The full
  // chi2 would overstate the blurred seed's error 1.6 times.
  const double dof = std::max<double>(1.0, static_cast<double>(px.size()) - kParams);
  out.chi2 = cost / (s.noise_var * dof);
  if (!h_current) Centre(h, &h00, &h11);
  const double scale = s.noise_var * std::sqrt(std::max(1.0, out.chi2));
  const double var_x = scale * h00, var_y = scale * h11;
  if (!(var_x > 0 && var_y > 0 && std::isfinite(var_x) && std::isfinite(var_y))) return out;
  out.ok = true;
  out.x_px = s.x_px + q[0];
  out.y_px = s.y_px + q[1];
  out.var_x = var_x;
  out.var_y = var_y;
  out.edge_px = q[5];
  out.iterations = it;
  out.shape.valid = true;
  out.shape.form_a = q[2];
  out.shape.form_b = q[3];
  out.shape.form_c = q[4];
  out.shape.edge_px = q[5];
  out.shape.level = q[6];
  out.shape.plane0 = q[7] + q[8] * q[0] + q[9] * q[1];
  out.shape.plane_x = q[8];
  out.shape.plane_y = q[9];
  return out;
}

}  // namespace disc
