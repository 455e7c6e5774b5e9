"""track(): on a video rendered by `discsim render`, equal to `disctrack`."""
import json

import numpy as np
import pytest

import discflight
from conftest import run, tool

TRACK_ARGS = dict(fps=2000, scale=6e-4, origin=[40, 600], mass=1.7e-6, radius=0.00125,
                  thickness=0.00046)
CLI_ARGS = ["--fps", "2000", "--scale", "6e-4", "--origin", "40", "600", "--mass", "1.7e-6",
            "--radius", "0.00125", "--thickness", "0.00046"]


@pytest.fixture(scope="module")
def video(tmp_path_factory):
    d = tmp_path_factory.mktemp("video")
    truth = d / "seed.csv"
    run([tool("discsim"), "fly", "--preset", "ruellia", "--height", "0.05", "--beta-deg", "35",
         "--phi-deg", "270", "--alpha-deg", "0.1", "--speed", "10", "--t-max", "0.06", "--dt",
         "1e-4", "--trajectory", str(truth)])
    path = d / "video.mkv"
    run([tool("discsim"), "render", str(truth), "-o", str(path), "--frame-width", "512",
         "--frame-height", "640", "--scale", "6e-4", "--origin", "40", "600", "--fps", "2000",
         "--exposure", "5e-5", "--noise", "0.01"])
    return d, path


def test_track_equals_cli(video):
    d, path = video
    out = d / "tracks"
    cli = json.loads(run([tool("disctrack"), str(path), *CLI_ARGS, "--out", str(out), "--json",
                          "--no-qa"]))
    py = discflight.track(str(path), **TRACK_ARGS)
    summary = py["summary"]
    assert "out_dir" not in summary and "summary_csv" not in summary
    cli.pop("out_dir")
    cli.pop("summary_csv")
    for t in cli["tracks"]:
        t.pop("file")
    assert summary == cli
    assert len(py["tracks"]) == len(cli["tracks"]) >= 1
    for i, t in enumerate(py["tracks"]):
        data, meta = discflight.read_track(str(out / f"track_{i + 1:03d}.csv"))
        assert list(t) == list(data)
        for k in data:
            np.testing.assert_array_equal(t[k], data[k], err_msg=k)
        meta.pop("command")
        got = dict(py["metadata"][i])
        got.pop("command")
        assert got == meta


def test_track_feeds_fit(video):
    _, path = video
    py = discflight.track(str(path), **TRACK_ARGS)
    fitted = discflight.fit(py["tracks"], spin_hz=1040)
    assert 0.2 < fitted["coefficients"]["c_d"]["value"] < 0.4
