// Frames from a video file or an image sequence (PNG/TIFF, 8 or 16 bit; a folder, or a printf
// pattern such as "frames/img_%05d.png"). Video files: Phantom .cine (.cin) by the cine reader
// (tracking/cine_source.h, uncompressed 8/16-bit grey); grey video of more than 8 bits per pixel
// (FFV1 gray16le, raw 16-bit grey in MKV/AVI) through libavcodec directly
// (tracking/ffmpeg_source.h), since OpenCV would reduce it to 8 bit; every other video (AVI, MOV,
// MP4, MKV) through OpenCV's FFmpeg backend.
#pragma once

#include <condition_variable>
#include <deque>
#include <exception>
#include <map>
#include <memory>
#include <mutex>
#include <opencv2/core.hpp>
#include <string>
#include <thread>
#include <utility>
#include <vector>

namespace disc {

struct FrameSourceInfo {
  std::string path;
  bool is_sequence = false;
  cv::Size size;             // every frame has this size (checked on each read)
  int depth = CV_8U;         // CV_8U or CV_16U
  int channels = 1;          // 1 or 3 (FFmpeg delivers BGR even for grey video)
  double container_fps = 0;  // rate stored in the container; 0 when there is none
  // Frames in the source as its container states them (FFmpeg's count, or duration x rate; the
  // files of a sequence); -1 unknown. A video that ends before it is cut short or corrupt
  // (TrackVideo warns).
  long frame_count = -1;
  bool grey_bgr = false;     // 3 channels that are equal in frame 0 (grey video decoded as BGR)
  bool raw_packets = false;  // frames are the container's packets (uncompressed 8-bit grey)
  std::string codec;         // FourCC text reported by FFmpeg ("" for image sequences)
  // How the frames are read, for provenance ("Phantom cine, 16-bit grey"); "" for the OpenCV
  // reader and image sequences (the caller names them from the fields above).
  std::string reader;
  // Recording settings the file states (cine header: camera_fps, exposure_s, trigger_time_utc,
  // ...) as `key, value` text, for the track metadata; empty for other sources.
  std::vector<std::pair<std::string, std::string>> camera;
  bool fps_from_camera = false;  // container_fps is the camera's acquisition rate (cine header)
};

// Sequential frame reader. Frames are returned in their native type (CV_8UC1, CV_8UC3,
// CV_16UC1 ...); use ToGray32F (background.h) for a grey view.
class FrameSource {
 public:
  virtual ~FrameSource() = default;
  // Opens `path` and reads its first frame to learn size and type. Throws VideoError when the
  // path is missing, cannot be opened or decoded, or holds no frame.
  // `raw_fast_path`: for uncompressed 8-bit grey video (FourCC Y800 and the like) hand out the
  // container's packets as frames, without FFmpeg's conversion to BGR; used only after frame 0
  // read both ways is identical.
  static std::unique_ptr<FrameSource> Open(const std::string& path, bool raw_fast_path = true);

  // Reads the next frame into *frame. Returns false at the end. Throws VideoError when a frame
  // cannot be decoded or its size or type differs from the first frame's.
  virtual bool Read(cv::Mat* frame) = 0;
  // Advances past the next frame without converting it (cheap for raw video). False at the end.
  virtual bool Skip() = 0;
  // Starts again at frame 0.
  virtual void Rewind() = 0;
  // Sources whose frames decode independently of each other (image sequences) read frame
  // `index` without moving the position, from several threads at once; false: the source can
  // only be read in order (videos). ReadAt throws as Read does, and InvalidArgument when the
  // source has no random access.
  virtual bool RandomAccess() const { return false; }
  virtual void ReadAt(long index, cv::Mat* frame) const;

  long position() const { return position_; }  // index of the next frame to be read
  const FrameSourceInfo& info() const { return info_; }

 protected:
  void CheckFrame(const cv::Mat& frame) const { CheckFrameAt(frame, position_); }
  void CheckFrameAt(const cv::Mat& frame, long index) const;  // size/type against info_
  FrameSourceInfo info_;
  long position_ = 0;
};

// Frames of a source read ahead on a second thread into a bounded queue, so that decoding
// (FFmpeg, PNG) runs on one core while the caller works on earlier frames on the other. A source
// with random access (an image sequence) is decoded on min(depth, cores) threads at once, each
// taking every n-th frame; the frames still come out in order. Starts at the source's position
// and reads at most `count` frames (-1: to the end); the source must not be used otherwise until
// this object is destroyed (which stops and joins the threads), and its position is then
// unspecified.
class FrameReadAhead {
 public:
  FrameReadAhead(FrameSource& source, long count, std::size_t depth = 4);
  ~FrameReadAhead();
  FrameReadAhead(const FrameReadAhead&) = delete;
  FrameReadAhead& operator=(const FrameReadAhead&) = delete;

  // The next frame; false at the end. Rethrows what the source threw (VideoError ...) once the
  // frames before it have been handed out.
  bool Read(cv::Mat* frame);

 private:
  void Run(long count);
  void RunAt(long first, long step);  // random access: frames first, first + step, ... < end_

  FrameSource& source_;
  const std::size_t depth_;
  std::mutex mutex_;
  std::condition_variable changed_;
  std::deque<cv::Mat> queue_;
  bool done_ = false, stop_ = false;
  std::exception_ptr error_;
  std::thread thread_;
  // Random access: decoded frames by index, the next index to hand out, the end of the range,
  // and the first index whose read failed (error_ is its exception).
  std::map<long, cv::Mat> ready_;
  long next_ = 0, end_ = 0, error_at_ = -1;
  std::vector<std::thread> workers_;
};

}  // namespace disc
