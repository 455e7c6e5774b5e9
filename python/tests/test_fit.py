"""fit(): equal to `discfit` on sample_tracks/, from paths, dicts and DataFrames; in a thread."""
import copy
import json
import threading

import pytest

import discflight
from conftest import run, sample, tool

try:
    import pandas as pd
except ImportError:  # pragma: no cover - reported as a skip
    pd = None

TRACK = sample("seed_backspin_2d.csv")


def comparable(j):
    """The coefficient JSON without what differs between two runs of the same fit: wall time,
    provenance (command, time, input names) and the input names of the tracks."""
    j = copy.deepcopy(j)
    j.pop("provenance", None)
    j["fit"].pop("solve_time_s", None)
    for t in j["tracks"]:
        t.pop("file", None)
    return j


@pytest.fixture(scope="module")
def cli_fit(tmp_path_factory):
    out = tmp_path_factory.mktemp("fit") / "c.json"
    run([tool("discfit"), TRACK, "-q", "-o", str(out)])
    return json.loads(out.read_text())


def test_fit_from_path_equals_cli(cli_fit):
    py = discflight.fit(TRACK)
    assert comparable(py) == comparable(cli_fit)
    assert py["tracks"][0]["file"] == TRACK
    assert py["provenance"]["tracks"] == [TRACK]


def test_fit_from_dict_equals_cli(cli_fit):
    data, meta = discflight.read_track(TRACK)
    columns = {k: data[k] for k in ("t_s", "x_m", "y_m")}
    # The file's '# spin_hz:' metadata travels with a read_track tuple ...
    py = discflight.fit([(columns, meta)])
    assert comparable(py) == comparable(cli_fit)
    # ... or is given as spin_hz for a bare dict (the spin source text differs then).
    bare = comparable(discflight.fit([columns], spin_hz=float(meta["spin_hz"])))
    want = comparable(cli_fit)
    assert bare["tracks"][0].pop("spin_source") == "option --spin-hz"
    want["tracks"][0].pop("spin_source")
    # ... and so does its morphology (mass_kg, radius_m, thickness_m): a bare dict has the
    # preset's, here the same numbers.
    assert want["tracks"][0].pop("disc_source") == "track metadata (mass_kg, radius_m, thickness_m)"
    own = want["tracks"][0].pop("disc")
    assert all(want["disc"][k] == v for k, v in own.items())
    assert want.pop("disc_source").startswith("track metadata")
    assert bare.pop("disc_source").startswith("preset ruellia")
    assert bare == want


@pytest.mark.skipif(pd is None, reason="pandas is not installed (apt-get install python3-pandas)")
def test_fit_from_dataframe_equals_cli(cli_fit):
    data, meta = discflight.read_track(TRACK)
    df = pd.DataFrame(data)
    df.attrs.update(meta)
    py = discflight.fit(df)
    assert comparable(py) == comparable(cli_fit)


def test_fit_in_a_second_thread(cli_fit):
    box = {}

    def work():
        box["result"] = discflight.fit(TRACK)

    t = threading.Thread(target=work)
    t.start()
    # The GIL is released during the fit: this thread keeps running Python meanwhile.
    ticks = 0
    while t.is_alive():
        ticks += 1
        t.join(0.001)
    assert comparable(box["result"]) == comparable(cli_fit)
    assert ticks > 1


def test_fitted_dict_feeds_fly(cli_fit):
    r = discflight.fly(coefficients=discflight.fit(TRACK), trajectory=False)
    assert r["parameters"]["c_d"] == cli_fit["coefficients"]["c_d"]["value"]


def test_flagged_points_and_sigma_from_a_tuple_as_from_the_file(tmp_path):
    """A disctrack track in memory is fitted as its file is: quality bit 1 (the frame edge, a
    biased centroid) left out, sigma_m as weights (disc::FlaggedPoints)."""
    data, meta = discflight.read_track(TRACK)
    n = len(data["t_s"])
    cols = {k: list(data[k]) for k in ("t_s", "x_m", "y_m")}
    cols["quality"] = [0.0] * n
    cols["sigma_m"] = [5e-5 if i % 2 else 8e-5 for i in range(n)]
    cols["quality"][10] = 1.0
    cols["x_m"][10] += 5e-3  # the cut-off seed's centroid, far inside
    path = tmp_path / "flagged.csv"
    discflight.write_track(str(path), cols, meta)
    out = tmp_path / "c.json"
    run([tool("discfit"), str(path), "-q", "-o", str(out)])
    cli = json.loads(out.read_text())
    note = "1 point(s) flagged by disctrack left out (1 touching the frame edge"
    assert cli["tracks"][0]["input_note"].startswith(note)
    py = discflight.fit([discflight.read_track(str(path))])
    assert comparable(py) == comparable(cli)
    # Without the flags and weights the fit is another one: the test can tell.
    bare = {k: cols[k] for k in ("t_s", "x_m", "y_m")}
    other = discflight.fit([(bare, meta)])
    assert other["coefficients"]["c_d"]["value"] != py["coefficients"]["c_d"]["value"]
