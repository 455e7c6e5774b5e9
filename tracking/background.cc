#include "tracking/background.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "tracking/error.h"

namespace disc {
namespace {

// Grey single-channel copy in the source depth (keeps the buffer small).
cv::Mat GrayNative(const cv::Mat& frame) {
  if (frame.channels() == 1) return frame.clone();
  cv::Mat g;
  cv::cvtColor(frame, g, cv::COLOR_BGR2GRAY);
  return g;
}

double MedianOf(std::vector<float>& v) {
  const std::size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<long>(mid), v.end());
  double m = v[mid];
  if (v.size() % 2 == 0) {
    m = 0.5 * (m + *std::max_element(v.begin(), v.begin() + static_cast<long>(mid)));
  }
  return m;
}

}  // namespace

void BackgroundOptions::Validate() const {
  if (frames < 3) {
    throw TrackingOptionError("BackgroundOptions.frames = " + std::to_string(frames) +
                              ": must be >= 3");
  }
  if (first_frame < 0) {
    throw TrackingOptionError("BackgroundOptions.first_frame = " + std::to_string(first_frame) +
                              ": must be >= 0");
  }
  if (last_frame >= 0 && last_frame < first_frame) {
    throw TrackingOptionError("BackgroundOptions.last_frame = " + std::to_string(last_frame) +
                              ": must be >= first_frame (" + std::to_string(first_frame) + ")");
  }
}

void ToGray32F(const cv::Mat& frame, const cv::Rect& roi, cv::Mat* gray) {
  const cv::Mat sub = frame(roi);
  if (sub.channels() == 1) {
    sub.convertTo(*gray, CV_32F);
  } else {
    cv::Mat g;
    cv::cvtColor(sub, g, cv::COLOR_BGR2GRAY);
    g.convertTo(*gray, CV_32F);
  }
}

Background EstimateBackground(FrameSource& source, const BackgroundOptions& options) {
  options.Validate();
  source.Rewind();
  // Stride-doubling reservoir: keep every stride-th frame of the range; when the buffer holds
  // 2N frames, drop every other one and double the stride. The result spans the whole range
  // evenly without knowing its length (container frame counts are unreliable at high rates).
  const std::size_t cap = 2 * static_cast<std::size_t>(options.frames);
  std::vector<cv::Mat> kept;
  long stride = 1;
  long index = 0;
  cv::Mat frame;
  while (options.last_frame < 0 || index <= options.last_frame) {
    const long rel = index - options.first_frame;
    const bool want = rel >= 0 && rel % stride == 0;
    if (want) {
      if (!source.Read(&frame)) break;
      kept.push_back(GrayNative(frame));
      if (kept.size() >= cap) {
        std::vector<cv::Mat> half;
        for (std::size_t i = 0; i < kept.size(); i += 2) half.push_back(kept[i]);
        kept.swap(half);
        stride *= 2;
      }
    } else if (!source.Skip()) {
      break;
    }
    ++index;
  }
  Background bg;
  bg.frames_in_range = std::max(0L, index - options.first_frame);
  source.Rewind();
  if (kept.empty()) {
    throw VideoError(source.info().path, "no frame in the range starting at frame " +
                                             std::to_string(options.first_frame));
  }
  // Thin to at most `frames`, evenly.
  if (kept.size() > static_cast<std::size_t>(options.frames)) {
    std::vector<cv::Mat> thin;
    const double step = static_cast<double>(kept.size()) / options.frames;
    for (int i = 0; i < options.frames; ++i) {
      thin.push_back(kept[static_cast<std::size_t>(i * step)]);
    }
    kept.swap(thin);
  }
  const int n = static_cast<int>(kept.size());
  const cv::Size size = kept[0].size();
  bg.image.create(size, CV_32FC1);
  std::vector<float> vals(static_cast<std::size_t>(n));
  const bool is16 = kept[0].depth() == CV_16U;
  for (int y = 0; y < size.height; ++y) {
    float* out = bg.image.ptr<float>(y);
    for (int x = 0; x < size.width; ++x) {
      for (int k = 0; k < n; ++k) {
        vals[static_cast<std::size_t>(k)] =
            is16 ? kept[static_cast<std::size_t>(k)].ptr<unsigned short>(y)[x]
                 : kept[static_cast<std::size_t>(k)].ptr<unsigned char>(y)[x];
      }
      out[x] = static_cast<float>(MedianOf(vals));
    }
  }
  bg.frames_used = n;
  // Noise: MAD of (frame - background) over a pixel grid of a few kept frames. Seeds cover a
  // small fraction of the pixels, so the median ignores them.
  std::vector<float> res;
  const int step = std::max(1, static_cast<int>(std::sqrt(size.area() / 40000.0)));
  for (int k = 0; k < std::min(n, 3); ++k) {
    cv::Mat g;
    kept[static_cast<std::size_t>(k * (n - 1) / 2)].convertTo(g, CV_32F);
    for (int y = 0; y < size.height; y += step) {
      const float* a = g.ptr<float>(y);
      const float* b = bg.image.ptr<float>(y);
      for (int x = 0; x < size.width; x += step) res.push_back(std::fabs(a[x] - b[x]));
    }
  }
  bg.noise_sigma = 1.4826 * MedianOf(res);
  bg.samples = std::move(kept);
  return bg;
}

}  // namespace disc
