// A synthetic high-speed camera: in-memory seed trajectories rendered as grey frames with the
// ground truth of every seed (the test bed of the tracker; `discsim render` writes its frames).
//
// Camera model: orthographic, looking along -z onto the lab x-y plane. Image x right = lab +x,
// image y down = lab -y; lab origin at pixel `origin_px` (OpenCV coordinates, origin at the centre
// of the top-left pixel). The disc (radius R, thickness d, spin axis n) is drawn as its projected
// outline: the face ellipse with semi-axes R and R|n_z| swept by ±d/2 along n's image-plane part,
// anti-aliased by supersampling, blurred over the exposure, opaque over a background with optional
// gradient and texture, plus Gaussian noise.
#pragma once

#include <opencv2/core.hpp>
#include <vector>

namespace disc {

// One seed's trajectory in lab metres. Positions between samples are Hermite-interpolated with
// the velocities when given, else with Catmull-Rom tangents; n is interpolated linearly and
// normalised.
struct SyntheticSeed {
  std::vector<double> t_s, x_m, y_m;   // >= 2 samples, t_s increasing
  std::vector<double> vx_m_s, vy_m_s;  // empty, or one per sample
  std::vector<double> nx, ny, nz;      // spin axis; empty: face-on (a circle)
  double radius_m = 0.00125;           // > 0
  double thickness_m = 0.00046;        // >= 0
  void Validate() const;               // throws InvalidArgument naming the field
};

struct SyntheticCameraOptions {
  int width = 512, height = 256;
  double scale_m_per_px = 2e-4;
  cv::Point2d origin_px{32, 224};  // pixel of the lab origin
  double fps = 2000;               // frame k is at t0_s + k / fps
  double t0_s = 0;
  double exposure_s = 0;  // exposure centred on the frame time (motion blur); 0: instantaneous
  int blur_samples = 8;   // sub-frame positions averaged over the exposure
  int supersample = 8;    // samples per pixel side on the disc outline (anti-aliasing)
  // Grey levels as fractions of full scale (8 bit: 255, 16 bit: 65535).
  double background = 0.15;
  double gradient_x = 0, gradient_y = 0;  // background change per pixel along image x and y
  double texture = 0;         // amplitude of a smooth fixed pseudo-random background texture
  double disc_level = 0.8;    // the seed's grey level (below background: a dark seed)
  double noise_sigma = 0.01;  // Gaussian noise
  int bit_depth = 8;          // 8 (CV_8UC1 frames) or 16 (CV_16UC1)
  unsigned noise_seed = 1;
  std::vector<long> drop_frames;  // frames in which no seed is drawn (missed detections)
  void Validate() const;          // throws InvalidArgument naming the field
};

// Ground truth of one seed in one frame.
struct SeedTruth {
  long frame = 0;
  double t_s = 0;
  int seed = 0;                                 // 1-based, in the order the seeds were given
  double x_m = 0, y_m = 0;                      // lab position at t_s
  double x_px = 0, y_px = 0;                    // its projection
  double centroid_x_px = 0, centroid_y_px = 0;  // exposure-averaged centre (expected centroid)
  double semi_major_px = 0, semi_minor_px = 0;  // outline at t_s; minor includes the thickness
  double angle_deg = 0;  // major axis from image +x towards image +y, in [0, 180)
  bool visible = false;  // drawn (not dropped) and centroid inside the frame
};

class SyntheticCamera {
 public:
  // Throws InvalidArgument when the options or a seed break a rule.
  SyntheticCamera(const SyntheticCameraOptions& options, std::vector<SyntheticSeed> seeds);

  // Frames from frame 0 until the last trajectory ends.
  long FramesToEnd() const;
  double full_scale() const { return options_.bit_depth == 16 ? 65535.0 : 255.0; }

  // Renders `frame` and appends one truth row per seed whose trajectory covers the frame time.
  // Noise comes from one stream seeded with noise_seed, drawn in call order: rendering frames
  // 0, 1, 2 ... in turn reproduces `discsim render`.
  cv::Mat Render(long frame, std::vector<SeedTruth>* truth);
  // The noise-free, unrounded image of `frame` (CV_32F, grey levels of full scale); draws no noise.
  cv::Mat RenderExpected(long frame) const;

 private:
  cv::Mat Draw(long frame, std::vector<SeedTruth>* truth) const;  // CV_32F, fractions
  SyntheticCameraOptions options_;
  std::vector<SyntheticSeed> seeds_;
  cv::Mat background_;  // CV_32F, fractions of full scale
  cv::Mat noise_;
  cv::RNG rng_;
};

// Cramér-Rao bound of the image position of one seed in one frame: the smallest standard
// deviation (px, per image axis) any unbiased estimator of the seed's position can reach from
// that frame, for the camera's Gaussian noise plus the rounding to integer grey levels, with the
// background, the seed's shape, blur and level known. From the Fisher information of the
// noise-free image's derivatives with respect to a shift of the seed (central differences).
struct PositionBound {
  double x_px = 0, y_px = 0;
  bool valid = false;  // false: the seed draws nothing in that frame
};
PositionBound PositionCramerRao(const SyntheticCameraOptions& options, const SyntheticSeed& seed,
                                long frame);

}  // namespace disc
