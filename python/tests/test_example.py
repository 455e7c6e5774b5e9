"""examples/pipeline.py runs end to end and recovers the coefficients."""
import os
import re
import subprocess
import sys

from conftest import SOURCE_DIR, tool


def test_pipeline_example(tmp_path):
    p = subprocess.run([sys.executable, os.path.join(SOURCE_DIR, "examples", "pipeline.py"),
                        "--discsim", tool("discsim"), "--out", str(tmp_path)],
                       capture_output=True, text=True, env={**os.environ, "MPLBACKEND": "Agg"})
    assert p.returncode == 0, p.stderr
    m = re.search(r"fitted C_D ([0-9.]+) .* C_M ([0-9.]+)", p.stdout)
    assert m, p.stdout
    assert abs(float(m.group(1)) - 0.301) < 0.03
    assert "landing from 1 m: range" in p.stdout
    try:
        import matplotlib  # noqa: F401
        assert (tmp_path / "pipeline.png").stat().st_size > 0
    except ImportError:
        assert "matplotlib not installed" in p.stdout
