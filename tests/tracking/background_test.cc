#include "tracking/background.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <opencv2/imgcodecs.hpp>
#include <vector>

#include "core/error.h"
#include "test_util.h"
#include "tracking/frame_source.h"

namespace disc {
namespace {

using testing::TempDir;

// The sorting-network median equals a brute-force median, for odd and even sample counts and
// for 8 and 16 bit.
TEST(Background, MedianMatchesBruteForce) {
  for (int depth : {CV_8U, CV_16U}) {
    for (int n : {5, 6, 9}) {
      TempDir dir;
      cv::RNG rng(7 + n);
      std::vector<cv::Mat> frames;
      for (int i = 0; i < n; ++i) {
        cv::Mat m(9, 11, depth);
        rng.fill(m, cv::RNG::UNIFORM, 0, depth == CV_8U ? 256 : 65536);
        frames.push_back(m);
        char name[64];
        std::snprintf(name, sizeof name, "f_%02d.png", i);
        cv::imwrite(dir / name, m);
      }
      auto src = FrameSource::Open(dir / "f_%02d.png");
      BackgroundOptions o;
      o.frames = n;
      const Background bg = EstimateBackground(*src, o);
      EXPECT_EQ(bg.frames_used, n);
      EXPECT_EQ(bg.frames_in_range, n);
      for (int y = 0; y < 9; ++y) {
        for (int x = 0; x < 11; ++x) {
          std::vector<double> v;
          for (const cv::Mat& f : frames)
            v.push_back(depth == CV_8U ? f.at<unsigned char>(y, x) : f.at<unsigned short>(y, x));
          std::sort(v.begin(), v.end());
          const double med = n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
          ASSERT_EQ(bg.image.at<float>(y, x), static_cast<float>(med))
              << "n " << n << " at " << x << "," << y;
        }
      }
    }
  }
}

TEST(Background, SamplesSpanTheRangeAndNoiseIsMeasured) {
  TempDir dir;
  cv::RNG rng(3);
  for (int i = 0; i < 40; ++i) {
    cv::Mat m(64, 64, CV_8U);
    rng.fill(m, cv::RNG::NORMAL, 100, 4);
    char name[64];
    std::snprintf(name, sizeof name, "f_%03d.png", i);
    cv::imwrite(dir / name, m);
  }
  auto src = FrameSource::Open(dir.path().string());
  BackgroundOptions o;
  o.frames = 9;
  o.first_frame = 4;
  const Background bg = EstimateBackground(*src, o);
  EXPECT_EQ(bg.frames_in_range, 36);
  EXPECT_EQ(bg.frames_used, 9);
  EXPECT_NEAR(bg.noise_sigma, 4.0, 0.25);
  EXPECT_NEAR(cv::mean(bg.image)[0], 100, 0.3);
  o.first_frame = 100;
  EXPECT_THROW(EstimateBackground(*src, o), VideoError);
}

}  // namespace
}  // namespace disc
