"""hpfc_grid.helics: a broker, the HPFC federate and the grid federate as three processes
on loopback, against the single-process loop; a federate that dies; no broker at all."""

import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "examples" / "helics"))

import federation  # noqa: E402
import grid_federate  # noqa: E402

from hpfc_grid import FederationError  # noqa: E402

DURATION = 0.5


def test_federation_reproduces_the_single_process_loop(fmu_path):
    fed, wall, procs = federation.run(DURATION, 0.01, fmu_path=fmu_path, timeout_s=120)
    assert all(rc == 0 for rc, _ in procs.values()), procs
    c, hook, sample = grid_federate.coupling(None, 0.01, fmu_path)
    local = c.run(DURATION, hook=hook, sample=sample)
    assert list(fed.columns) == list(local.columns)
    assert len(fed) == len(local) == round(DURATION / 0.01) + 1
    dev = {k: float(np.max(np.abs(fed[k] - local[k]))) for k in local.columns}
    assert max(dev.values()) < 1e-9, dev
    # and the federation did its job: the HPFC held its schedule while the wind blew
    after = fed[fed.time >= 0.1]
    assert np.max(np.abs(after["hpfc.P_r"] - 1.722)) < 0.01 * 1.722
    assert np.ptp(fed.wind_p) > 0.02  # 0.026 pu over the first 0.5 s of the profile


def test_a_dying_hpfc_federate_ends_the_federation_with_a_clear_error(fmu_path):
    env = dict(os.environ, HPFC_HELICS_DIE_AT_STEP="20")
    started = time.monotonic()
    with pytest.raises(FederationError) as err:
        federation.run(DURATION, 0.01, fmu_path=fmu_path, timeout_s=60, fed_timeout_s=10,
                       env=env)
    elapsed = time.monotonic() - started
    msg = str(err.value)
    assert "hpfc exited with -9" in msg, msg  # the HPFC federate was killed (SIGKILL)
    assert "grid exited with 1" in msg and "FederationError" in msg, msg
    assert "a peer federate" in msg, msg
    # every process ended by itself (none had to be killed), and well within the bound
    assert "killed after" not in msg, msg
    assert elapsed < 30, elapsed


def test_no_broker_is_an_error_not_a_hang(fmu_path):
    from hpfc_grid.helics import free_port

    port = free_port()  # nothing listens there
    started = time.monotonic()
    p = subprocess.run([sys.executable, "-m", "hpfc_grid.helics", "hpfc", "--name", "x",
                        "--broker-address", f"tcp://127.0.0.1:{port}", "--timeout", "3"],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 1, p
    assert "cannot join the federation" in p.stderr, p.stderr
    assert time.monotonic() - started < 30
