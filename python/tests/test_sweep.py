"""sweep(): equal to `discsim sweep` on a small grid."""
import csv

import numpy as np
import pytest

import discflight
from conftest import run, tool


def read_sweep_csv(path):
    with open(path) as f:
        rows = [r for r in f if not r.startswith("#")]
    reader = csv.DictReader(rows)
    cols = {k: [] for k in reader.fieldnames}
    for r in reader:
        for k, v in r.items():
            cols[k].append(float(v))
    return cols


@pytest.mark.parametrize("per_flight", [False, True])
def test_sweep_equals_cli(tmp_path, per_flight):
    out = tmp_path / "s.csv"
    run([tool("discsim"), "sweep", "--preset", "ruellia", "--phi-deg", "90:270:60",
         "--beta-deg", "10,40", "--spin-hz", "500,1500", "--height", "0.5", "-q", "-j", "2",
         "-o", str(out)] + (["--per-flight"] if per_flight else []))
    cli = read_sweep_csv(out)
    py = discflight.sweep(preset="ruellia", phi_deg="90:270:60", beta_deg=[10, 40],
                          spin_hz=(500, 1500), height=0.5, threads=2, per_flight=per_flight)
    assert list(py) == list(cli)
    assert len(py["index"]) == 4 * 2 * 2
    for k in cli:
        # The CSV prints FormatDouble (17 significant digits, round trip): exact equality.
        np.testing.assert_array_equal(np.asarray(py[k], dtype=float), cli[k], err_msg=k)


def test_sweep_threads_do_not_change_rows():
    a = discflight.sweep(phi_deg="180:270:45", beta_deg="0:40:20", threads=1)
    b = discflight.sweep(phi_deg="180:270:45", beta_deg="0:40:20", threads=0)
    for k in a:
        np.testing.assert_array_equal(a[k], b[k])
