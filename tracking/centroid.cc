#include "tracking/centroid.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <memory>

namespace disc {
namespace {

// Parameters: centre offset from the start (0, 1), the outline's quadratic form
// rho^2 = A u^2 + 2 B u v + C v^2 about the centre (2, 3, 4; rho = 1 on the outline, well
// conditioned for a round seed, unlike axes and an angle), the edge's half-width (5), the seed
// level (6) and the background plane about the start (7, 8, 9).
constexpr int kParams = 10;
using Vec = Eigen::Matrix<double, kParams, 1>;
using Mat = Eigen::Matrix<double, kParams, kParams>;

// The per-pixel passes run in single precision, kLanes independent partial sums (vector lanes:
// SSE2 in the generic x86-64 build, AVX2 in Evaluate's AVX2 copy: 8 floats), over arrays padded
// to a multiple of kLanes. The lanes' sums are moved into double every kBlock pixels (a float sum
// of at most kBlock / kLanes terms: a relative error below 1e-6, far below the noise's effect on
// the centre), and double from there on. Single precision is ample for the pixels themselves: the
// offsets from the start (below 16 px) carry 1e-6 px, the distance from the outline as much.
constexpr int kLanes = 8;
constexpr int kBlock = 16 * kLanes;
// Before a loop whose arrays do not overlap: vectorised without run-time overlap checks (GCC
// gives up on a loop that would need more than 10 of them, as the per-pixel loops here would).
#if defined(__GNUC__) && !defined(__clang__)
#define DISC_DISTINCT_ARRAYS _Pragma("GCC ivdep")
#else
#define DISC_DISTINCT_ARRAYS
#endif
inline int Padded(int n) { return (n + kLanes - 1) / kLanes * kLanes; }
// Adds kLanes partial sums into `total` (double) and clears them.
inline void Flush(float* a, double* total) {
  for (int l = 0; l < kLanes; ++l) {
    *total += a[l];
    a[l] = 0;
  }
}

// The fitted pixels, one array per quantity (the evaluation runs over them in vector lanes),
// each of `capacity` >= Padded(n) entries in one allocation (left uninitialised: every entry
// read is written first).
struct Pixels {
  explicit Pixels(int capacity)
      : buf(new float[4 * static_cast<std::size_t>(capacity)]),
        dx(buf.get()),
        dy(dx + capacity),
        d(dy + capacity),
        g(d + capacity) {}
  std::unique_ptr<float[]> buf;
  float *dx, *dy;  // from the start centre
  float *d, *g;    // residual and median background
  int n = 0;
};

// Edge step: 1 inside, 0 outside, a cubic (C1) step over [-1, 1] of t = distance / half-width
// (exposure blur and optics; its derivative, the edge profile, is a parabola: compact, as a
// box-filtered edge is, where a Gaussian edge has tails the pixels do not show). Taken of t
// clamped to [-1, 1] (no branches), the step is exactly 1 below -1 and 0 above 1, its slope
// exactly 0 beyond.
inline float Step(float t) { return 0.5f - 0.75f * t + 0.25f * t * t * t; }
inline float StepSlope(float t) { return -0.75f * (1.0f - t * t); }
inline float Clamp1(float t) { return std::min(1.0f, std::max(-1.0f, t)); }
// The step's integral of t (t itself below -1, 0 above 1; the polynomial is -1 at -1, 0 at 1).
inline float StepIntegral(float t) {
  const float tc = Clamp1(t), t2 = tc * tc;
  return 0.5f * tc - 0.375f * t2 + 0.0625f * t2 * t2 - 0.1875f + std::min(0.0f, t - tc);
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

// The iteration stops at a step of the centre below this fraction of its standard error, and
// takes that step without a pass to confirm it (at the minimum the noise makes any step a tie).
// Tried and not kept: 0.5 and 1.0 (2.31 and 2.02 iterations per warm fit instead of 2.69 in a
// loop of fits of 3 and 6.25 px seeds, within 0.037 and 0.043 of the standard error RMS of the
// fits run to 0.001 of it), but bench_tracking --centroids then measured the dim scenes 0.003-
// 0.011 farther from the Cramer-Rao bound (the stopping point's error is not independent of the
// noise); at 1.0 the look-back's points differ from the forward pass's by 0.14 sigma_px.
constexpr double kStopFraction = 0.25;

bool ValidShape(const Vec& q) {
  return q[2] > 0 && q[4] > 0 && q[2] * q[4] - q[3] * q[3] > 0 && q[5] <= 3.0;
}

// Per-pixel intermediate values of one evaluation, kept across the evaluations of one fit (one
// allocation per fit, left uninitialised: every entry read is written first).
struct Scratch {
  explicit Scratch(int np)
      : buf(new float[(11 + kParams) * static_cast<std::size_t>(np)]),
        idx_buf(new int[np]),
        e(buf.get()),
        ex(e + np),
        ey(ex + np),
        fr(ey + np),
        edge(fr + np),
        res(edge + np),
        in(res + np),
        out(in + np),
        k_in(out + np),
        jres(k_in + np),
        jck(jres + np),
        jac(jck + np),
        idx(idx_buf.get()) {}
  std::unique_ptr<float[]> buf;
  std::unique_ptr<int[]> idx_buf;
  // Every pixel: the distance e from the outline, d e / d x0, d e / d y0, d e / d rho / rho; 1 on
  // the edge, else 0; off the edge, the residual and 1 inside (out: outside), and k inside.
  float *e, *ex, *ey, *fr, *edge, *res, *in, *out, *k_in;
  // The edge's pixels: their residuals, coverage x contrast and rows of J (row i at i x the
  // padded pixel count), and their indices into the pixels.
  float *jres, *jck, *jac;
  int* idx;
};

// Sum of squared residuals at q, J^T J in `h` and J^T r in `grad` (J: derivatives of the model).
// `contrast`: the coverage-weighted mean of L - background (> 0 for a seed).
//
// Coverage of a pixel: the distance from the outline is taken along the radius from the centre,
// e = r - r / rho (the outline's radius in that direction is r / rho), at the pixel's centre and
// to first order across the pixel (the edge straight within one pixel). The derivatives of the
// shape parameters leave out the turn of that first-order term with the parameters (a 1/radius
// effect on the sub-points' spread only): the fit then solves J'^T r = 0 with a J' that differs
// from J by a term uncorrelated with the noise, which costs no bias.
//
// Off the edge (farther from the outline than the step's half-width plus half of e's range over
// the pixel) the coverage is exactly 1 or 0 and its derivatives 0: such a pixel's row of J has
// the level or the plane alone, and its sums into J^T J are those of 1, dx, dy and their
// products. So the pixels are passed over twice, each pass free of branches and vectorised: all
// of them for e and the sums off the edge, then the edge's (0.43 of them in a loop of fits on
// 3 and 6.25 px seeds) for the coverage averaged over the pixel and their full rows of J, whose
// J^T J is summed kLanes pixels at a time, all of it in single precision (see kLanes). The
// partial sums are the same in both copies of the function (no fused multiply-add), which give
// the same bits.
#if defined(__GNUC__) && defined(__x86_64__)
__attribute__((target_clones("avx2", "default")))
#endif
double
Evaluate(const Pixels& px, const Vec& q, Scratch* sc, Mat* h, Vec* grad, double* contrast) {
  const float x0 = static_cast<float>(q[0]), y0 = static_cast<float>(q[1]);
  const float A = static_cast<float>(q[2]), B = static_cast<float>(q[3]);
  const float C = static_cast<float>(q[4]), w = static_cast<float>(q[5]);
  const float L = static_cast<float>(q[6]), p0 = static_cast<float>(q[7]);
  const float p1 = static_cast<float>(q[8]), p2 = static_cast<float>(q[9]);
  const float inv_w = 1 / w;
  const int n = px.n, np = Padded(n);
  const float *dx = px.dx, *dy = px.dy, *d = px.d, *g = px.g;
  float *e = sc->e, *ex = sc->ex, *ey = sc->ey, *fr = sc->fr;
  float *edge = sc->edge, *res = sc->res, *in = sc->in, *out = sc->out, *k_in = sc->k_in;
  DISC_DISTINCT_ARRAYS
  for (int i = 0; i < np; ++i) {
    const float u = dx[i] - x0, v = dy[i] - y0;
    const float r = std::sqrt(u * u + v * v);
    const float rho = std::sqrt(A * u * u + 2 * B * u * v + C * v * v);
    const float irho = 1 / rho, ir = 1 / r;
    const float ei = r - r * irho;
    const float f = r * irho * irho;                                // d e / d rho
    const float gr = 1 - irho;                                      // d e / d r
    const float exi = -(gr * u * ir + f * (A * u + B * v) * irho);  // -(d e / d pixel x)
    const float eyi = -(gr * v * ir + f * (B * u + C * v) * irho);
    // Half of e's range over the pixel (below 1.5 px unless the outline is a needle).
    const float across = std::min(1.5f, 0.5f * (std::fabs(exi) + std::fabs(eyi)));
    // No direction at the centre: inside. (Selects: the loop stays free of branches.)
    const bool centre = r < 1e-6f;
    const float on_edge = centre ? 0.0f : std::fabs(ei) < w + across ? 1.0f : 0.0f;
    const float c = centre ? 1.0f : ei < 0 ? 1.0f : 0.0f;
    const float plane = p0 + p1 * dx[i] + p2 * dy[i];
    e[i] = ei;
    ex[i] = exi;
    ey[i] = eyi;
    fr[i] = f * irho;
    edge[i] = on_edge;
    res[i] = d[i] - (plane * (1 - c) + c * (L - g[i]));
    in[i] = (1 - on_edge) * c;
    out[i] = (1 - on_edge) * (1 - c);
    k_in[i] = in[i] * (L - g[i] - plane);
  }
  for (int i = n; i < np; ++i) edge[i] = res[i] = in[i] = out[i] = k_in[i] = 0;
  // The sums off the edge: 0 the cost; inside 1 the count, 2 the residuals, 3 the contrasts;
  // outside 4-9 those of 1, dx, dy, dx^2, dx dy, dy^2, 10-12 the residual x (1, dx, dy).
  constexpr int kOff = 13;
  double off[kOff] = {};
  float s[kOff][kLanes] = {};
  for (int p = 0; p < np; p += kLanes) {
    for (int l = 0; l < kLanes; ++l) {
      const int i = p + l;
      const float oi = out[i], ii = in[i], ri = res[i];
      s[0][l] += (oi + ii) * ri * ri;
      s[1][l] += ii;
      s[2][l] += ii * ri;
      s[3][l] += k_in[i];
      s[4][l] += oi;
      s[5][l] += oi * dx[i];
      s[6][l] += oi * dy[i];
      s[7][l] += oi * dx[i] * dx[i];
      s[8][l] += oi * dx[i] * dy[i];
      s[9][l] += oi * dy[i] * dy[i];
      s[10][l] += oi * ri;
      s[11][l] += oi * ri * dx[i];
      s[12][l] += oi * ri * dy[i];
    }
    if ((p + kLanes) % kBlock == 0 || p + kLanes == np)
      for (int t = 0; t < kOff; ++t) Flush(s[t], &off[t]);
  }

  // The edge's pixels, their indices packed (the padding repeats pixel 0; its rows are zeroed).
  int* idx = sc->idx;
  int m = 0;
  for (int i = 0; i < n; ++i) {
    idx[m] = i;
    m += edge[i] != 0;
  }
  const int mp = Padded(m);
  for (int j = m; j < mp; ++j) idx[j] = 0;
  float *jac = sc->jac, *jres = sc->jres, *jck = sc->jck;
  const int stride = np;
  // Row j of J, its residual and coverage x contrast from the pixel's coverage.
  auto row = [&](int j, float c, float dc_de, float dc_dw) {
    const int i = idx[j];
    const float u = dx[i] - x0, v = dy[i] - y0;
    const float plane = p0 + p1 * dx[i] + p2 * dy[i];
    const float k = L - g[i] - plane;  // the seed's contrast over this pixel's background
    const float oc = 1 - c;
    const float kc = k * dc_de, kf = kc * fr[i];
    jres[j] = d[i] - (plane * oc + c * (L - g[i]));
    jck[j] = c * k;
    jac[0 * stride + j] = kc * ex[i];
    jac[1 * stride + j] = kc * ey[i];
    jac[2 * stride + j] = kf * u * u * 0.5f;
    jac[3 * stride + j] = kf * u * v;
    jac[4 * stride + j] = kf * v * v * 0.5f;
    jac[5 * stride + j] = k * dc_dw;
    jac[6 * stride + j] = c;
    jac[7 * stride + j] = oc;
    jac[8 * stride + j] = oc * dx[i];
    jac[9 * stride + j] = oc * dy[i];
  };
  // The pixel's area: exact along the axis in which e changes faster, kRows rows across the
  // other (the midpoint rule). Offset of row b from the pixel's centre, in pixels.
  auto row_offset = [](int b) { return (b + 0.5f) / kRows - 0.5f; };
  // e's change across the pixel along the axis taken exactly, and along the rows' axis.
  struct Axes {
    float exact, rows;
  };
  auto axes = [&](int i) {
    const bool along_x = std::fabs(ex[i]) >= std::fabs(ey[i]);
    return Axes{along_x ? ex[i] : ey[i], along_x ? ey[i] : ex[i]};
  };
  constexpr float kFlat = 1e-3f;  // |t1 - t2| below it: e constant along the rows
  int flats = 0;
  DISC_DISTINCT_ARRAYS
  for (int j = 0; j < mp; ++j) {
    const int i = idx[j];
    const float ei = e[i];
    const Axes ax = axes(i);
    const float g_exact = ax.exact, g_rows = ax.rows;
    // The row's average of the step, t from t1 to t2 (its ends; t1 - t2 = g_exact / w, the same
    // for every row: one division per pixel).
    const float dt = g_exact * inv_w;
    float sp = 0, ss = 0, sst = 0;  // over the rows: p1 - p2, s1 - s2, s1 t1 - s2 t2
#pragma GCC unroll 4
    for (int b = 0; b < kRows; ++b) {
      const float t1 = (ei - g_rows * row_offset(b) + 0.5f * g_exact) * inv_w, t2 = t1 - dt;
      const float s1 = Step(Clamp1(t1)), s2 = Step(Clamp1(t2));
      sp += StepIntegral(t1) - StepIntegral(t2);
      ss += s1 - s2;
      sst += s1 * t1 - s2 * t2;
    }
    flats += std::fabs(dt) < kFlat;
    const float i_g = 1 / (g_exact * kRows);
    row(j, sp * w * i_g, ss * i_g, (sp - sst) * i_g);  // c = sp / dt / kRows
  }
  // Where e is constant along the rows (the ends' difference vanishes; not near a seed-like
  // outline, where |grad e| is about 1): the step at each row's centre.
  for (int j = 0; flats > 0 && j < m; ++j) {
    const int i = idx[j];
    const Axes ax = axes(i);
    const float g_rows = ax.rows;
    if (!(std::fabs(ax.exact * inv_w) < kFlat)) continue;
    float c = 0, sl = 0, slt = 0;
    for (int b = 0; b < kRows; ++b) {
      const float t = (e[i] - g_rows * row_offset(b)) * inv_w, s_b = StepSlope(Clamp1(t));
      c += Step(Clamp1(t));
      sl += s_b;
      slt += s_b * t;
    }
    row(j, c / kRows, sl * inv_w / kRows, -slt * inv_w / kRows);
  }
  for (int j = m; j < mp; ++j) {
    jres[j] = jck[j] = 0;
    for (int t = 0; t < kParams; ++t) jac[t * stride + j] = 0;
  }
  // J^T J (upper triangle) and J^T r over the edge, kLanes pixels at a time.
  double hd[kParams][kParams] = {}, gd[kParams] = {}, ed[3] = {};
  float hs[kParams][kParams][kLanes] = {};
  float gs[kParams][kLanes] = {};
  float es[3][kLanes] = {};  // cost, coverage x contrast, coverage
  for (int p = 0; p < mp; p += kLanes) {
    float jb[kParams][kLanes];
    for (int t = 0; t < kParams; ++t)
      for (int l = 0; l < kLanes; ++l) jb[t][l] = jac[t * stride + p + l];
    for (int t = 0; t < kParams; ++t) {
      for (int t2 = t; t2 < kParams; ++t2)
        for (int l = 0; l < kLanes; ++l) hs[t][t2][l] += jb[t][l] * jb[t2][l];
      for (int l = 0; l < kLanes; ++l) gs[t][l] += jb[t][l] * jres[p + l];
    }
    for (int l = 0; l < kLanes; ++l) {
      es[0][l] += jres[p + l] * jres[p + l];
      es[1][l] += jck[p + l];
      es[2][l] += jb[6][l];
    }
    if ((p + kLanes) % kBlock == 0 || p + kLanes == mp) {
      for (int t = 0; t < kParams; ++t) {
        Flush(gs[t], &gd[t]);
        for (int t2 = t; t2 < kParams; ++t2) Flush(hs[t][t2], &hd[t][t2]);
      }
      for (int t = 0; t < 3; ++t) Flush(es[t], &ed[t]);
    }
  }
  for (int t = 0; t < kParams; ++t) {
    (*grad)[t] = gd[t];
    for (int t2 = t; t2 < kParams; ++t2) (*h)(t, t2) = hd[t][t2];
  }
  // Off the edge: the level's and the plane's sums.
  (*h)(6, 6) += off[1];
  (*grad)[6] += off[2];
  (*h)(7, 7) += off[4];
  (*h)(7, 8) += off[5];
  (*h)(7, 9) += off[6];
  (*h)(8, 8) += off[7];
  (*h)(8, 9) += off[8];
  (*h)(9, 9) += off[9];
  (*grad)[7] += off[10];
  (*grad)[8] += off[11];
  (*grad)[9] += off[12];
  for (int t = 0; t < kParams; ++t)
    for (int t2 = t + 1; t2 < kParams; ++t2) (*h)(t2, t) = (*h)(t, t2);
  const double ck = ed[1] + off[3], cs = ed[2] + off[1];
  if (contrast) *contrast = cs > 0 ? ck / cs : 0;
  return off[0] + ed[0];
}

// Cholesky factorisation of a 10x10 symmetric positive definite matrix, written out for the
// fixed size: Eigen's LDLT (pivoted, run-time loops) took a quarter of a warm-started fit's
// time, three factorisations and their solves per fit (perf of a loop of fits). The damped and
// the undamped curvature are positive definite where the fit is defined; a non-positive pivot (a
// parameter the pixels do not determine) gives non-finite solutions, which the caller rejects,
// as it did LDLT's. The parameters are factorised in the order 2-9, 0, 1 (L L^T = P h P^T):
// the centre's entries of h^-1, all the stop rule and the standard errors need, are then those
// of L's last two rows (h^-1 = P^T L^-T L^-1 P, and L^-1's last 2x2 block is that of L's
// inverse), without a substitution.
class Cholesky {
 public:
  explicit Cholesky(const Mat& h) {
    for (int j = 0; j < kParams; ++j) {
      double djj = h(kOrder[j], kOrder[j]);
      for (int k = 0; k < j; ++k) djj -= l_[j][k] * l_[j][k];
      const double ljj = std::sqrt(djj);  // NaN for a negative pivot: non-finite solutions
      inv_diag_[j] = 1 / ljj;
      for (int i = j + 1; i < kParams; ++i) {
        double lij = h(kOrder[i], kOrder[j]);
        for (int k = 0; k < j; ++k) lij -= l_[i][k] * l_[j][k];
        l_[i][j] = lij * inv_diag_[j];
      }
    }
  }
  // h^-1 b.
  Vec Solve(const Vec& b) const {
    double z[kParams];
    for (int i = 0; i < kParams; ++i) {
      double zi = b[kOrder[i]];
      for (int k = 0; k < i; ++k) zi -= l_[i][k] * z[k];
      z[i] = zi * inv_diag_[i];
    }
    double y[kParams];
    for (int i = kParams - 1; i >= 0; --i) {
      double yi = z[i];
      for (int k = i + 1; k < kParams; ++k) yi -= l_[k][i] * y[k];
      y[i] = yi * inv_diag_[i];
    }
    Vec x;
    for (int i = 0; i < kParams; ++i) x[kOrder[i]] = y[i];
    return x;
  }
  // The centre's diagonal entries of h^-1 (x: parameter 0, y: parameter 1, the last two rows):
  // L^-1's last 2x2 block is [[1 / l88, 0], [-l98 / (l88 l99), 1 / l99]].
  double InverseX() const {
    const double a = inv_diag_[8], c = -l_[9][8] * inv_diag_[8] * inv_diag_[9];
    return a * a + c * c;
  }
  double InverseY() const { return inv_diag_[9] * inv_diag_[9]; }

 private:
  static constexpr int kOrder[kParams] = {2, 3, 4, 5, 6, 7, 8, 9, 0, 1};
  double l_[kParams][kParams];  // lower triangle below the diagonal
  double inv_diag_[kParams];    // 1 / L(j, j)
};

}  // namespace

DiscCentre FitDiscCentre(const BlobPixels& pixels, const DiscStart& s, int max_iterations,
                         double max_shift_px) {
  DiscCentre out;
  const double a = s.semi_major_px, b = s.semi_minor_px;
  if (!(a > 0 && b > 0 && s.noise_var > 0)) return out;
  const double ct = std::cos(s.angle_rad), st = std::sin(s.angle_rad);
  // The fitted pixels: inside the outline grown by reach_px, without other blobs.
  const double ao = a + s.reach_px, bo = b + s.reach_px;
  const double iao2 = 1 / (ao * ao), ibo2 = 1 / (bo * bo);
  Pixels px(Padded(pixels.rect.area()));
  int n = 0;
  // Each row's pixels inside lie in one run: its ends from the quadratic in dx (the outline
  // P dx^2 + 2 Q dx dy + R dy^2 = 1), widened by a pixel, where the test above decides; the
  // pixels between the ends' two are inside without a test (their value is below 1 by far more
  // than rounding). A test of every pixel of the patch, branching on each, took a tenth of a
  // warm-started fit.
  const double qp = ct * ct * iao2 + st * st * ibo2, qq = ct * st * (iao2 - ibo2);
  const double qr = st * st * iao2 + ct * ct * ibo2;
  auto inside = [&](double dx, double dy) {
    const double u = dx * ct + dy * st, v = -dx * st + dy * ct;
    return u * u * iao2 + v * v * ibo2 <= 1;
  };
  for (int y = 0; y < pixels.rect.height; ++y) {
    const double dy = pixels.rect.y + y - s.y_px;
    const double disc = qq * qq * dy * dy - qp * (qr * dy * dy - 1);
    if (!(disc >= 0)) continue;
    const double root = std::sqrt(disc);
    const double x_c = s.x_px - pixels.rect.x;  // the centre in the row's pixel index
    const double lo = x_c + (-qq * dy - root) / qp, hi = x_c + (-qq * dy + root) / qp;
    const int x0 = std::max(0, static_cast<int>(std::ceil(lo)) - 1);
    const int x1 = std::min(pixels.rect.width - 1, static_cast<int>(std::floor(hi)) + 1);
    const float* d = pixels.residual.ptr<float>(y);
    const float* g = pixels.background.ptr<float>(y);
    const unsigned char* o = pixels.other.empty() ? nullptr : pixels.other.ptr<unsigned char>(y);
    auto take = [&](int x, bool test) {
      const double dx = pixels.rect.x + x - s.x_px;
      if ((o && o[x]) || (test && !inside(dx, dy))) return;
      px.dx[n] = static_cast<float>(dx);
      px.dy[n] = static_cast<float>(dy);
      px.d[n] = d[x];
      px.g[n] = g[x];
      ++n;
    };
    // The ends' two pixels each side tested, the run between them not (in order of x).
    for (int x = x0; x <= std::min(x0 + 1, x1); ++x) take(x, true);
    // The middle without other blobs (nearly always): copied without a branch per pixel.
    unsigned char any_other = 0;
    for (int x = x0 + 2; o && x <= x1 - 2; ++x) any_other |= o[x];
    if (any_other) {
      for (int x = x0 + 2; x <= x1 - 2; ++x) take(x, false);
    } else {
      const float fdy = static_cast<float>(dy);
      const double dx0 = pixels.rect.x - s.x_px;
      for (int x = x0 + 2, k = n; x <= x1 - 2; ++x, ++k) {
        px.dx[k] = static_cast<float>(dx0 + x);
        px.dy[k] = fdy;
        px.d[k] = d[x];
        px.g[k] = g[x];
      }
      n += std::max(0, x1 - 3 - x0);
    }
    for (int x = std::max(x0 + 2, x1 - 1); x <= x1; ++x) take(x, true);
  }
  px.n = n;
  if (n < 3 * kParams) return out;
  // The padding: copies of the first pixel (their sums are zeroed).
  const int np = Padded(n);
  for (int i = n; i < np; ++i) {
    px.dx[i] = px.dx[0];
    px.dy[i] = px.dy[0];
    px.d[i] = px.d[0];
    px.g[i] = px.g[0];
  }
  Scratch sc(np);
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
    Evaluate(px, q, &sc, &h, &grad, nullptr);
    // The level and the plane enter the model linearly: their least-squares values for the
    // start's outline in one step.
    const Eigen::Matrix4d hl = h.bottomRightCorner<4, 4>();
    const Eigen::Vector4d lin = hl.ldlt().solve(grad.tail<4>());
    if (!lin.allFinite()) return out;
    q.tail<4>() = lin;
  }
  double contrast = 0, contrast_t = 0;
  double cost = Evaluate(px, q, &sc, &h, &grad, &contrast);
  double lambda = 1e-3;
  bool converged = false;
  int it = 0;
  for (; it < max_iterations && !converged; ++it) {
    bool accepted = false;
    while (!accepted && lambda < 1e8) {
      Mat damped = h;
      damped.diagonal() *= 1 + lambda;
      const Cholesky chol(damped);
      Vec step = chol.Solve(grad);
      // A step of the centre below kStopFraction of its standard error (from the damped
      // factorisation: the stop rule needs no exact inverse) ends the iteration.
      const double h00 = chol.InverseX(), h11 = chol.InverseY();
      const double tiny =
          std::max(1e-4, kStopFraction * std::sqrt(s.noise_var * std::max(h00, h11)));
      if (q[5] + step[5] < kMinEdge) {
        // The edge at its floor: the other parameters' step with the edge held there.
        const double s5 = kMinEdge - q[5];
        Vec rhs = grad - damped.col(5) * s5;
        damped.row(5).setZero();
        damped.col(5).setZero();
        damped(5, 5) = 1;
        rhs[5] = s5;
        step = Cholesky(damped).Solve(rhs);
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
        const double cost_t = Evaluate(px, qt, &sc, &ht, &gt, &contrast_t);
        if (cost_t <= cost) {
          q = qt;
          cost = cost_t;
          contrast = contrast_t;
          h = ht;
          grad = gt;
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
  // The contrast and the cost are those of the last point evaluated: the final step is below
  // kStopFraction of the centre's standard error (a change of the cost far below its noise), and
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
  const double dof = std::max<double>(1.0, static_cast<double>(px.n) - kParams);
  out.chi2 = cost / (s.noise_var * dof);
  const Cholesky chol(h);
  const double h00 = chol.InverseX(), h11 = chol.InverseY();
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
