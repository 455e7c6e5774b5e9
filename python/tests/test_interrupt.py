"""Ctrl-C (SIGINT) stops a long sweep and a long fit with KeyboardInterrupt, promptly."""
import os
import signal
import subprocess
import sys
import time

import pytest

from conftest import sample

SWEEP = ("import discflight, sys\n"
         "print('start', flush=True)\n"
         "try:\n"
         "    discflight.sweep(phi_deg='90:270:0.5', beta_deg='0:60:0.5', spin_hz='200:4000:100',"
         " threads=1)\n"
         "except KeyboardInterrupt:\n"
         "    print('interrupted', flush=True); sys.exit(3)\n")
FIT = ("import discflight, sys, glob\n"
       "print('start', flush=True)\n"
       "try:\n"
       "    for _ in range(1000):\n"
       "        discflight.fit(sorted(glob.glob(sys.argv[1])), spin_sense='both', threads=1)\n"
       "except KeyboardInterrupt:\n"
       "    print('interrupted', flush=True); sys.exit(3)\n")


@pytest.mark.parametrize("script,args", [(SWEEP, []),
                                          (FIT, [sample("batch", "*.csv")])],
                         ids=["sweep", "fit"])
def test_sigint_stops_the_computation(script, args):
    p = subprocess.Popen([sys.executable, "-c", script, *args], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, env=os.environ)
    assert p.stdout.readline().strip() == "start"
    time.sleep(1.5)  # well inside the computation (the sweep is 1.1 million flights)
    assert p.poll() is None, p.stderr.read()
    t0 = time.monotonic()
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=30)
    stopped_after = time.monotonic() - t0
    assert p.returncode == 3, err
    assert "interrupted" in out
    assert stopped_after < 5, stopped_after
