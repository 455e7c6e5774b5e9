// Synthetic tracks made with the model (for tests, the benchmark and sample_tracks/): a flight
// simulated with disc::Simulate, sampled at a frame rate over a duration and jittered with
// Gaussian noise at the tracking precision. Deterministic for a given seed.
#pragma once

#include <cstdint>
#include <string>

#include "fitting/fit.h"
#include "model/params.h"

namespace disc {

struct SyntheticTrackOptions {
  double fps = 2000.0;
  double duration_s = 0.06;  // about 60 ms of flight, as filmed
  double noise_m = 3e-4;     // standard deviation per coordinate
  bool has_z = false;        // 3-D track (x, y, z) or camera-plane (x, y)
  std::uint64_t seed = 1;
  double outlier_fraction = 0;  // share of samples replaced by gross errors
  double outlier_m = 0.01;      // size of a gross error (uniform in +-outlier_m per coordinate)
  void Validate() const;
};

// Positions relative to the launch point (the first sample is near 0); the track's spin_hz is the
// spec's spin. Throws InvalidArgument or IntegrationError.
Track MakeSyntheticTrack(const FlightSpec& spec, const SyntheticTrackOptions& options,
                         const std::string& name);

}  // namespace disc
