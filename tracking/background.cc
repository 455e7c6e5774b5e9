#include "tracking/background.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "core/error.h"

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
  if (span < 0) {
    throw TrackingOptionError("BackgroundOptions.span = " + std::to_string(span) +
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
  while ((options.last_frame < 0 || index <= options.last_frame) &&
         (options.span <= 0 || index < options.first_frame + options.span)) {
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
  // Per-pixel median by a sorting network applied to whole images (min/max are vectorised):
  // Batcher's odd-even merge sort on the next power of two, padded with `a` black and `b` white
  // images; the median of the n real values is then element a + (n - 1) / 2.
  int m = 1;
  while (m < n) m <<= 1;
  const int pads = m - n, a = pads / 2;
  const double white = kept[0].depth() == CV_16U ? 65535.0 : 255.0;
  std::vector<cv::Mat> v;
  for (int i = 0; i < a; ++i) v.push_back(cv::Mat(size, kept[0].type(), cv::Scalar(0)));
  for (const cv::Mat& k : kept) v.push_back(k.clone());
  for (int i = a + n; i < m; ++i) v.push_back(cv::Mat(size, kept[0].type(), cv::Scalar(white)));
  cv::Mat lo;
  for (int p = 1; p < m; p <<= 1) {
    for (int k = p; k >= 1; k >>= 1) {
      for (int j = k % p; j + k < m; j += 2 * k) {
        for (int i = 0; i < k && i + j + k < m; ++i) {
          if ((i + j) / (2 * p) != (i + j + k) / (2 * p)) continue;
          cv::Mat& x = v[static_cast<std::size_t>(i + j)];
          cv::Mat& y = v[static_cast<std::size_t>(i + j + k)];
          cv::min(x, y, lo);
          cv::max(x, y, y);
          std::swap(x, lo);
        }
      }
    }
  }
  v[static_cast<std::size_t>(a + (n - 1) / 2)].convertTo(bg.image, CV_32F);
  if (n % 2 == 0) {  // even count: mean of the two middle values
    cv::Mat upper;
    v[static_cast<std::size_t>(a + n / 2)].convertTo(upper, CV_32F);
    bg.image = 0.5 * (bg.image + upper);
  }
  bg.frames_used = n;
  // Noise: differences of consecutive sample frames are independent of the median and free of
  // the static scene; sigma = std / sqrt(2), from a clipped standard deviation (robust to the few
  // pixels a seed covers, and unlike the MAD not stuck to the integer steps of 8-bit data).
  std::vector<float> res;
  const int step = std::max(1, static_cast<int>(std::sqrt(size.area() / 40000.0)));
  for (int k = 0; k + 1 < n && k < 3; ++k) {
    cv::Mat fa, fb;
    kept[static_cast<std::size_t>(k)].convertTo(fa, CV_32F);
    kept[static_cast<std::size_t>(k + 1)].convertTo(fb, CV_32F);
    for (int y = 0; y < size.height; y += step) {
      const float* pa = fa.ptr<float>(y);
      const float* pb = fb.ptr<float>(y);
      for (int x = 0; x < size.width; x += step) res.push_back((pa[x] - pb[x]) * 0.70710678f);
    }
  }
  double sigma = 0;
  if (!res.empty()) {
    std::vector<float> absres(res.size());
    for (std::size_t i = 0; i < res.size(); ++i) absres[i] = std::fabs(res[i]);
    sigma = 1.4826 * MedianOf(absres);
    for (int iter = 0; iter < 3; ++iter) {
      const double clip = std::max(3.5 * sigma, 1.0);
      double s2 = 0;
      long cnt = 0;
      for (float r : res) {
        if (std::fabs(r) <= clip) s2 += static_cast<double>(r) * r, ++cnt;
      }
      // A normal distribution clipped at 3.5 sigma keeps 99.95 % of its variance.
      sigma = cnt > 1 ? std::sqrt(s2 / static_cast<double>(cnt)) / 0.99953 : sigma;
    }
  }
  bg.noise_sigma = sigma;
  bg.samples = std::move(kept);
  return bg;
}

}  // namespace disc
