#!/usr/bin/env python3
"""The whole discflight pipeline in Python: simulate a seed flight, render it as a 2000 frames/s
camera films it (discsim render), track the seed in the video, fit C_D and C_M to the track and
predict the landing from 1 m. Draws the tracked and predicted paths with matplotlib when it is
installed.

    PYTHONPATH=build/release/python /usr/bin/python3 examples/pipeline.py [--discsim PATH] [--out DIR]
"""
import argparse
import os
import shutil
import subprocess
import sys
import tempfile

import discflight

# The truth: Ruellia morphology and spin (thesis Table 4.3), the thesis's coefficients.
TRUTH = dict(preset="ruellia", model="vector", cd=0.301, cm=0.035, e=0.5)
CAMERA = dict(fps=2000, scale=6e-4, origin=[40, 600])


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--discsim", default=shutil.which("discsim") or os.path.join(
        os.path.dirname(__file__), "..", "build", "release", "apps", "discsim"),
        help="discsim executable (for render)")
    ap.add_argument("--out", help="folder for the video, tracks and figure (default: temporary)")
    args = ap.parse_args()
    out = args.out or tempfile.mkdtemp(prefix="discflight_pipeline_")
    os.makedirs(out, exist_ok=True)

    # 1. Simulate: the module's fly, written as the track CSV discsim render reads.
    flight = discflight.fly(**TRUTH, height=0.05, beta_deg=35, phi_deg=270, alpha_deg=0.1,
                            speed=10, t_max=0.06, dt=1e-4)
    truth_csv = os.path.join(out, "truth.csv")
    discflight.write_track(truth_csv, flight["trajectory"], {"tool": "examples/pipeline.py"})
    print(f"1. simulated {len(flight['trajectory']['t_s'])} samples -> {truth_csv}")

    # 2. Render (the CLI: rendering is not part of the module).
    video = os.path.join(out, "video.mkv")
    subprocess.run([args.discsim, "render", truth_csv, "-o", video, "--frame-width", "512",
                    "--frame-height", "640", "--scale", str(CAMERA["scale"]), "--origin",
                    *map(str, CAMERA["origin"]), "--fps", str(CAMERA["fps"]), "--exposure",
                    "5e-5", "--noise", "0.01"], check=True, capture_output=True)
    print(f"2. rendered {video}")

    # 3. Track.
    tracked = discflight.track(video, **CAMERA)
    tracks = tracked["tracks"]
    print(f"3. tracked {len(tracks)} seed(s), {tracked['summary']['frames']} frames")

    # 4. Fit C_D and C_M (e is not identifiable from one short flight).
    fit = discflight.fit(tracks, preset="ruellia", spin_hz=1040, fit="C_D,C_M")
    c = fit["coefficients"]
    print(f"4. fitted C_D {c['c_d']['value']:.4f} (true {TRUTH['cd']}), "
          f"C_M {c['c_m']['value']:.4f} (true {TRUTH['cm']})")

    # 5. Predict the landing from 1 m with the fitted coefficients, against the truth.
    launch = dict(height=1.0, speed=10, beta_deg=40, phi_deg=270)
    predicted = discflight.fly(coefficients=fit, **launch)
    true = discflight.fly(**TRUTH, **launch, trajectory=False)
    print(f"5. landing from 1 m: range {predicted['range_m']:.3f} m after "
          f"{predicted['flight_time_s']:.3f} s (truth {true['range_m']:.3f} m)")

    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib not installed: no figure")
        return 0
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4))
    for t in tracks:
        a.plot(t["x_m"], t["y_m"], ".", ms=2, label="tracked")
    a.plot(flight["trajectory"]["x_m"], flight["trajectory"]["y_m"], "-", lw=0.8, label="truth")
    a.set(xlabel="x (m)", ylabel="y (m)", title="the filmed flight", aspect="equal")
    a.legend()
    p = predicted["trajectory"]
    b.plot(p["x_m"], p["y_m"], label="predicted (fitted C_D, C_M)")
    b.set(xlabel="x (m)", ylabel="y (m)", title="landing from 1 m")
    b.legend()
    fig.tight_layout()
    png = os.path.join(out, "pipeline.png")
    fig.savefig(png, dpi=100)
    print(f"figure {png}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
