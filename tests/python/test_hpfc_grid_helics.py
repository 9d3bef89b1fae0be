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
        federation.run(DURATION, 0.01, fmu_path=fmu_path, timeout_s=90, fed_timeout_s=20,
                       env=env)
    elapsed = time.monotonic() - started
    msg = str(err.value)
    assert "hpfc exited with -9" in msg, msg  # the HPFC federate was killed (SIGKILL)
    assert "grid exited with 1" in msg and "FederationError" in msg, msg
    assert "a peer federate" in msg, msg
    # every process ended by itself (none had to be killed), and well within the bound
    assert "killed after" not in msg, msg
    assert elapsed < 60, elapsed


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


def test_a_dying_grid_federate_ends_the_hpfc_federate_and_the_broker(fmu_path):
    from hpfc_grid.helics import LOOPBACK, broker_command, free_port

    port = free_port()
    address = f"{LOOPBACK}:{port}"
    procs = {}
    try:
        procs["broker"] = subprocess.Popen(broker_command(2, port, max_duration_s=60),
                                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                           text=True)
        procs["hpfc"] = subprocess.Popen(
            [sys.executable, "-m", "hpfc_grid.helics", "hpfc", "--name", "hpfc",
             "--broker-address", address, "--timeout", "10", "--fmu", str(fmu_path)],
            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        procs["grid"] = subprocess.Popen(
            [sys.executable, str(Path(grid_federate.__file__)), "--duration", "60",
             "--timeout", "10", "--fmu", str(fmu_path), "--broker-address", address,
             "--progress"], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
        # wait until the grid federate is stepping (its progress bar), then kill it
        deadline = time.monotonic() + 60
        seen = ""
        while "step" not in seen and time.monotonic() < deadline:
            seen += procs["grid"].stdout.read(1)
        assert "step" in seen, "the grid federate never started stepping"
        procs["grid"].kill()
        killed = time.monotonic()
        _, err = procs["hpfc"].communicate(timeout=30)
        assert procs["hpfc"].returncode == 1, err
        assert "FederationError" in err and "a peer federate" in err, err
        procs["broker"].communicate(timeout=30)
        assert time.monotonic() - killed < 30
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.kill()
                p.wait()
