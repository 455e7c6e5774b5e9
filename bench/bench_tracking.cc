// Issue 12: frames per second of the tracking pipeline on a 1024x512 8-bit noisy video with three
// seeds, stored raw (uncompressed, as high-speed cameras store it), as FFV1 and as a PNG sequence.
// For each input: decoding alone, then TrackVideo (background scan + decode + detection + linking)
// end to end, the old path and the new one side by side in the same run:
//   old: full-frame acquisition scan on every frame with the scalar grid kernel, frames read on
//        the calling thread (acquire_every 1, scalar_acquisition, read_ahead 0);
//   new: acquisition every 8 frames with a look-back, row-wise SIMD kernel, frames decoded ahead
//        on a second thread (the defaults); for raw and PNG also without the read-ahead thread.
// Detection+linking is given per frame and as a share of the fast raw reader's decode time (the
// issue's measure; target <= 25 %).
//   bench_tracking [frames] [dir] [repeats] [sections]   (repeats: best of N for the raw and PNG
//   figures; sections: comma-separated subset of raw,ffv1,png,bursts,centroids, default all)
// The burst and centroid (issue 14) sections run last; `bench_tracking --centroids` runs the
// centroid one alone.
//
// Measured 2026-12-16, `bench_tracking 1000 /tmp/ts_bench 3` on the shared 2-core machine at load
// 9-24 (other builds; every figure +-40 %), detection+linking per frame, % of the fast raw reader
// (0.27-0.40 ms/frame) and end to end:
//   raw  old 0.36-0.52 ms (128-130 %), 444-556 frames/s; new 0.04-0.06 ms (14-15 %) with the
//        read-ahead thread, 486-570 frames/s; without it (now the default for raw packets)
//        0.16 ms (40 %), 575 frames/s
//   ffv1 (decode 38-49 ms/frame) old 12.0-12.5 frames/s; new 10.3-12.1 frames/s
//   png  (decode 12-14 ms/frame) old 49-63 frames/s; new 54-68 frames/s
// Again at load 4-9 (raw packets 0.21 ms/frame, ffv1 19.6, png 4.6): raw old 0.24 ms (114 %),
// 831 frames/s; new 0.09 ms (44 %), 811 frames/s; ffv1 old 20.1, new 21.0 frames/s; png old 104,
// new 123-130 frames/s. The rest of detection+linking is the per-track window detection.
// Every run found the same 4 tracks, starting at frames 0, 0, 0 and 516: 4 tracks of 3 seeds, as
// they should be. Seed 3 (from (0.02, 0.01) m at 0.6, 1.6 m/s) leaves through the top edge at
// frame 136 and comes back into view at frame 518 (the renderer's truth); after 380 frames out of
// view its return is a new track. (Issue 14's "the bench video's three seeds give four tracks".)
// Measured 2026-12-17 (issue 12 part 2), `bench_tracking 1000 /tmp/ts_bt 3 raw,ffv1,png,bursts`
// at load 1.3-3.0, this build and the previous commit (8a90ee0) run back to back, best of 3:
//   raw  detection+linking 0.063-0.074 ms/frame = 80-83 % of the raw reader (0.076-0.093 ms);
//        before 0.076 ms = 85 % (0.090); end to end 2880-3320 frames/s, before 2930
//   ffv1 (decode 9.1-15.0 ms/frame, following the load) end to end 32-37 frames/s, before 30-56
//        in runs at lower load: decode-bound, and the background scan decodes every frame once
//        more (8.6-17 s of the 18-30 s); OpenCV already decodes on 2 threads (cpu/wall 1.23 on
//        this file, 1.7 on a 4-slice level-3 file made by the ffmpeg CLI)
//   png  (decode 4.1-4.9 ms/frame) end to end 332 frames/s (pass 428), before 182-211
// Per frame of the new path, timers in TrackVideo at load ~3 (tracks of 1 seed on most
// frames): 68.5 -> 59 us; search windows 2.3 -> 0.1, linking 4.4 -> 1.7, acquisition 10 -> 4.7
// (one 1024x512 scan 80 -> 36 us), detection in the windows 52 us unchanged, of which the
// centroid refinement 34, connected components 10, grey conversion and threshold 3.
// Measured 2026-12-17 (session 6, issue 12 part 2, "tracking at decode speed"): the centroid fit
// of a tracked seed starts from the same track's fit on its previous point (centroid.h
// DiscStart::warm: shape, edge, level, plane), no final pass for the contrast, one LDLT for the
// standard errors. Fits on the raw video 5.0 -> 2.66 evaluations of the model each (2.60 ->
// 2.18 iterations; 835 of 916 fits warm, none of them failing). `bench_tracking 1000
// /tmp/trk6_bench 3 raw`, this build and the previous commit (c90dad9) back to back, best of 3:
//   at load ~1.6 (raw reader 0.058-0.060 ms/frame): detection+linking 0.075 -> 0.065 ms/frame
//        (128 -> 111 %) with the warm start alone;
//   at load 1.7-2.8 (raw reader 0.11-0.14 ms/frame, the machine at half speed): 0.122-0.140 ->
//        0.068-0.108 ms/frame (87-122 % -> 60-98 %; 0.53-0.80 of before in each pair), 4 tracks
//        starting at frames 0,0,0,516 in every run.
// Sampled (perf record of the new path alone), the model evaluation (centroid.cc Evaluate) fell
// from 0.66 to 0.41 of the raw reader's memcpy. Still 2.4-3.9x the target of 25 %: the rest is
// the per-window detection's OpenCV calls (grey conversion, threshold, connected components of
// the window, the component's mask and dilation, the patch copies; each a few allocations) and
// two evaluations of ~200 pixels per fit (the minimum: one for the step, one to confirm it).
// Connected components already run inside the linker's search window only.
// Centroids (--centroids): 1.071, 1.061, 1.047, 1.114, 1.044x the bound (before
// 1.073, 1.061, 1.047, 1.114, 1.035x: the 3 px seed stops at another point on the same noise);
// RMS(error/sigma_px) 0.93-0.99.
// Measured 2026-12-17 (session 7, issue 12 part 2): DetectIn thresholds, labels (a flood fill)
// and dilates the window and copies the patch in hand-written loops (the threshold's vectorised)
// instead of ~12 OpenCV calls per blob; centroid.cc and detector.cc built with -fno-math-errno.
// The same tracks to the last digit (disctrack on the raw video: the 4 track CSVs and the
// summary identical), --centroids identical. `bench_tracking 1000 /tmp/trk7_bench 3 raw`, this
// build and the previous commit (de612c9) alternating, best of 3, at load 2.4-3.3:
//   detection+linking 0.0749 -> 0.0600, 0.0579 -> 0.0459, 0.0566 -> 0.0449 ms/frame (0.79-0.80
//        of before in each pair); as a share of the raw reader (0.064-0.10 ms/frame, varying
//        within the pairs) 59-97 % -> 59-72 %; 4 tracks starting at frames 0,0,0,516 in every run;
//   again at load 3.2-3.6: 0.068 -> 0.065, 0.102 -> 0.082, 0.126 -> 0.052 ms/frame (raw reader
//        0.08-0.12 ms/frame: 63-144 % -> 43-101 %), the noise of the loaded machine.
// Sampled (perf record -c 200000 of the whole raw section, both builds; the machine has no
// hardware counters, so the samples are of time too, +-10 % from run to run): DetectFrame
// 626 -> 439 samples; outside the centroid fit 304 -> 140 (connected components alone were 130;
// left: the threshold pass, the flood fill, OpenCV's grey conversion and buffer set-up), the fit
// 322 -> 299, of which the model evaluation 237 -> 223 (the errno-free sqrt barely matters) and
// Eigen's 10x10 LDLT ~35. Tried and not kept, no change above that noise (also in a loop of
// fits alone, 22-32 us per warm fit of ~250 pixels): LLT for the LDLTs, branch-free step
// polynomials, the J^T J update two columns at a time (vectorised). Still 2.4-2.9x the target of
// 25 %: half of what is left is the model evaluation (two square roots and divisions per pixel,
// the 55-term J^T J update on the pixels along the edge), a tenth the LDLTs.
// Measured 2026-12-17 (session 7, issue 12 part 2, the centroid fit's cost): the model
// evaluation (centroid.cc Evaluate) in two passes free of branches over the pixels stored one
// array per quantity, vectorised (an AVX2 copy where the CPU has it, the same bits): every pixel
// for its distance from the outline and, off the edge where the coverage is exactly 0 or 1, the
// level's and the plane's sums; then the edge's pixels alone (0.43 of them) for the coverage and
// their full rows of J, J^T J summed 4 pixels at a time; one allocation per fit; centroid.cc
// with -fno-trapping-math (GCC keeps branches for the selects otherwise). Fitted centres move by
// ~1e-7 px (the order of the sums); --centroids 1.071, 1.061, 1.047, 1.114, 1.044x the bound and
// RMS(error/sigma_px) 0.93-0.99 as before, to the digits printed. A loop of warm fits alone (a
// micro-benchmark in /tmp: 62 synthetic blobs of 3 and 6.25 px, 150-300 pixels each, each
// started from another blob's fit, 2.69 iterations; thread CPU time, best of 5 per run, 6 runs
// of each build alternating at load 1.0): 42-62 -> 23-30 us per warm fit, cold 97-105 -> 48-60
// us. `bench_tracking 1000 /tmp/trk8_bench 3 raw`, this build and the previous commit (98d6c3c)
// alternating, best of 3, at load 1.0:
//   detection+linking 0.0800 -> 0.0573, 0.0816 -> 0.0618, 0.0813 -> 0.0592 ms/frame (0.72-0.76
//        of before in each pair); as a share of the raw reader (0.084-0.096 ms/frame) 85-97 % ->
//        65-67 %; without the read-ahead thread 0.079-0.081 -> 0.044-0.060 ms/frame; 4 tracks
//        starting at frames 0,0,0,516 in every run.
// Sampled (perf record -c 200000 of the raw section with 1 repeat, both builds): the model
// evaluation 288 -> 144 samples, the rest of the fit (pixel selection, LDLTs) 122 -> 122.
// Tried and not kept (no gain in the loop of fits): 8 partial sums instead of 4; the J^T J loops
// unrolled; the off-edge sums in the first pass (GCC 12 then leaves the pass scalar: 1.4x
// slower); a branch-free selection of the fitted pixels. Still 2.6-2.7x the target of 25 %.
// Both session-7 changes together (the lead, after the merge, 13:46 on a quiet machine),
// `bench_tracking 1000 /tmp/trk7_bench 3 raw`, the session's start (de612c9) and this build
// alternating, two pairs: detection+linking 0.102 -> 0.058, 0.096 -> 0.057 ms/frame, 90-95 % ->
// 52-54 % of the raw reader (0.106-0.112 ms/frame); end to end 2367-2461 -> 2793-2795 frames/s;
// 4 tracks starting at frames 0,0,0,516 in every run. Target 25 %: not met.
// Measured 2026-12-17 (session 8, issue 12 part 2, the centroid fit's cost): the model
// evaluation in single precision, 8 AVX2 lanes (the lanes' float sums moved into double every
// 128 pixels); the step's LDLT also gives the stop rule's standard errors (one LDLT per
// iteration instead of two, one more for the final variances). --centroids identical to the
// digits printed (1.071, 1.061, 1.047, 1.114, 1.044x; RMS(error/sigma_px) 0.93-0.99); in the
// loop of 62 warm fits the centres move by 3.4e-7 px at most (3e-5 of their sigma). Loop of warm
// fits (thread CPU, best of 5, alternating, load ~2.5): 30.9 -> 20.7, 28.5 -> 20.8, 21.2 ->
// 21.8 us. `bench_tracking 1000 /tmp/trk9_bench 3 raw`, the session start (349f387) and this
// build alternating, six pairs at load 2.3-2.8: detection+linking 0.0378 -> 0.0471, 0.0375 ->
// 0.0333, 0.0739 -> 0.0336, 0.0572 -> 0.0329, 0.0383 -> 0.0327, 0.0482 -> 0.0625 ms/frame
// (raw reader 0.069-0.115 ms/frame; 36-99 % -> 28-79 %), best 0.0375 -> 0.0327; 4 tracks
// starting at frames 0,0,0,516 in every run. The machine's noise is larger than the change;
// target 25 %: not met. Tried and not kept: a stop at 0.5 or 1.0 of the centre's standard
// error (centroid.cc kStopFraction: 2.31 or 2.02 iterations instead of 2.69, but the dim
// scenes 0.003-0.011 farther from the bound).
// Measured 2026-12-17 (session 8, issue 12 part 2, outside the centroid fit): DetectIn reuses
// per-thread buffers (no cv::Mat allocation per window) and reads grey frames directly (no
// convertTo), and prefetches the window's rows; the acquisition rules out a grid row without a
// hit in one vectorised pass and prefetches the rows ahead (a loop of 1024x512 scans: 58 -> 18 us
// in the cache, 90-100 -> 50-65 us after evicting it); the linker's prediction fits x and y with
// one QR on the stack, the same bits. disctrack on the raw video: track CSVs and summary
// identical. `bench_tracking 1000 /tmp/trk10_bench 3 raw`, the session's start (349f387) and
// this build alternating, the better of the two raw lines of each run, at load 1.4-1.9:
//   detection+linking 0.0402 -> 0.0267, 0.0351 -> 0.0271, 0.0352 -> 0.0273 ms/frame (0.67-0.78
//        of before in each pair); 45-47 % -> 30-35 % of the raw reader (0.077-0.089 ms/frame);
//        4 tracks starting at frames 0,0,0,516 in every run. Seven earlier pairs at load 2.6-3.1
//        (other builds running): five 0.037-0.062 -> 0.028-0.034 ms/frame, two the other way
//        (0.036 -> 0.044, 0.040 -> 0.046): single pairs on this machine can mislead.
// Sampled (perf record -c 40000 --call-graph dwarf of disctrack --no-bursts on the raw video,
// both builds alternating, two pairs, samples as a share of the reader's): detection+linking
// 43-49 % -> 35-36 %, of it the centroid fit 19-21 % -> 19-21 % and the rest 24-28 % -> 15-16 %
// (now DetectIn's passes over the window, waiting on the frame and the 2 MB background, half
// of the rest; the acquisition's scan ~15 %; the flood fill ~13 %; the prediction ~10 %).
// Target 25 %: not met; the centroid fit alone is ~20 % of the reader.
// Both session-8 changes together (the lead, after the merges, no helper running),
// `bench_tracking 1000 /tmp/trk10_bench 3 raw`, the session's start (349f387) and this build
// alternating, five pairs, the new path with the read-ahead thread: detection+linking 0.0391 ->
// 0.0363, 0.0435 -> 0.0394, 0.0366 -> 0.0241, 0.0501 -> 0.0368, 0.0362 -> 0.0244 ms/frame
// (0.66-0.93 of before in each pair, median 0.73); 35-53 % -> 27-42 % of the raw reader; 4
// tracks starting at frames 0,0,0,516 in every run. Target 25 %: not met.
// All three session-8 changes together (trk9, trk10, trk11; the lead, after the merges, no helper
// running, 17:00-17:05), `bench_tracking 1000 /tmp/trk10_bench 3 raw`, the session's start
// (349f387) and this build alternating, ten pairs, the new path with the read-ahead thread:
// detection+linking 0.0658 -> 0.0352, 0.0687 -> 0.0229, 0.0663 -> 0.0315, 0.0671 -> 0.0227,
// 0.0640 -> 0.0326, 0.0618 -> 0.0207, 0.0585 -> 0.0334, 0.0596 -> 0.0212, 0.0658 -> 0.0223,
// 0.0636 -> 0.0309 ms/frame (0.33-0.57 of before in each pair, median 0.42); as a share of the
// raw reader (0.12-0.13 ms/frame) 45-54 % -> 15.7-26.9 %, median 21 %, at most 25 % in 7 of the
// 10 runs (26.0, 26.1 and 26.9 % in the other three); 4 tracks starting at frames 0,0,0,516 in
// every run. Target 25 %: met at the median, not in every run.
// The burst video (BenchBursts; `bench_tracking --bursts [frames] [dir]` runs it alone), measured
// 2026-12-17, 1000 frames: 3 tracks starting at frames 4, 4, 4 (true first frames 4, 4, 4), one
// burst; without the burst handling 3 tracks starting at frames 6, 14, 14.
// Centroids (`--centroids`), measured 2026-12-17: 2-D RMS error / Cramer-Rao bound, with the model
// fit (tracking/centroid.h) and, in brackets, the aperture centroid it replaced:
//   render defaults 0.0054 px / 0.0050 (0.0091); dark on a backlit gradient 0.0098 / 0.0092
//   (0.0156); dim, textured 0.0139 / 0.0133 (0.0230); dimmer still 0.0312 / 0.0280 (0.0694);
//   dark 3 px seed, textured 0.0173 / 0.0168 (0.0279): 1.03-1.11x the bound (1.66-2.48x);
//   RMS(error/sigma_px) per axis 0.92-0.99 (0.87-1.12).
// The centroid fit's linear algebra and pixel selection (trk11, 2026-12-17): a fixed-size
// Cholesky instead of Eigen's pivoted LDLT, and each row's run of fitted pixels from the
// outline's quadratic instead of a test of every patch pixel; the same pixels and model.
// A loop of warm fits (3 and 6.25 px seeds, starts 0.03 px off, 2.0 iterations each, as in
// disctrack where 722 of 835 warm fits on the raw video take 2): 17.6 -> 12.4 us best (0.71x).
// disctrack on the raw video: centres within 1e-14 sigma_px of before; --centroids unchanged
// (1.071, 1.061, 1.047, 1.114, 1.044x the bound; RMS(error/sigma_px) 0.93-0.99). Sampled
// (perf record -c 40000 --call-graph dwarf of disctrack --no-bursts, two runs each): the fit
// 3.8-4.6 % -> 2.6-2.9 % of the reader's samples. `bench_tracking 1000 /tmp/trk10_bench 3 raw`,
// adef072 and this build alternating, eight pairs at load 2.9-3.0 (the lead's builds running):
// detection+linking 0.0360 -> 0.0351, 0.0275 -> 0.0231, 0.0400 -> 0.0308, 0.0388 -> 0.0353,
// 0.0396 -> 0.0345, 0.0389 -> 0.0346, 0.0383 -> 0.0306, 0.0752 -> 0.0662 ms/frame (0.77-0.98
// of before, median 0.875); 24-38 % -> 21-30 % of the raw reader; 4 tracks starting at frames
// 0,0,0,516 in every run. Target 25 %: not met in most pairs; the fit at half its cost: not met.
// Tried and not kept: sums of the pixels that stay off the edge formed once per fit (exact
// bounds on the centre, the outline's radii and the edge half-width): only 32-39 % of the
// pixels qualify (the edge's band, |e| < w + across, is most of the outline grown by 4 px), and
// the partition, redone whenever a step left the bounds, cost more than it saved. A better
// start cannot save an evaluation: from the true centre a warm fit still takes 2 (the fitted
// centre is ~1 standard error from any start, above the stop rule's 0.25).
// Then (trk11, the same day) the Cholesky in the order 2-9, 0, 1, the centre's entries of h^-1
// from L's last two rows, and the row runs' middles copied without a branch: disctrack's
// output again within 2e-14 sigma_px of adef072, --centroids unchanged. The loop of warm fits:
// 11.3 -> 8.7 us best, 16.0 -> 11.4 us median of six alternating runs (17.6 -> 12.4 with the
// first change alone, in other runs: this machine's speed moves 2x within minutes). Sampled
// as above, three runs each alternating (plus two earlier runs of adef072): the fit 196, 209,
// 293, 303, 304 -> 154, 162, 176 samples of 40 us; but the sample counts follow the machine's
// speed: as a share of the rest of detection+linking (the same code in both builds) the fit is
// 0.22-0.33 (median 0.28) -> 0.17-0.21 of it, 0.7x, as the loop of fits says (the raw counts'
// median 293 -> 162, 0.55x, overstates the gain). `bench_tracking 1000 /tmp/trk10_bench 3 raw`,
// eight pairs at load 1.0: detection+linking 0.0390 -> 0.0220, 0.0256 -> 0.0301, 0.0348 -> 0.0296,
// 0.0377 -> 0.0322, 0.0241 -> 0.0210, 0.0240 -> 0.0321, 0.0245 -> 0.0218, 0.0256 -> 0.0318
// ms/frame (0.56-1.34, median 0.877: the pairs do not resolve a change of a fifth of d+l);
// 19-35 % -> 16-27 % of the raw reader; 4 tracks starting at frames 0,0,0,516 in every run.
// Then the row runs' middles copied without a branch also with an `other` mask (disctrack always
// passes one). This build against adef072, sampled as above, four runs each alternating: the fit
// 149, 270, 272, 254 -> 151, 135, 109, 176 samples, as a share of the rest 0.25, 0.30, 0.33,
// 0.28 -> 0.19, 0.18, 0.22, 0.22 (0.72x). `bench_tracking 1000 /tmp/trk10_bench 3 raw`, six
// pairs at load 0.8-0.9: detection+linking 0.0267 -> 0.0293, 0.0404 -> 0.0317, 0.0388 ->
// 0.0250, 0.0417 -> 0.0226, 0.0401 -> 0.0330, 0.0387 -> 0.0229 ms/frame (0.54-1.09, median
// 0.71, more than the fit's share of d+l can explain: noise); 24-32 % -> 18-27 % of the raw
// reader; 4 tracks starting at frames 0,0,0,516 in every run. disctrack's output within 2e-14
// sigma_px of adef072, --centroids unchanged. The goal, the fit at half its cost: not met
// (about 0.7x); the target of 25 %: met in five of the six pairs (the start build: one).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>
#include <string>
#include <vector>

#include "apps/common/track_csv.h"
#include "apps/render.h"
#include "tracking/frame_source.h"
#include "tracking/synthetic_camera.h"
#include "tracking/track_video.h"

namespace {

using Clock = std::chrono::steady_clock;
namespace fs = std::filesystem;

double Seconds(Clock::time_point a) {
  return std::chrono::duration<double>(Clock::now() - a).count();
}

void WriteSeed(const std::string& path, double x0, double y0, double vx, double vy, double t_end) {
  disc::TrackTable t;
  t.columns = {"t_s", "x_m", "y_m", "vx_m_s", "vy_m_s"};
  for (int i = 0; i <= 2000; ++i) {
    const double ts = t_end * i / 2000.0;
    t.rows.push_back({ts, x0 + vx * ts, y0 + vy * ts - 4.9 * ts * ts, vx, vy - 9.8 * ts});
  }
  disc::WriteTrackCsv(path, t);
}

// Seconds per frame of decoding alone: OpenCV's FFmpeg reader (BGR) or disctrack's FrameSource.
double DecodeCv(const std::string& path) {
  cv::VideoCapture cap(path, cv::CAP_FFMPEG);
  cv::Mat f;
  long n = 0;
  const auto t0 = Clock::now();
  while (cap.read(f)) ++n;
  return Seconds(t0) / std::max(1L, n);
}

double DecodeSource(const std::string& path) {
  auto src = disc::FrameSource::Open(path, true);
  cv::Mat f;
  long n = 0;
  const auto t0 = Clock::now();
  while (src->Read(&f)) ++n;
  return Seconds(t0) / std::max(1L, n);
}

struct Run {
  double end_to_end_fps = 0, pass_fps = 0, detect_link_ms = 0, background_s = 0;
  std::size_t tracks = 0;
  std::vector<long> starts;
};

Run Track(const std::string& path, int variant, long background_span) {
  const bool old_path = variant == 0;
  disc::TrackingOptions o;
  o.fps = 2000;
  o.scale_m_per_px = 2e-4;
  o.background_span = background_span;
  if (old_path) {
    o.acquire_every = 1;
    o.scalar_acquisition = true;
    o.read_ahead = 0;
  }
  if (variant == 2) o.read_ahead = 0;
  const auto t0 = Clock::now();
  auto src = disc::FrameSource::Open(path, true);
  const disc::TrackingResult r = disc::TrackVideo(*src, o);
  const double total = Seconds(t0);
  Run run;
  run.end_to_end_fps = r.frames / total;
  run.pass_fps = r.frames / r.tracking_s;
  run.detect_link_ms = 1e3 * r.detect_link_s / r.frames;
  run.background_s = r.background_s;
  run.tracks = r.tracks.size();
  for (const auto& t : r.tracks) run.starts.push_back(t.points.front().frame);
  return run;
}

// Best end to end of `repeats` runs; detection+linking the least per frame seen (the load of the
// shared machine only ever adds to either).
Run Best(const std::string& path, int variant, long span, int repeats) {
  Run best = Track(path, variant, span);
  for (int k = 1; k < repeats; ++k) {
    const Run r = Track(path, variant, span);
    const double dl = std::min(best.detect_link_ms, r.detect_link_ms);
    if (r.end_to_end_fps > best.end_to_end_fps) best = r;
    best.detect_link_ms = dl;
  }
  return best;
}

std::string Starts(const std::vector<long>& s) {
  std::string out;
  for (long v : s) out += (out.empty() ? "" : ",") + std::to_string(v);
  return out;
}

// ---------------------------------------------------------------- centroids at the noise limit
// Issue 14 part 2: centroid error against the camera's truth and against the Cramér-Rao bound of
// each frame (tracking/synthetic_camera.h), and the estimated sigma_px against the measured
// scatter, on 120 frames of 320 x 160 px per scene, TrackVideo over the frames in memory.

class FramesInMemory : public disc::FrameSource {
 public:
  explicit FramesInMemory(std::vector<cv::Mat> frames) : frames_(std::move(frames)) {
    info_.path = "memory";
    info_.size = frames_.at(0).size();
    info_.depth = frames_[0].depth();
    info_.channels = frames_[0].channels();
  }
  bool Read(cv::Mat* frame) override {
    if (next_ >= frames_.size()) return false;
    *frame = frames_[next_++];
    return true;
  }
  bool Skip() override { return next_ < frames_.size() && ++next_ > 0; }
  void Rewind() override { next_ = 0; }

 private:
  std::vector<cv::Mat> frames_;
  std::size_t next_ = 0;
};

void CentroidScene(const std::string& name, disc::SyntheticCameraOptions cam,
                   const disc::SyntheticSeed& seed) {
  const double scale = 2e-4, fps = 2000;
  cam.width = 320, cam.height = 160;
  cam.scale_m_per_px = scale;
  cam.origin_px = {20, 130};
  cam.fps = fps;
  disc::SyntheticCamera camera(cam, {seed});
  std::vector<cv::Mat> frames;
  std::vector<disc::SeedTruth> truth;
  const long n_frames = 120;
  for (long f = 0; f < n_frames; ++f) frames.push_back(camera.Render(f, &truth));
  std::map<long, disc::SeedTruth> at;
  for (const disc::SeedTruth& t : truth) at[t.frame] = t;
  FramesInMemory src(frames);
  disc::TrackingOptions o;
  o.fps = fps;
  o.scale_m_per_px = scale;
  o.origin_px = {20, 130};
  const disc::TrackingResult r = disc::TrackVideo(src, o);
  double e2 = 0, c2 = 0, s2 = 0, z2 = 0;
  long n = 0, nc = 0;
  for (const disc::VideoTrack& t : r.tracks) {
    for (const disc::PixelTrackPoint& p : t.points) {
      if (p.det.quality != 0) continue;
      const disc::SeedTruth& tr = at.at(p.frame);
      const double err2 =
          std::pow(p.det.x_px - tr.centroid_x_px, 2) + std::pow(p.det.y_px - tr.centroid_y_px, 2);
      e2 += err2;
      s2 += p.det.sigma_px * p.det.sigma_px;
      z2 += 0.5 * err2 / (p.det.sigma_px * p.det.sigma_px);  // per axis
      ++n;
      if (p.frame % 3 == 0) {
        const disc::PositionBound b = disc::PositionCramerRao(cam, seed, p.frame);
        if (b.valid) c2 += b.x_px * b.x_px + b.y_px * b.y_px, ++nc;
      }
    }
  }
  if (n == 0 || nc == 0) {
    std::cout << "  " << name << ": no clean detection (" << r.tracks.size() << " tracks)\n";
    return;
  }
  const double rms = std::sqrt(e2 / n), crb = std::sqrt(c2 / nc);
  const double contrast = std::fabs(cam.disc_level - cam.background) / cam.noise_sigma;
  std::cout << "  " << name << " (contrast/noise " << contrast << "): " << n
            << " points, centroid RMS " << rms << " px (2-D), Cramer-Rao bound " << crb
            << " px, RMS/bound " << rms / crb << "; sigma_px " << std::sqrt(s2 / n)
            << " vs measured per-axis " << rms / std::sqrt(2.0) << ", RMS(error/sigma_px) per axis "
            << std::sqrt(z2 / n) << "\n";
}

void CentroidSection() {
  std::cout << "centroids (issue 14): 2-D RMS error vs truth and vs the Cramer-Rao bound; seed "
               "at 1 m/s, exposure 0.1 ms (0.5 px blur), 8 bit\n";
  disc::SyntheticSeed seed;
  for (int i = 0; i <= 140; ++i) {
    const double t = -0.002 + i * 0.0005;
    seed.t_s.push_back(t);
    seed.x_m.push_back(0.004 + 0.5 * t);
    seed.y_m.push_back(0.004 + 0.2 * t - 4.9 * t * t);
    seed.vx_m_s.push_back(0.5);
    seed.vy_m_s.push_back(0.2 - 9.8 * t);
  }
  disc::SyntheticCameraOptions defaults;  // discsim render's defaults: bright, 0.01 noise
  defaults.exposure_s = 1e-4;
  defaults.gradient_x = 2e-4, defaults.gradient_y = -1e-4;
  CentroidScene("bright, gradient, render defaults, r 6.25 px", defaults, seed);
  disc::SyntheticCameraOptions dark = defaults;
  dark.background = 0.7, dark.disc_level = 0.12, dark.gradient_x = 8e-4;
  dark.noise_sigma = 0.015;
  CentroidScene("dark on backlit gradient", dark, seed);
  disc::SyntheticCameraOptions dim = defaults;
  dim.background = 0.1, dim.disc_level = 0.35, dim.texture = 0.03;
  CentroidScene("dim bright seed, textured", dim, seed);
  disc::SyntheticCameraOptions dimmer = dim;
  dimmer.disc_level = 0.22;
  CentroidScene("dimmer still, textured", dimmer, seed);
  disc::SyntheticSeed small = seed;
  small.radius_m = 6e-4;  // 3 px
  disc::SyntheticCameraOptions tex = dark;
  tex.background = 0.6, tex.disc_level = 0.15, tex.texture = 0.08;
  CentroidScene("dark 3 px seed, textured", tex, small);
}

// Issue 14: three seeds leaving one point together (10-12 m/s, 36-58 deg, 11 deg apart, as the
// issue's video), 1024x512 raw 8-bit with blur and noise; disctrack with and without the burst
// handling (tracking/burst.h): frames/s of the tracking pass and the tracks' first frames.
void BenchBursts(const fs::path& dir, long frames) {
  const double fps = 2000, t_end = frames / fps;
  const double speeds[3] = {10, 12, 11}, angles[3] = {36, 47, 58};
  disc::RenderOptions ro;
  for (int i = 0; i < 3; ++i) {
    const std::string p = (dir / ("burst" + std::to_string(i + 1) + ".csv")).string();
    const double a = angles[i] * 3.14159265358979 / 180;
    // Launched at t = 2 ms (frame 4) from (0.02, 0.02) m.
    disc::TrackTable t;
    t.columns = {"t_s", "x_m", "y_m", "vx_m_s", "vy_m_s"};
    for (int k = 0; k <= 2000; ++k) {
      const double ts = 0.002 + (t_end - 0.002) * k / 2000.0, u = ts - 0.002;
      const double vx = speeds[i] * std::cos(a), vy = speeds[i] * std::sin(a);
      t.rows.push_back({ts, 0.02 + vx * u, 0.02 + vy * u - 4.9 * u * u, vx, vy - 9.8 * u});
    }
    disc::WriteTrackCsv(p, t);
    ro.trajectories.push_back(p);
  }
  ro.width = 1024, ro.height = 512;
  ro.scale_m_per_px = 6e-4;
  ro.origin_px = {20, 490};
  ro.fps = fps;
  ro.frames = frames;
  ro.exposure_s = 1e-4;
  ro.noise_sigma = 0.01;
  ro.supersample = 4;
  ro.codec = "raw";
  ro.output = (dir / "burst_raw.mkv").string();
  if (!fs::exists(ro.output)) disc::RunRender(ro);
  // The seeds' true first frames, from the renderer's truth file (frame,t_s,seed,...,visible).
  std::map<int, long> first_true;
  {
    const disc::TrackTable t =
        disc::ReadTrackCsv(ro.output.substr(0, ro.output.size() - 4) + ".truth.csv");
    const int ff = t.Column("frame"), fs = t.Column("seed"), fv = t.Column("visible");
    for (const auto& row : t.rows) {
      if (row[fv] == 1 && !first_true.count(static_cast<int>(row[fs]))) {
        first_true[static_cast<int>(row[fs])] = static_cast<long>(row[ff]);
      }
    }
  }
  std::string truth;
  for (const auto& [seed, f] : first_true) truth += (truth.empty() ? "" : ", ") + std::to_string(f);
  std::cout << "  burst video (3 seeds from one point at frame 4, " << frames
            << " frames raw; true first frames " << truth << "):\n";
  for (bool on : {false, true}) {
    disc::TrackingOptions o;
    o.fps = fps;
    o.scale_m_per_px = 6e-4;
    o.bursts = on;
    auto src = disc::FrameSource::Open(ro.output, true);
    const auto t0 = Clock::now();
    const disc::TrackingResult r = disc::TrackVideo(*src, o);
    const double total = Seconds(t0);
    std::string starts;
    for (const disc::VideoTrack& t : r.tracks)
      starts += (starts.empty() ? "" : ", ") + std::to_string(t.points.front().frame);
    std::cout << "    bursts " << (on ? "on " : "off") << ": decode+detect+link+bursts "
              << r.frames / (r.tracking_s + r.bursts_s) << " frames/s (burst handling "
              << 1e3 * r.bursts_s << " ms, " << r.bursts.size() << " burst(s)); end to end "
              << r.frames / total << " frames/s; " << r.tracks.size()
              << " tracks starting at frames " << starts << "\n";
  }
}

}  // namespace

int main(int argc, char** argv) {
  cv::setNumThreads(1);  // OpenCV's own loops on one thread: the second core is the read-ahead's
  if (argc > 1 && std::string(argv[1]) == "--centroids") {  // that section only
    CentroidSection();
    return 0;
  }
  if (argc > 1 && std::string(argv[1]) == "--bursts") {  // that section only: [frames] [dir]
    const long n = argc > 2 ? std::stol(argv[2]) : 1000;
    const fs::path d = argc > 3 ? fs::path(argv[3]) : fs::temp_directory_path() / "bench_tracking";
    fs::create_directories(d);
    BenchBursts(d, n);
    return 0;
  }
  const long frames = argc > 1 ? std::stol(argv[1]) : 1000;
  const fs::path dir = argc > 2 ? fs::path(argv[2]) : fs::temp_directory_path() / "bench_tracking";
  const int repeats = argc > 3 ? std::max(1, std::stoi(argv[3])) : 3;
  // Sections to run (comma-separated; default all): raw, ffv1, png, bursts, centroids.
  const std::string sections = argc > 4 ? argv[4] : "raw,ffv1,png,bursts,centroids";
  auto wanted = [&](const std::string& name) {
    return ("," + sections + ",").find("," + name + ",") != std::string::npos;
  };
  fs::create_directories(dir);
  const double fps = 2000, t_end = frames / fps;
  // Three seeds crossing the frame at different times and speeds.
  WriteSeed((dir / "s1.csv").string(), 0.00, 0.02, 1.5, 1.2, t_end);
  WriteSeed((dir / "s2.csv").string(), 0.01, 0.05, 1.0, 0.2, t_end);
  WriteSeed((dir / "s3.csv").string(), 0.02, 0.01, 0.6, 1.6, t_end);
  disc::RenderOptions ro;
  ro.trajectories = {(dir / "s1.csv").string(), (dir / "s2.csv").string(),
                     (dir / "s3.csv").string()};
  ro.width = 1024, ro.height = 512;
  ro.scale_m_per_px = 2e-4;
  ro.origin_px = {20, 480};
  ro.fps = fps;
  ro.frames = frames;
  ro.radius_m = 8e-4;
  ro.exposure_s = 1e-4;
  ro.noise_sigma = 0.01;
  ro.supersample = 4;
  std::cout << "bench_tracking: " << frames
            << " frames 1024x512 8-bit, noise 2.55 grey levels, 3 seeds; best of " << repeats
            << " (raw, png)\n";
  std::vector<std::string> videos;
  for (const char* codec : {"raw", "ffv1"}) {
    ro.codec = codec;
    ro.output = (dir / (std::string(codec) + ".mkv")).string();
    if (!fs::exists(ro.output)) {
      const auto tr = Clock::now();
      disc::RunRender(ro);
      std::cout << "  rendered " << ro.output << " in " << Seconds(tr) << " s\n";
    }
    videos.push_back(ro.output);
  }
  // The PNG sequence: the raw video's frames, one file each.
  const fs::path png_dir = dir / "png";
  if (!fs::exists(png_dir / "done")) {
    fs::create_directories(png_dir);
    auto src = disc::FrameSource::Open(videos[0], true);
    cv::Mat f;
    char name[64];
    for (long i = 0; src->Read(&f); ++i) {
      std::snprintf(name, sizeof name, "frame_%05ld.png", i);
      cv::imwrite((png_dir / name).string(), f);
    }
    std::FILE* done = std::fopen((png_dir / "done").string().c_str(), "w");
    if (done) std::fclose(done);
  }
  const std::string png = (png_dir / "frame_%05d.png").string();

  DecodeSource(videos[0]);  // warm the page cache
  double raw_packets = 1e9;
  for (int k = 0; k < repeats; ++k) raw_packets = std::min(raw_packets, DecodeSource(videos[0]));
  const double raw_bgr = DecodeCv(videos[0]);
  std::cout << "  decode only: raw packets (the fast raw reader) " << 1e3 * raw_packets
            << " ms/frame (" << 1 / raw_packets << " frames/s); raw through FFmpeg to BGR "
            << 1e3 * raw_bgr << " ms/frame\n";
  if (wanted("ffv1")) {
    const double ffv1 = DecodeCv(videos[1]);
    std::cout << "  decode only: ffv1 " << 1e3 * ffv1 << " ms/frame (" << 1 / ffv1
              << " frames/s)\n";
  }
  if (wanted("png")) {
    double png_dec = 1e9;
    for (int k = 0; k < repeats; ++k) png_dec = std::min(png_dec, DecodeSource(png));
    std::cout << "  decode only: png sequence " << 1e3 * png_dec << " ms/frame (" << 1 / png_dec
              << " frames/s)\n";
  }

  struct Input {
    const char* name;
    std::string path;
    int repeats;
  };
  for (const Input& in : {Input{"raw", videos[0], repeats}, Input{"ffv1", videos[1], 1},
                          Input{"png", png, repeats}}) {
    if (!wanted(in.name)) continue;
    const char* names[] = {" old path: ", " new path: ", " new path without read-ahead: "};
    for (int variant : {0, 1, 2}) {
      if (variant == 2 && in.repeats == 1) continue;  // ffv1: one slow run each is enough
      const Run r = Best(in.path, variant, 0, in.repeats);
      std::cout << "  " << in.name << names[variant] << "end to end " << r.end_to_end_fps
                << " frames/s (background scan " << r.background_s << " s; decode+detect+link pass "
                << r.pass_fps << " frames/s); detection+linking " << r.detect_link_ms
                << " ms/frame = " << 100 * r.detect_link_ms / (1e3 * raw_packets)
                << " % of the fast raw reader's decode; " << r.tracks
                << " tracks starting at frames " << Starts(r.starts) << "\n";
    }
  }
  if (wanted("bursts")) BenchBursts(dir, frames);
  if (wanted("centroids")) CentroidSection();
  return 0;
}
