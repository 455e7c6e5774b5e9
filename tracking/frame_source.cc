#include "tracking/frame_source.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "core/error.h"
#include "tracking/cine_source.h"
#include "tracking/ffmpeg_source.h"

namespace disc {
namespace {

namespace fs = std::filesystem;

std::string SizeText(const cv::Size& s) {
  return std::to_string(s.width) + "x" + std::to_string(s.height);
}

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

bool IsImageFile(const fs::path& p) {
  const std::string ext = Lower(p.extension().string());
  return ext == ".png" || ext == ".tif" || ext == ".tiff";
}

class VideoFileSource : public FrameSource {
 public:
  VideoFileSource(const std::string& path, bool raw_fast_path) {
    info_.path = path;
    OpenCapture(false);
    cv::Mat first;
    if (!cap_.read(first) || first.empty()) {
      throw VideoError(path, "holds no frame that can be decoded (empty or corrupt video)");
    }
    if (first.depth() != CV_8U && first.depth() != CV_16U) {
      throw VideoError(path, "unsupported pixel depth (expected 8 or 16 bit)");
    }
    info_.size = first.size();
    info_.depth = first.depth();
    info_.channels = first.channels();
    const double fps = cap_.get(cv::CAP_PROP_FPS);
    info_.container_fps = std::isfinite(fps) && fps > 0 ? fps : 0.0;
    const double count = cap_.get(cv::CAP_PROP_FRAME_COUNT);
    info_.frame_count = std::isfinite(count) && count > 0 ? static_cast<long>(count) : -1;
    const int fourcc = static_cast<int>(cap_.get(cv::CAP_PROP_FOURCC));
    for (int k = 0; k < 4; ++k) {
      const char c = static_cast<char>((fourcc >> (8 * k)) & 0xff);
      if (std::isprint(static_cast<unsigned char>(c))) info_.codec += c;
    }
    if (first.channels() == 3) {
      std::vector<cv::Mat> ch;
      cv::split(first, ch);
      info_.grey_bgr =
          cv::countNonZero(ch[0] != ch[1]) == 0 && cv::countNonZero(ch[1] != ch[2]) == 0;
    }
    if (raw_fast_path && info_.grey_bgr && info_.depth == CV_8U && TryRawPackets(first)) {
      info_.channels = 1;
      info_.grey_bgr = false;
      info_.raw_packets = true;
      return;  // the capture is reopened in raw mode at frame 0
    }
    pending_ = first;  // hand out the frame already decoded
    has_pending_ = true;
  }

  bool Read(cv::Mat* frame) override {
    if (has_pending_) {
      pending_.copyTo(*frame);
      has_pending_ = false;
    } else if (!cap_.read(*frame) || frame->empty()) {
      return false;
    }
    if (info_.raw_packets) {
      if (static_cast<long>(frame->total() * frame->elemSize()) != info_.size.area()) {
        throw VideoError(info_.path, "frame " + std::to_string(position_) +
                                         " has a different size from frame 0 (raw packet of " +
                                         std::to_string(frame->total()) + " bytes)");
      }
      *frame = frame->reshape(1, info_.size.height);  // a header over the packet, no copy
    }
    CheckFrame(*frame);
    ++position_;
    return true;
  }

  bool Skip() override {
    if (has_pending_) {
      has_pending_ = false;
    } else if (!cap_.grab()) {
      return false;
    }
    ++position_;
    return true;
  }

  void Rewind() override {
    OpenCapture(info_.raw_packets);
    position_ = 0;
    has_pending_ = false;
  }

 private:
  void OpenCapture(bool raw) {
    cap_.release();
    if (!cap_.open(info_.path, cv::CAP_FFMPEG) || !cap_.isOpened()) {
      throw VideoError(info_.path, "cannot open as a video (unknown or corrupt container)");
    }
    if (raw && !cap_.set(cv::CAP_PROP_FORMAT, -1)) {
      throw VideoError(info_.path, "cannot reopen in raw-packet mode");
    }
  }

  // Reopens in raw-packet mode and keeps it when packet 0 is frame 0's grey plane byte for byte.
  bool TryRawPackets(const cv::Mat& first) {
    cv::VideoCapture raw;
    if (!raw.open(info_.path, cv::CAP_FFMPEG) || !raw.set(cv::CAP_PROP_FORMAT, -1)) return false;
    cv::Mat packet;
    if (!raw.read(packet) || packet.empty() || !packet.isContinuous() ||
        static_cast<long>(packet.total() * packet.elemSize()) != info_.size.area()) {
      return false;
    }
    cv::Mat grey;
    cv::extractChannel(first, grey, 0);
    if (cv::norm(grey, packet.reshape(1, info_.size.height), cv::NORM_INF) != 0) return false;
    pending_ = packet.reshape(1, info_.size.height).clone();
    has_pending_ = true;
    raw.release();
    OpenCapture(true);
    cap_.grab();  // past packet 0, which is pending_
    return true;
  }

  cv::VideoCapture cap_;
  cv::Mat pending_;
  bool has_pending_ = false;
};

class ImageSequenceSource : public FrameSource {
 public:
  ImageSequenceSource(const std::string& path, std::vector<std::string> files)
      : files_(std::move(files)) {
    info_.path = path;
    info_.is_sequence = true;
    info_.frame_count = static_cast<long>(files_.size());
    cv::Mat first = Load(0);
    info_.size = first.size();
    info_.depth = first.depth();
    info_.channels = first.channels();
  }

  bool Read(cv::Mat* frame) override {
    if (position_ >= static_cast<long>(files_.size())) return false;
    *frame = Load(static_cast<std::size_t>(position_));
    CheckFrame(*frame);
    ++position_;
    return true;
  }

  bool Skip() override {
    if (position_ >= static_cast<long>(files_.size())) return false;
    ++position_;
    return true;
  }

  void Rewind() override { position_ = 0; }

  bool RandomAccess() const override { return true; }
  void ReadAt(long index, cv::Mat* frame) const override {
    if (index < 0 || index >= static_cast<long>(files_.size())) {
      throw InvalidArgument("ImageSequenceSource::ReadAt: frame " + std::to_string(index) +
                            " outside the sequence of " + std::to_string(files_.size()));
    }
    *frame = Load(static_cast<std::size_t>(index));
    CheckFrameAt(*frame, index);
  }

 private:
  cv::Mat Load(std::size_t i) const {
    cv::Mat m = cv::imread(files_[i], cv::IMREAD_ANYDEPTH | cv::IMREAD_ANYCOLOR);
    if (m.empty()) throw VideoError(files_[i], "cannot read image (missing or corrupt)");
    if (m.depth() != CV_8U && m.depth() != CV_16U) {
      throw VideoError(files_[i], "unsupported pixel depth (expected 8 or 16 bit)");
    }
    if (m.channels() == 4) cv::cvtColor(m, m, cv::COLOR_BGRA2BGR);
    if (m.channels() == 2) throw VideoError(files_[i], "unsupported image with 2 channels");
    return m;
  }

  std::vector<std::string> files_;
};

std::vector<std::string> PatternFiles(const std::string& pattern) {
  std::vector<std::string> files;
  char buf[4096];
  for (int start : {0, 1}) {
    for (long i = start;; ++i) {
      std::snprintf(buf, sizeof buf, pattern.c_str(), static_cast<int>(i));
      if (!fs::exists(buf)) break;
      files.emplace_back(buf);
    }
    if (!files.empty()) break;
  }
  return files;
}

}  // namespace

void FrameSource::ReadAt(long, cv::Mat*) const {
  throw InvalidArgument("FrameSource::ReadAt: " + info_.path + " has no random access");
}

void FrameSource::CheckFrameAt(const cv::Mat& frame, long index) const {
  if (frame.size() != info_.size) {
    throw VideoError(info_.path, "frame " + std::to_string(index) + " is " +
                                     SizeText(frame.size()) + " but frame 0 is " +
                                     SizeText(info_.size) + " (frames of different sizes)");
  }
  if (frame.depth() != info_.depth || frame.channels() != info_.channels) {
    throw VideoError(info_.path,
                     "frame " + std::to_string(index) + " has a different pixel type from frame 0");
  }
}

std::unique_ptr<FrameSource> FrameSource::Open(const std::string& path, bool raw_fast_path) {
  if (path.empty()) throw VideoError("(empty path)", "no input given");
  if (path.find('%') != std::string::npos) {
    std::vector<std::string> files = PatternFiles(path);
    if (files.empty()) throw VideoError(path, "no image matches this pattern (empty sequence)");
    return std::make_unique<ImageSequenceSource>(path, std::move(files));
  }
  std::error_code ec;
  if (!fs::exists(path, ec)) throw VideoError(path, "no such file or directory");
  if (fs::is_directory(path, ec)) {
    std::vector<std::string> files;
    for (const auto& e : fs::directory_iterator(path, ec)) {
      if (e.is_regular_file() && IsImageFile(e.path())) files.push_back(e.path().string());
    }
    if (ec) throw VideoError(path, "cannot list the folder: " + ec.message());
    std::sort(files.begin(), files.end());
    if (files.empty()) throw VideoError(path, "folder holds no PNG or TIFF image (empty sequence)");
    return std::make_unique<ImageSequenceSource>(path, std::move(files));
  }
  if (fs::file_size(path, ec) == 0) throw VideoError(path, "file is empty");
  if (IsImageFile(path)) {
    return std::make_unique<ImageSequenceSource>(path, std::vector<std::string>{path});
  }
  if (IsCinePath(path)) return OpenCineSource(path);
  if (auto deep = OpenHighDepthGreyVideo(path)) return deep;  // > 8-bit grey: OpenCV gives 8
  return std::make_unique<VideoFileSource>(path, raw_fast_path);
}

// --- FrameReadAhead -------------------------------------------------------------------------

FrameReadAhead::FrameReadAhead(FrameSource& source, long count, std::size_t depth)
    : source_(source), depth_(std::max<std::size_t>(1, depth)) {
  const long total = source.info().frame_count;
  const long threads =
      std::min<long>(static_cast<long>(depth_), std::thread::hardware_concurrency());
  if (source.RandomAccess() && total >= 0 && threads > 1) {
    next_ = source.position();
    end_ = count < 0 ? total : std::min(total, next_ + count);
    // Each worker's first frame is fixed here: next_ moves on as soon as frames are handed out.
    for (long first = next_; first < next_ + threads; ++first)
      workers_.emplace_back([this, first, threads] { RunAt(first, threads); });
    return;
  }
  thread_ = std::thread([this, count] { Run(count); });
}

FrameReadAhead::~FrameReadAhead() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  changed_.notify_all();
  if (thread_.joinable()) thread_.join();
  for (std::thread& t : workers_) t.join();
}

void FrameReadAhead::RunAt(long first, long step) {
  for (long i = first; i < end_; i += step) {
    {
      // At most depth_ frames beyond the one the consumer waits for.
      std::unique_lock<std::mutex> lock(mutex_);
      changed_.wait(lock, [&] { return stop_ || i - next_ < static_cast<long>(depth_); });
      if (stop_ || (error_at_ >= 0 && i > error_at_)) return;
    }
    cv::Mat frame;
    try {
      source_.ReadAt(i, &frame);
    } catch (...) {
      std::lock_guard<std::mutex> lock(mutex_);
      if (error_at_ < 0 || i < error_at_) {
        error_at_ = i;
        error_ = std::current_exception();
      }
      changed_.notify_all();
      return;
    }
    {
      std::lock_guard<std::mutex> lock(mutex_);
      ready_.emplace(i, std::move(frame));
    }
    changed_.notify_all();
  }
}

void FrameReadAhead::Run(long count) {
  try {
    for (long n = 0; count < 0 || n < count; ++n) {
      cv::Mat frame;  // a buffer of its own: the consumer keeps frames while this one decodes
      if (!source_.Read(&frame)) break;
      std::unique_lock<std::mutex> lock(mutex_);
      changed_.wait(lock, [this] { return stop_ || queue_.size() < depth_; });
      if (stop_) return;
      queue_.push_back(std::move(frame));
      lock.unlock();
      changed_.notify_all();
    }
  } catch (...) {
    std::lock_guard<std::mutex> lock(mutex_);
    error_ = std::current_exception();
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    done_ = true;
  }
  changed_.notify_all();
}

bool FrameReadAhead::Read(cv::Mat* frame) {
  std::unique_lock<std::mutex> lock(mutex_);
  if (!workers_.empty()) {
    if (next_ >= end_) return false;
    changed_.wait(lock, [this] { return ready_.count(next_) > 0 || error_at_ == next_; });
    const auto it = ready_.find(next_);
    if (it == ready_.end()) std::rethrow_exception(error_);
    *frame = std::move(it->second);
    ready_.erase(it);
    ++next_;
    lock.unlock();
    changed_.notify_all();
    return true;
  }
  changed_.wait(lock, [this] { return !queue_.empty() || done_; });
  if (queue_.empty()) {
    if (error_) std::rethrow_exception(error_);
    return false;
  }
  *frame = std::move(queue_.front());
  queue_.pop_front();
  lock.unlock();
  changed_.notify_all();
  return true;
}

}  // namespace disc
