"""The per-seed parts (issue 9) from Python: fit(per_track=True, ground_height=H) equal to
`discfit --per-track --ground-height H`, and fly(coefficients=..., track=K) equal to
`discsim fly --coefficients F --track K`, to the last digit (JSON doubles round-trip)."""
import copy
import json
import re

import numpy as np
import pytest

import discflight
from conftest import run, run_json, sample, tool

TRACKS = [sample("seed_backspin_2d.csv"), sample("seed_outliers_2d.csv"),
          sample("seed_tilted_3d.csv")]
GROUND = 0.5
FLY_KEYS = ["landed", "status", "flight_time_s", "range_m", "downrange_m", "lateral_m",
            "apex_height_m", "apex_time_s", "landing_velocity_m_s", "landing_alpha_deg",
            "landing_phi_deg", "steps", "rhs_evals", "version"]


def comparable(j):
    """Without what differs between two runs of one fit: wall times, provenance, input names."""
    j = copy.deepcopy(j)
    j.pop("provenance", None)
    j["fit"].pop("solve_time_s", None)
    # The notes name the tracks (a path, or tracks[i] for data given in memory).
    j["fit"]["notes"] = [re.sub(r"^track \S+: ", "track: ", n) for n in j["fit"]["notes"]]
    for t in j["tracks"]:
        t.pop("file", None)
    return rounded(j)


def rounded(x):
    """Floats to 12 significant digits: the covariance of a tilted 3-D fit differs in its last
    one or two bits from run to run (measured: 2.0416965482605284e-05 against ...264e-05; sparse QR
    in the covariance), far below the 3-5 digits the CLI prints, which is what must agree."""
    if isinstance(x, float):
        return float(f"{x:.12g}")
    if isinstance(x, dict):
        return {k: rounded(v) for k, v in x.items()}
    if isinstance(x, list):
        return [rounded(v) for v in x]
    return x


@pytest.fixture(scope="module")
def cli_fit(tmp_path_factory):
    out = tmp_path_factory.mktemp("per_track") / "c.json"
    run([tool("discfit"), *TRACKS, "--per-track", "--ground-height", str(GROUND), "-q",
         "-o", str(out)])
    return out, json.loads(out.read_text())


def test_per_track_fit_from_paths_equals_cli(cli_fit):
    _, cli = cli_fit
    py = discflight.fit(TRACKS, per_track=True, ground_height=GROUND)
    assert py["mode"] == "per-track"
    assert comparable(py) == comparable(cli)
    # Each track has its own coefficients and a landing on the ground GROUND below its start.
    for t in py["tracks"]:
        assert t["converged"]
        assert t["coefficients"]["c_d"]["value"] > 0
        assert t["landing"]["ground_height_m"] == GROUND
        assert t["landing"]["landed"] and t["landing"]["range_m"] > 0
    assert py["summary"]["range_m"]["n"] == len(TRACKS)


def test_per_track_fit_from_read_track_tuples_equals_cli(cli_fit):
    _, cli = cli_fit
    py = discflight.fit([discflight.read_track(p) for p in TRACKS], per_track=True,
                        ground_height=GROUND)
    assert comparable(py) == comparable(cli)


def test_launch_height_metadata_takes_precedence(cli_fit):
    data, meta = discflight.read_track(TRACKS[0])
    meta = dict(meta, launch_height_m="0.25")
    py = discflight.fit([(data, meta)], per_track=True, ground_height=GROUND)
    landing = py["tracks"][0]["landing"]
    assert landing["ground_height_m"] == 0.25
    assert landing["ground_height_source"] == "metadata launch_height_m"


def test_joint_fit_with_ground_height_equals_cli(tmp_path):
    out = tmp_path / "joint.json"
    run([tool("discfit"), TRACKS[0], "--ground-height", str(GROUND), "-q", "-o", str(out)])
    cli = json.loads(out.read_text())
    py = discflight.fit(TRACKS[0], ground_height=GROUND)
    assert comparable(py) == comparable(cli)
    assert py["tracks"][0]["landing"]["range_m"] > 0


@pytest.mark.parametrize("k", ["1", "2", "3", "seed_outliers_2d.csv", "seed_tilted_3d"])
def test_fly_track_equals_cli(cli_fit, k):
    path, fitted = cli_fit
    cli = run_json([tool("discsim"), "fly", "--coefficients", str(path), "--track", k, "--json"])
    track = int(k) if k.isdigit() else k
    for coefficients in (str(path), fitted):  # the file, or the dict fit returns
        py = discflight.fly(coefficients=coefficients, track=track, trajectory=False)
        for key in FLY_KEYS:
            assert py[key] == cli[key] or list(py[key]) == cli[key], key
        assert py["track"] == cli["track"]
        assert py["parameters"] == cli["parameters"] or coefficients is fitted
    # The replay lands where discfit predicted (the same model and launch state).
    assert cli["track"]["discfit_landing"]["landed"]


def test_fly_track_trajectory_equals_cli_csv(cli_fit, tmp_path):
    path, _ = cli_fit
    out = tmp_path / "replay.csv"
    run_json([tool("discsim"), "fly", "--coefficients", str(path), "--track", "2",
              "--trajectory", str(out), "--json"])
    data, _ = discflight.read_track(str(out))
    py = discflight.fly(coefficients=str(path), track=2)
    assert list(py["trajectory"]) == list(data)
    for k in data:
        np.testing.assert_array_equal(py["trajectory"][k], data[k], err_msg=k)


def test_bad_track_arguments_raise_value_error(cli_fit):
    path, _ = cli_fit
    with pytest.raises(ValueError, match="--track needs --coefficients"):
        discflight.fly(track=1)
    with pytest.raises(ValueError, match=r"expected a track number 1\.\.3"):
        discflight.fly(coefficients=str(path), track=4)
    with pytest.raises(ValueError, match="no track of that number or file name"):
        discflight.fly(coefficients=str(path), track="nosuch.csv")
    with pytest.raises(ValueError, match="cannot be combined with --track"):
        discflight.fly(coefficients=str(path), track=1, speed=3.0)
    with pytest.raises(ValueError, match="track: expected a track number"):
        discflight.fly(coefficients=str(path), track=1.5)
    with pytest.raises(ValueError, match="--group-by needs --per-track"):
        discflight.fit(TRACKS[0], group_by="spin_hz")
