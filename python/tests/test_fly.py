"""fly(): Table 4.2 equal to `discsim fly --json`, trajectories equal to --trajectory."""
import numpy as np
import pytest

import discflight
from conftest import run_json, tool

TABLE_42_PHI = list(range(90, 271, 10))
KEYS = ["landed", "status", "flight_time_s", "range_m", "downrange_m", "lateral_m",
        "apex_height_m", "apex_time_s", "landing_alpha_deg", "landing_phi_deg", "steps",
        "rhs_evals", "parameters", "version"]


@pytest.mark.parametrize("phi", TABLE_42_PHI)
def test_table_42_equals_cli(phi):
    cli = run_json([tool("discsim"), "fly", "--preset", "coaster", "--model", "thesis-atan2",
                    "--phi-deg", str(phi), "--json"])
    py = discflight.fly(preset="coaster", model="thesis-atan2", phi_deg=phi, trajectory=False)
    for k in KEYS:
        assert py[k] == cli[k], k  # JSON doubles round-trip: equal to the last digit
    assert list(py["landing_velocity_m_s"]) == cli["landing_velocity_m_s"]
    assert "trajectory" not in py


def test_table_42_phi100_is_the_thesis_number():
    r = discflight.fly(preset="coaster", model="thesis-atan2", phi_deg=100)
    assert round(r["range_m"], 2) == 13.81
    assert r["landed"]


def test_trajectory_equals_cli_csv(tmp_path):
    out = tmp_path / "traj.csv"
    args = ["--preset", "ruellia", "--height", "0.05", "--beta-deg", "35", "--t-max", "0.06"]
    run_json([tool("discsim"), "fly", *args, "--dt", "1e-4", "--trajectory", str(out), "--json"])
    data, meta = discflight.read_track(str(out))
    py = discflight.fly(preset="ruellia", height=0.05, beta_deg=35, t_max=0.06, dt=1e-4)
    traj = py["trajectory"]
    assert list(traj) == list(data)
    for k in data:
        np.testing.assert_array_equal(traj[k], data[k], err_msg=k)
    assert meta["tool"] == "discsim fly"


def test_times_sample_the_flight():
    py = discflight.fly(preset="coaster", phi_deg=270, times=[0.0, 0.5, 1.0])
    t = py["trajectory"]["t_s"]
    # The requested times, then the landing (as `discsim fly --times` writes it).
    np.testing.assert_array_equal(t[:3], [0.0, 0.5, 1.0])
    assert t[-1] == py["flight_time_s"] and len(t) == 4


def test_coefficients_from_path_and_dict_agree(tmp_path):
    fitted = discflight.fit([discflight.read_track(
        __import__("conftest").sample("seed_backspin_2d.csv"))], fit="C_D")
    path = tmp_path / "c.json"
    import json
    path.write_text(json.dumps(fitted))
    a = discflight.fly(coefficients=fitted, trajectory=False)
    b = discflight.fly(coefficients=str(path), trajectory=False)
    cli = run_json([tool("discsim"), "fly", "--coefficients", str(path), "--json"])
    assert a["range_m"] == b["range_m"] == cli["range_m"]
    assert a["parameters"]["c_d"] == fitted["coefficients"]["c_d"]["value"]
