#!/usr/bin/env python3
"""Per-call overhead of discflight.fly beyond the flight itself (issue 11: at most 50 us).

Two estimates, both without a trajectory (trajectory=False), each the minimum over many single
calls (the minimum filters out a loaded machine):
  1. a flight that costs next to nothing (t_max = 1 us: one step, "no landing"): the call's
     whole cost is overhead (argument conversion, BuildSpec, the result dict);
  2. fly() of the Table 4.2 launch against the same flight inside a one-thread sweep of N copies
     (per flight; the sweep's own call overhead is spread over N), integrated one flight at a
     time as fly() does (per_flight=True: the batched SIMD path is faster per flight).
The cost of sampling and returning a trajectory (dt 1 ms) is printed separately.

    PYTHONPATH=build/release/python /usr/bin/python3 bench/bench_python_fly.py
"""
import time

import discflight

LAUNCH = dict(preset="coaster", model="thesis-atan2", phi_deg=100)
N = 200


def best(f, n):
    b = float("inf")
    for _ in range(n):
        t0 = time.perf_counter()
        f()
        b = min(b, time.perf_counter() - t0)
    return b


def main():
    empty = best(lambda: discflight.fly(**LAUNCH, t_max=1e-6, trajectory=False), 2000)
    fly = best(lambda: discflight.fly(**LAUNCH, trajectory=False), 300)
    grid = ",".join(["100"] * N)
    sweep = best(lambda: discflight.sweep(preset="coaster", model="thesis-atan2", phi_deg=grid,
                                          rtol=1e-8, threads=1, per_flight=True), 10) / N
    traj = best(lambda: discflight.fly(**LAUNCH), 50)
    print(f"1. fly() of a 1-step flight:      {empty * 1e6:8.1f} us per call (all overhead)")
    print(f"2. fly() of the Table 4.2 flight: {fly * 1e6:8.1f} us per call")
    print(f"   the same flight in a sweep:    {sweep * 1e6:8.1f} us per flight")
    print(f"   difference:                    {(fly - sweep) * 1e6:8.1f} us (target <= 50)")
    print(f"fly() with trajectory (dt 1 ms):  {traj * 1e6:8.1f} us per call")


if __name__ == "__main__":
    main()
