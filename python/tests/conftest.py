"""Shared helpers of the discflight pytest suite: the CLIs of this build (set by ctest through
DISCSIM, DISCFIT, DISCTRACK; default build/release/apps) and the source tree."""
import json
import os
import subprocess

import pytest

SOURCE_DIR = os.environ.get(
    "DISC_SOURCE_DIR", os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..")))
_APPS = os.path.join(SOURCE_DIR, "build", "release", "apps")


def tool(name):
    return os.environ.get(name.upper(), os.path.join(_APPS, name))


def run(args, **kw):
    """Runs a CLI; returns its stdout (fails the test with its stderr on a nonzero exit)."""
    p = subprocess.run(args, capture_output=True, text=True, **kw)
    if p.returncode != 0:
        pytest.fail(f"{' '.join(args)}: exit {p.returncode}\n{p.stderr}")
    return p.stdout


def run_json(args):
    return json.loads(run(args))


def sample(*parts):
    return os.path.join(SOURCE_DIR, "sample_tracks", *parts)
