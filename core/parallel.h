// ParallelFor: independent jobs over a few threads, the calling one among them.
#pragma once

#include <cstddef>
#include <functional>

namespace disc {

// Runs job(k) for every k in [0, n) on up to `threads` threads (the calling thread among them;
// threads <= 1: in order on the calling thread). Each thread takes the next undone k, so jobs of
// uneven length balance. Results belong in per-k slots. Every job runs even when another throws;
// the exception of the smallest k that threw is rethrown after all have finished.
void ParallelFor(std::size_t n, int threads, const std::function<void(std::size_t)>& job);

}  // namespace disc
