// discsim render: a simulated flight as a high-speed camera would film it, with the ground truth
// beside it (the test bed of tracking/, issue 5).
//
// The camera itself (model, blur, background, noise) is tracking/synthetic_camera.h; this file
// reads the trajectory CSVs, writes the video or image sequence and the truth CSV.
#pragma once

#include <string>
#include <vector>

namespace disc {

struct RenderOptions {
  std::vector<std::string> trajectories;  // track CSVs: t_s,x_m,y_m [,vx_m_s,vy_m_s] [,nx,ny,nz]
  // Output: a video (.mkv or .avi, written by FFmpeg with `codec`) or an image-sequence printf
  // pattern ending .png, .tif or .tiff ("frames/f_%05d.png", frame index from 0).
  std::string output;
  std::string truth;  // ground-truth CSV; default OUTPUT_STEM.truth.csv (sequence: DIR/truth.csv)
  std::string codec = "ffv1";  // video only: ffv1 (lossless) or raw (uncompressed)
  int width = 512, height = 256;
  double scale_m_per_px = 2e-4;
  std::vector<double> origin_px;  // {x, y}; empty: (32, height - 32)
  double fps = 2000;              // camera rate: frame k is at t0 + k / fps
  double container_fps = 0;       // rate stored in the video container (0: fps); lets a test
                                  // write a wrong rate as high-speed cameras often do
  double t0_s = 0;
  long frames = 0;          // 0: until the last trajectory ends
  double exposure_s = 0;    // exposure centred on the frame time (motion blur); 0: instantaneous
  int blur_samples = 8;     // sub-frame positions averaged over the exposure
  int supersample = 8;      // samples per pixel side on the disc outline (anti-aliasing)
  double radius_m = 0;      // 0: trajectory metadata radius_m, else 1.25 mm
  double thickness_m = -1;  // < 0: trajectory metadata thickness_m, else 0.46 mm
  // Grey levels as fractions of full scale (8 bit: 255, 16 bit: 65535).
  double background = 0.15;
  std::vector<double> gradient;  // {gx, gy}: background change per pixel along image x and y
  double texture = 0;            // amplitude of a smooth fixed pseudo-random background texture
  double disc_level = 0.8;       // the seed's grey level (below background: a dark seed)
  double noise_sigma = 0.01;     // Gaussian noise
  int bit_depth = 8;             // 8, or 16 (image sequences only)
  unsigned noise_seed = 1;
  std::vector<long> drop_frames;  // frames in which no seed is drawn (missed detections)
  void Validate() const;          // throws InvalidArgument naming the field
};

struct RenderSummary {
  long frames = 0;
  int seeds = 0;
  std::string output, truth;
  double container_fps = 0;
};

// Renders every frame and writes the output and the truth CSV (columns frame,t_s,seed,x_m,y_m,
// x_px,y_px,centroid_x_px,centroid_y_px,semi_major_px,semi_minor_px,angle_deg,visible; one row per
// frame and seed while the seed's trajectory covers the frame time). x_px,y_px project the position
// at t_s; centroid_* is the exposure-averaged centre (the expected image centroid); semi_minor
// includes the thickness; angle_deg is the major axis from image +x towards image +y.
// Outputs appear complete or not at all. Throws InvalidArgument, InputError.
RenderSummary RunRender(const RenderOptions& options);

// Default truth path for an output (see RenderOptions::truth).
std::string DefaultTruthPath(const std::string& output);

}  // namespace disc
