// Model-fitted centre of one seed (issue 14, part 2): the detector's centroid estimate.
//
// The seed is modelled as the renderer and a real backlit or lit seed make it: an opaque,
// centrally symmetric blob over the local background,
//   frame = (G + p) (1 - c) + L c,
// with G the median background, p = p0 + p1 dx + p2 dy the plane the median background leaves
// over, L the seed's grey level and c the seed's coverage of the pixel: an ellipse (any size,
// shape and angle) whose edge is a smooth step of fitted half-width (exposure blur and optics),
// averaged over the pixel's area. The ten parameters are fitted to the pixels around the blob by
// damped Gauss-Newton (Levenberg-Marquardt, analytic derivatives) from the blob's moment
// ellipse (the level and plane from a linear least-squares step). A blurred disc, a tilted
// disc's outline and its motion-blurred stadium are all centrally symmetric, so an ellipse that
// is not their exact shape still centres on them; the least-squares fit of the position is the
// maximum-likelihood estimate under Gaussian noise and comes close to the Cramér-Rao bound
// (synthetic_camera.h PositionCramerRao) where the model fits: bench_tracking --centroids
// measured 1.03-1.11x the bound on five scenes (the aperture centroid before it: 1.66-2.48x).
// What remains is the mismatch (no noise, 0.5 px blur: 0.0016 px RMS on a 6.25 px disc,
// 0.0027 px on a 3 px one, over the pixel phase; 0.005 px with 2.5 px of blur, where the
// outline is a stadium) and the unknown level, plane and shape.
#pragma once

#include <opencv2/core.hpp>

namespace disc {

// The pixels around one blob, in the detector's signed space (polarity corrected: the seed lies
// above the background). All three images have the size of `rect`.
struct BlobPixels {
  cv::Mat residual;    // CV_32F: frame - median background
  cv::Mat background;  // CV_32F: median background
  cv::Mat other;       // CV_8U: nonzero at pixels of other blobs (left out of the fit)
  cv::Rect rect;       // the pixels' absolute position in the frame
};

// The fitted model besides the centre, for a warm start of the next fit of the same seed.
struct DiscShape {
  bool valid = false;
  // Outline: rho^2 = form_a u^2 + 2 form_b u v + form_c v^2 about the centre (u, v: image x, y
  // offsets, px; rho = 1 on the outline).
  double form_a = 0, form_b = 0, form_c = 0;
  double edge_px = 0;                           // half-width of the edge step
  double level = 0;                             // the seed's grey level (signed space)
  double plane0 = 0, plane_x = 0, plane_y = 0;  // background plane about the fitted centre
};

// Where the fit starts, and the region it uses.
struct DiscStart {
  double x_px = 0, y_px = 0;  // centre, absolute image coordinates
  // Outline: semi-axes (a along angle_rad, measured from image +x towards +y), > 0.
  double semi_major_px = 1, semi_minor_px = 1, angle_rad = 0;
  double reach_px = 4;   // the fitted pixels: the outline grown by this much
  double noise_var = 1;  // variance of one pixel of `residual` (grey levels^2), > 0
  // valid: the fit starts from this shape, level and plane (the same seed's fit on the previous
  // frame) about (x_px, y_px) instead of the moment ellipse and a linear solve for the level and
  // plane; the fitted pixels are still those of the moment ellipse above. A seed's shape changes
  // little from frame to frame: 1-2 iterations instead of 2-4.
  DiscShape warm;
};

struct DiscCentre {
  bool ok = false;  // converged to a seed-like blob near the start; else the rest is unset
  double x_px = 0, y_px = 0;  // fitted centre
  // Their variances (px^2): the fit's curvature and the noise, times sqrt(chi2) where the
  // residual exceeds the noise (the model's mismatch, see centroid.cc).
  double var_x = 0, var_y = 0;
  double edge_px = 0;  // fitted half-width of the edge step
  int iterations = 0;
  double chi2 = 0;  // residual sum of squares / (noise_var x degrees of freedom)
  DiscShape shape;  // valid when ok
};

// The fit described above. Not ok (the caller keeps its own estimate) when fewer than 30 pixels
// lie in the region, the iteration does not converge within `max_iterations`, the centre moves
// more than max_shift_px from the start, or the fitted outline or contrast is not a seed's
// (a minor semi-axis below 0.25 px, a major one beyond the region, a contrast <= 0).
DiscCentre FitDiscCentre(const BlobPixels& pixels, const DiscStart& start, int max_iterations = 20,
                         double max_shift_px = 1.0);

}  // namespace disc
