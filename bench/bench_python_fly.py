#!/usr/bin/env python3
"""Per-call overhead of discflight.fly beyond the flight itself (issue 11: at most 50 us).

The overhead is (time per fly() call) - (time per flight of the same launch inside one sweep
call on one thread), both without a trajectory (trajectory=False); the cost of sampling and
returning a trajectory is printed separately.

    PYTHONPATH=build/release/python /usr/bin/python3 bench/bench_python_fly.py
"""
import statistics
import time

import discflight

LAUNCH = dict(preset="coaster", model="thesis-atan2", phi_deg=100)
N = 300


def per_call(f, n=N, repeats=5):
    best = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(n):
            f()
        best.append((time.perf_counter() - t0) / n)
    return min(best), statistics.median(best)


def main():
    fly_min, fly_med = per_call(lambda: discflight.fly(**LAUNCH, trajectory=False))
    # The same flight N times in one sweep call on one thread: the flight cost plus a tiny share
    # of one call's overhead.
    grid = ",".join(["100"] * N)
    sweep_runs = []
    for _ in range(5):
        t0 = time.perf_counter()
        discflight.sweep(preset="coaster", model="thesis-atan2", phi_deg=grid, rtol=1e-8,
                         threads=1)
        sweep_runs.append((time.perf_counter() - t0) / N)
    flight = min(sweep_runs)
    traj_min, _ = per_call(lambda: discflight.fly(**LAUNCH), n=100)
    print(f"fly(trajectory=False): {fly_min * 1e6:8.1f} us per call (median {fly_med * 1e6:.1f})")
    print(f"flight alone (sweep):  {flight * 1e6:8.1f} us per flight")
    print(f"overhead of fly():     {(fly_min - flight) * 1e6:8.1f} us per call (target <= 50)")
    print(f"fly() with trajectory: {traj_min * 1e6:8.1f} us per call (dt 1 ms sampling + arrays)")


if __name__ == "__main__":
    main()
