// Many flights at once: the Dormand-Prince 5(4) integrator of model/rk.h run on SIMD lanes
// (model/lanes.h), one flight per lane, each lane with its own time, step size, step control,
// apex and landing events (MODEL.md §8) and failure. A lane whose flight ends takes the next
// flight at once, so the lanes stay busy until the source runs dry. The right-hand sides are
// model/batch_dynamics.h's, which need no transcendental function.
//
// The result of a flight does not depend on the other flights, the batch size or the lane it ran
// in, bit for bit. The AVX2 copy chosen at run time fuses multiply-adds, so it agrees with the
// generic build to within the integration error, not bit for bit. Either agrees with Simulate()
// at the same tolerance to within the integration error: the thesis forms integrate (sin, cos) of
// the angles instead of the angles.
// Summary quantities only: no trajectory; landing_phi_rad of the thesis forms is reduced to
// (-π, π].
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "model/params.h"
#include "model/simulate.h"

namespace disc {

struct BatchStats {
  long flights = 0;
  long steps = 0;       // accepted steps over all flights
  long rejected = 0;    // rejected steps over all flights
  long rhs_evals = 0;   // right-hand-side evaluations per lane, summed over all flights
  long lane_evals = 0;  // lane slots of all batched evaluations (busy or idle), for efficiency
};

// Number of flights integrated side by side.
int BatchLanes();

struct BatchOptions {
  // Use the AVX2+FMA copy of the loop where the CPU has both (faster; results within the
  // integration error of the generic copy's); false forces the generic copy (tests, benchmarks).
  bool allow_avx2 = true;
};
// "avx2+fma" or "generic": the copy SimulateBatch runs with these options on this CPU.
std::string BatchInstructionSet(bool allow_avx2 = true);

// Flies every flight `next` hands out, `formulation` for all, and reports each to `done` (on the
// calling thread, in the order the flights end; `tag` is the caller's). `next` returns false
// when there is no more flight. `opt.kind` must be kRungeKutta; the tolerances, t_max and step
// budget apply per flight as in Simulate(). A flight that fails (thesis frame singularity, step
// budget, non-finite state) is reported with landed = false and its status, as Simulate() with
// throw_on_failure = false reports it. Invalid options, and an invalid spec or one of another
// formulation when `next` hands it out, throw InvalidArgument (flights still in the lanes are
// then not reported).
void SimulateBatch(Formulation formulation, const IntegratorOptions& opt,
                   const std::function<bool(FlightSpec* spec, long* tag)>& next,
                   const std::function<void(long tag, FlightResult&& result)>& done,
                   BatchStats* stats = nullptr, const BatchOptions& batch = {});

// The benchmark's floating-point limit: seconds per lane per right-hand-side evaluation of
// `formulation`, timed over about `evaluations` lane evaluations chained as the stages of a step
// are (each input depends on the previous output), in the copy BatchInstructionSet() names.
double LaneRhsSeconds(Formulation formulation, long evaluations, bool allow_avx2 = true);

// Convenience: the flights of `specs` (any mix of formulations), results in their order.
std::vector<FlightResult> SimulateBatch(const std::vector<FlightSpec>& specs,
                                        const IntegratorOptions& opt, BatchStats* stats = nullptr,
                                        const BatchOptions& batch = {});

}  // namespace disc
