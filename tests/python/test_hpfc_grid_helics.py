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


def broker_pids() -> set[int]:
    """The pids of the helics_broker processes of this venv's helics alive on this machine
    (Linux /proc): another checkout's test run on the same machine is not counted."""
    import helics

    ours = str(Path(helics.__file__).parent).encode()
    pids = set()
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                argv0 = (d / "cmdline").read_bytes().split(b"\0")[0]
            except OSError:
                continue
            if argv0.endswith(b"helics_broker") and argv0.startswith(ours):
                pids.add(int(d.name))
    return pids


def new_brokers_after(before: set[int], bound_s: float = 30.0) -> set[int]:
    """The helics_broker processes not in `before` still alive after at most `bound_s`."""
    deadline = time.monotonic() + bound_s
    while (left := broker_pids() - before) and time.monotonic() < deadline:
        time.sleep(0.2)
    return left


def test_the_broker_started_is_the_binary_not_the_wheels_python_wrapper():
    """The helics wheel's console script `helics_broker` runs the binary as its child;
    stopping the script would leave the broker running (it did, one per dying-federate
    test)."""
    from hpfc_grid.helics import broker_executable

    exe = Path(broker_executable())
    assert exe.exists(), exe
    if sys.platform.startswith("linux"):
        assert exe.read_bytes()[:4] == b"\x7fELF", exe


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


# (side that dies, where): before the initialising mode (joined), in it, and while stepping
DEATHS = [("hpfc", "joined"), ("hpfc", "initializing"), ("hpfc", "step:20"),
          ("grid", "joined"), ("grid", "initializing"), ("grid", "step:20")]


@pytest.mark.parametrize("side,point", DEATHS, ids=[f"{s}-{p}" for s, p in DEATHS])
def test_a_dying_federate_ends_the_federation_with_a_federation_error(fmu_path, side, point):
    """A federate killed (SIGKILL) at any point: the other one ends with FederationError
    naming a stopped peer, the broker ends by itself, nothing has to be killed, and it
    all ends well within the bounds (generous, for a loaded machine: the start waits up
    to the start timeout, every later wait up to 20 s)."""
    from hpfc_grid.helics import DIE_VARIABLE

    env = dict(os.environ, **{DIE_VARIABLE: f"{side}:{point}"})
    other = "grid" if side == "hpfc" else "hpfc"
    before = broker_pids()
    started = time.monotonic()
    with pytest.raises(FederationError) as err:
        federation.run(DURATION, 0.01, fmu_path=fmu_path, timeout_s=240, fed_timeout_s=20,
                       env=env)
    elapsed = time.monotonic() - started
    msg = str(err.value)
    assert f"{side} exited with -9" in msg, msg  # killed, as a crash would end it
    assert f"{other} exited with 1" in msg and "FederationError" in msg, msg
    assert "peer federate" in msg, msg
    # every process ended by itself (none had to be killed), and within the bound
    assert "killed after" not in msg, msg
    assert elapsed < 200, elapsed
    left = new_brokers_after(before)
    assert not left, f"helics_broker processes left running: {sorted(left)}"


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


