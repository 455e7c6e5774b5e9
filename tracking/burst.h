// Seeds born together (issue 14, part 1). An exploding capsule ejects several seeds from one
// point; for the first frames they are one blob, and the linker starts a seed's track only where
// its blob separates (the blob itself is followed by one track whose early points are the merged
// blob's centroid, flagged merged). ResolveBursts follows every track back from its first
// separated point through the frames before it, with that track's own motion model (a
// constant-acceleration fit to its first separated points), to the frame where its blob is first
// seen:
//
//  - a frame in which the track's blob holds no other track is a detection of its own (the
//    linker merely started late): its measured centroid is used, quality unchanged;
//  - a frame in which k >= 2 tracks fall into one blob is resolved by fitting k disc images to the
//    blob's background-subtracted signal: k opaque uniform ellipses (each track's size, shape and
//    contrast from its separated detections, soft 1 px edge, union 1 - prod(1 - c_i)), positions
//    by damped Gauss-Newton with the extrapolated positions as a prior whose width grows with the
//    distance from the separated points. Those points are flagged kQualityMerged and carry the
//    fit's standard error in sigma_px (larger than a clean detection's);
//  - points of a track that were the merged blob's centroid are replaced; a track made only of
//    such points (the blob itself, when no seed kept it) is removed.
//
// Tracks that share a blob form a burst; its origin is where the members' motion models come
// closest, searched around the first frame the blob shows. Seeds whose paths cross mid-flight
// also share a blob for a few frames, so a group of tracks is a burst only when
//  - the joint blob is a birth: no separated track (not flagged merged) lies, in the
//    crossing_lookback_frames before the group's first frame, where a member's motion model puts
//    that member, moving as the member moves (that track is the member's own past: the seeds met
//    in flight), and
//  - the members' motion models meet at one point (RMS spread <= origin_tolerance_px, the
//    closest approach inside the launch window, not at its ends) at or before that first frame
//    (paths that cross meet later, inside the joint blob).
// A group that fails is left as the linker gave it: its tracks are not followed back.
#pragma once

#include <opencv2/core.hpp>
#include <vector>

#include "tracking/detector.h"
#include "tracking/frame_source.h"
#include "tracking/linker.h"

namespace disc {

struct BurstOptions {
  int max_back_frames = 16;  // a track is followed back at most this many frames
  int model_points = 16;     // separated points of the motion model (the first one is skipped:
                             // its blob may still touch its neighbour's)
  int min_model_points = 6;  // fewer separated points: the track is not followed back
  double prior_px = 0.2;     // prior width of an extrapolated position, plus prior_growth_px ...
  double prior_growth_px = 0.05;  // ... per frame of extrapolation
  int fit_iterations = 15;
  // Guard against seeds that cross (see above): how far before the joint blob a separated track
  // counts as a member's past (as far as the tracks are followed back).
  int crossing_lookback_frames = 16;
  // Seeds born in one blob leave from within a seed's size of one point; the rendered bursts'
  // models meet within 0.15 px, two seeds crossing are about one seed radius apart (their
  // outlines touching) at the joint blob's first frame. 0: half the members' median semi-major
  // axis (at least 0.75 px).
  double origin_tolerance_px = 0;
  void Validate() const;  // throws TrackingOptionError naming the field
};

// Seeds that left one point together.
struct Burst {
  int id = 0;                // 1-based, in order of the first frame
  std::vector<int> tracks;   // ids of the member tracks (PixelTrack::id after ResolveBursts)
  long first_frame = 0;      // first frame in which the joint blob is seen
  long separated_frame = 0;  // first frame after the last merged one
  double launch_frame = 0;   // fractional frame at which the members' motion models converge
  cv::Point2d origin_px;     // where they converge (OpenCV image coordinates)
  double spread_px = 0;      // RMS distance of the members' model positions from origin_px there
  cv::Point2d origin_m;      // lab metres (set by TrackVideo when calibrated)
};

// Follows the tracks back as described above and renumbers them (1-based, by first frame, then
// x, as Linker::Finish does). `background` is the detector's CV_32FC1 background, `noise_sigma`
// its noise (grey levels). Frames are re-read from `source` (rewound; left at an unspecified
// position); only the frames before tracks that emerge next to another track are read. Throws
// VideoError when the source fails.
std::vector<Burst> ResolveBursts(FrameSource& source, const Detector& detector,
                                 const cv::Mat& background, double noise_sigma, long first_frame,
                                 const BurstOptions& options, std::vector<PixelTrack>* tracks);

}  // namespace disc
