"""Bad input raises ValueError with the CLI's message; other failures RuntimeError."""
import subprocess

import numpy as np
import pytest

import discflight
from conftest import sample, tool


def cli_error(args):
    p = subprocess.run(args, capture_output=True, text=True)
    assert p.returncode == 2, p.stderr
    return p.stderr.strip().split(": error: ", 1)[1]


def test_bad_mass_is_value_error_with_the_cli_rule_for_the_keyword():
    # The CLI: "--mass -1: must be a finite number > 0"; the module names the keyword.
    msg = cli_error([tool("discsim"), "fly", "--mass", "-1"])
    assert msg.startswith("--mass -1: ")
    with pytest.raises(ValueError) as e:
        discflight.fly(mass=-1)
    assert str(e.value) == "mass = -1: " + msg[len("--mass -1: "):]


def test_bad_elevation_is_restated_in_degrees():
    msg = cli_error([tool("discsim"), "fly", "--beta-deg", "95"])
    with pytest.raises(ValueError) as e:
        discflight.fly(beta_deg=95)
    assert str(e.value) == "beta_deg = 95: " + msg[len("--beta-deg 95: "):]


def test_bad_preset_is_value_error_with_the_cli_message():
    msg = cli_error([tool("discsim"), "fly", "--preset", "nosuch"])
    with pytest.raises(ValueError) as e:
        discflight.fly(preset="nosuch")
    assert str(e.value) == msg


def test_bad_grid_is_value_error_with_the_cli_message():
    msg = cli_error([tool("discsim"), "sweep", "--phi-deg", "10:0:1", "-o", "/dev/null/x.csv"])
    with pytest.raises(ValueError) as e:
        discflight.sweep(phi_deg="10:0:1")
    assert str(e.value) == msg


def test_bad_times_is_value_error():
    with pytest.raises(ValueError, match="--times: expected increasing"):
        discflight.fly(times=[0.2, 0.1])


def test_missing_track_file_is_value_error():
    with pytest.raises(ValueError, match="nosuch.csv"):
        discflight.fit("nosuch.csv")


def test_non_increasing_time_in_a_dict_is_value_error():
    t = np.linspace(0, 0.01, 20)
    t[5] = t[4]
    with pytest.raises(ValueError, match="strictly increasing"):
        discflight.fit({"t_s": t, "x_m": t, "y_m": t})


def test_missing_column_is_value_error():
    with pytest.raises(ValueError, match="missing column y_m"):
        discflight.fit({"t_s": np.arange(20.0), "x_m": np.arange(20.0)})


def test_bad_fit_option_is_value_error():
    with pytest.raises(ValueError, match="unknown coefficient"):
        discflight.fit(sample("seed_backspin_2d.csv"), fit="C_X")


def test_missing_video_is_value_error(tmp_path):
    with pytest.raises(ValueError):
        discflight.track(str(tmp_path / "none.avi"), fps=1000, scale=1e-4)


def test_unconverged_fit_is_runtime_error():
    with pytest.raises(RuntimeError, match="did not converge"):
        # The ballistic start can converge in one iteration: start far from the optimum instead
        # (C_D 1, as discfit's test; the stages before the final fit now hand it their optimum,
        # so from the preset's C_D 0.301 one iteration each converged).
        # Plain least squares: each reweighting round of the robust loss runs another iteration.
        discflight.fit(sample("seed_backspin_2d.csv"), max_iterations=1, ballistic_start=False,
                       cd=1.0, loss="none")


def test_write_track_round_trips(tmp_path):
    p = str(tmp_path / "t.csv")
    data = {"t_s": np.array([0.0, 0.1, 0.2]), "x_m": np.array([1 / 3, 2 / 3, 1.0])}
    discflight.write_track(p, data, {"tool": "test"})
    back, meta = discflight.read_track(p)
    for k in data:
        np.testing.assert_array_equal(back[k], data[k])
    assert meta == {"tool": "test"}
    with pytest.raises(ValueError):
        discflight.write_track(p, {"t_s": [0.0, float("nan")]})
