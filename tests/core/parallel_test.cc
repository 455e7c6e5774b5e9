// ParallelFor (core/parallel.h): every job runs once, into its own slot, whatever the thread
// count; the exception of the smallest failing k comes out after all jobs have run.
#include "core/parallel.h"

#include <gtest/gtest.h>

#include <atomic>
#include <stdexcept>
#include <string>
#include <vector>

namespace disc {
namespace {

TEST(ParallelFor, EveryJobRunsOnceIntoItsSlot) {
  for (int threads : {0, 1, 2, 5, 64}) {
    std::vector<int> runs(37, 0);
    std::vector<std::size_t> out(37, 0);
    ParallelFor(runs.size(), threads, [&](std::size_t k) {
      ++runs[k];
      out[k] = k * k;
    });
    for (std::size_t k = 0; k < runs.size(); ++k) {
      EXPECT_EQ(runs[k], 1) << "threads " << threads << ", k " << k;
      EXPECT_EQ(out[k], k * k);
    }
  }
  ParallelFor(0, 4, [](std::size_t) { ADD_FAILURE() << "no job for n = 0"; });
}

TEST(ParallelFor, SmallestFailingJobIsRethrownAfterAllRan) {
  for (int threads : {1, 3}) {
    std::atomic<int> ran{0};
    try {
      ParallelFor(20, threads, [&](std::size_t k) {
        ++ran;
        if (k == 7 || k == 13) throw std::runtime_error("job " + std::to_string(k));
      });
      ADD_FAILURE() << "nothing thrown";
    } catch (const std::runtime_error& e) {
      EXPECT_STREQ(e.what(), "job 7");
    }
    EXPECT_EQ(ran.load(), 20) << "threads " << threads;
  }
}

}  // namespace
}  // namespace disc
