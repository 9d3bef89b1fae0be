"""The HPFC as a HELICS 3 federate, and a grid federate built on `GridCoupling`.

Processes: a broker (`helics_broker`, from the helics wheel), one HPFC federate per HPFC
(`python -m hpfc_grid.helics hpfc --name NAME --broker-address tcp://HOST:PORT`), and the
grid federate, a `GridCoupling` whose bank is a `HelicsBank` (the user's own script, as
`examples/helics/grid_federate.py`). `run_federation` starts all of them on this machine.

Interface per HPFC `NAME` (global names, zmq core):

- `NAME/config` (string, grid -> HPFC, initialising mode): JSON with the FMU start values,
  the number of steps, the macro step and the t = 0 bus phasors;
- `NAME/voltages` (vector, grid -> HPFC): [t_k, Vs_mag, Vs_angle, Vr_mag, Vr_angle, P_ref,
  Q_ref, Qsh1_ref], published at time t_k + h/2 after the grid's power flow for t_k;
- `NAME/outputs` (vector, HPFC -> grid): [t, P_s, Q_s, P_r, Q_r, v_dc, currents], published
  at time t after the FMU reached t (t = 0: right after its initialisation).

The grid works at the times t_k + h/2, the HPFC at t_k: each sees the other's newest value,
which is GridCoupling's one-step-lag scheme, so a federation reproduces the single-process
loop (every number travels as a double). Both federates are uninterruptible (granted
exactly the times they ask for). Every wait (connection, mode change, time grant) is bounded by a
wall-clock timeout: a peer that dies makes the others fail with `FederationError` and
a global error that ends the federation, never a hang.
"""

import json
import os
import signal
import subprocess
import sys
import time as _time
from pathlib import Path

from .errors import FederationError
from .fmu import OUTPUTS, HpfcFmu

DEFAULT_TIMEOUT_S = 30.0
TICK_MS = 500
LOOPBACK = "tcp://127.0.0.1"


def _h():
    import helics

    return helics


def make_federate(name, broker_address=None, interface=LOOPBACK,
                  timeout_s=DEFAULT_TIMEOUT_S, core_type="zmq"):
    """A value federate on a zmq core that connects to the broker at `broker_address`
    (tcp://host:port; None: the default 127.0.0.1:23404) and binds `interface`."""
    h = _h()
    fi = h.helicsCreateFederateInfo()
    h.helicsFederateInfoSetCoreTypeFromString(fi, core_type)
    # tick: the heartbeat by which a core notices a peer that has gone silent (HELICS's
    # default of several seconds makes a dead federate's peers linger)
    init = ["--federates=1", f"--timeout={int(timeout_s * 1000)}ms", f"--tick={TICK_MS}ms",
            "--networkretries=1"]
    if broker_address:
        init.append(f"--broker_address={broker_address}")
    if interface:
        init.append(f"--local_interface={interface}")
    h.helicsFederateInfoSetCoreInitString(fi, " ".join(init))
    h.helicsFederateInfoSetFlagOption(fi, h.HELICS_FLAG_UNINTERRUPTIBLE, True)
    h.helicsFederateInfoSetFlagOption(fi, h.HELICS_FLAG_TERMINATE_ON_ERROR, True)
    try:
        return h.helicsCreateValueFederate(name, fi)
    except Exception as exc:
        raise FederationError(f"{name}: cannot join the federation at "
                              f"{broker_address or 'the default broker'}: {exc}") from None
    finally:
        h.helicsFederateInfoFree(fi)


class _Federate:
    """Blocking HELICS calls with a wall-clock bound."""

    def __init__(self, fed, name, timeout_s):
        self.fed, self.name, self.timeout_s = fed, name, timeout_s
        self.failed = False

    def _wait(self, what):
        h = _h()
        deadline = _time.monotonic() + self.timeout_s
        while not h.helicsFederateIsAsyncOperationCompleted(self.fed):
            if _time.monotonic() > deadline:
                self.fail(f"{self.name}: no {what} within {self.timeout_s:g} s; a peer "
                          "federate has probably died or hangs")
            _time.sleep(0.0005)

    def enter_initializing(self):
        h = _h()
        h.helicsFederateEnterInitializingModeAsync(self.fed)
        self._wait("start of the initialising mode")
        self._checked(h.helicsFederateEnterInitializingModeComplete)

    def enter_executing(self):
        h = _h()
        h.helicsFederateEnterExecutingModeAsync(self.fed)
        self._wait("start of the executing mode")
        self._checked(h.helicsFederateEnterExecutingModeComplete)

    def request(self, t):
        h = _h()
        h.helicsFederateRequestTimeAsync(self.fed, t)
        self._wait(f"grant of time {t:.9g} s")
        granted = self._checked(h.helicsFederateRequestTimeComplete)
        if abs(granted - t) > 1e-9:
            self.fail(f"{self.name}: asked for time {t:.9g} s, was granted {granted:.9g} s "
                      "(the federation ended early?)")
        return granted

    def _checked(self, fn):
        try:
            return fn(self.fed)
        except Exception as exc:
            self.fail(f"{self.name}: HELICS reports {exc}: a peer federate has stopped "
                      "(died, or failed and ended the federation)")

    def fail(self, message):
        h = _h()
        self.failed = True
        try:
            h.helicsFederateGlobalError(self.fed, 1, message)
        except Exception:
            pass
        raise FederationError(message)

    def close(self):
        h = _h()
        if not self.failed:  # after a global error the federation is gone: nothing to wait for
            try:
                h.helicsFederateDisconnect(self.fed)
            except Exception:
                pass
        h.helicsFederateFree(self.fed)


class HelicsBank:
    """GridCoupling's bank for HPFCs that run in HPFC federates (the grid side)."""

    def __init__(self, name="grid", broker_address=None, interface=LOOPBACK,
                 timeout_s=DEFAULT_TIMEOUT_S):
        self.name, self.broker_address = name, broker_address
        self.interface, self.timeout_s = interface, timeout_s
        self.fed = None

    def start(self, hpfcs, voltages, steps, macro_step):
        h = _h()
        self.h_step = macro_step
        raw = make_federate(self.name, self.broker_address, self.interface, self.timeout_s)
        self.fed = fed = _Federate(raw, self.name, self.timeout_s)
        self.pubs, self.subs = [], []
        cfg = []
        for x, v in zip(hpfcs, voltages):
            cfg.append(h.helicsFederateRegisterGlobalPublication(
                raw, f"{x.name}/config", h.HELICS_DATA_TYPE_STRING, ""))
            self.pubs.append(h.helicsFederateRegisterGlobalPublication(
                raw, f"{x.name}/voltages", h.HELICS_DATA_TYPE_VECTOR, ""))
            self.subs.append(h.helicsFederateRegisterSubscription(raw, f"{x.name}/outputs", ""))
        fed.enter_initializing()
        for pub, x, v in zip(cfg, hpfcs, voltages):
            h.helicsPublicationPublishString(pub, json.dumps(dict(
                start_values=x.start_values, steps=steps, macro_step=macro_step,
                voltages=list(v))))
        fed.enter_executing()
        fed.request(macro_step / 2)
        return self._read(0.0)

    def _read(self, t):
        h = _h()
        outs = []
        for sub in self.subs:
            if not h.helicsInputIsUpdated(sub):
                self.fed.fail(f"{self.name}: no HPFC outputs for t = {t:.9g} s")
            y = h.helicsInputGetVector(sub)
            if len(y) != 1 + len(OUTPUTS) or abs(y[0] - t) > 1e-9:
                self.fed.fail(f"{self.name}: HPFC outputs {y[:1]} where t = {t:.9g} s was due")
            outs.append(tuple(y[1:]))
        return outs

    def step(self, t, h_step, voltages, hpfcs):
        h = _h()
        for pub, x, v in zip(self.pubs, hpfcs, voltages):
            h.helicsPublicationPublishVector(pub, [t, *v, *x.references])
        t_next = t + h_step
        self.fed.request(t_next + h_step / 2)
        return self._read(t_next)

    def close(self):
        if self.fed is not None:
            self.fed.close()
            self.fed = None


def run_hpfc_federate(name, broker_address=None, interface=LOOPBACK, fmu_path=None,
                      timeout_s=DEFAULT_TIMEOUT_S):
    """The HPFC federate `name`: waits for its configuration, then steps its FMU until the
    grid's number of steps is done. Raises FederationError or FmuError."""
    h = _h()
    raw = make_federate(name, broker_address, interface, timeout_s)
    fed = _Federate(raw, name, timeout_s)
    fmu = None
    try:
        sub_cfg = h.helicsFederateRegisterSubscription(raw, f"{name}/config", "")
        sub_v = h.helicsFederateRegisterSubscription(raw, f"{name}/voltages", "")
        pub = h.helicsFederateRegisterGlobalPublication(raw, f"{name}/outputs",
                                                        h.HELICS_DATA_TYPE_VECTOR, "")
        fed.enter_initializing()
        fed.enter_executing()
        if not h.helicsInputIsUpdated(sub_cfg):
            fed.fail(f"{name}: no configuration from the grid federate")
        cfg = json.loads(h.helicsInputGetString(sub_cfg))
        steps, dt = int(cfg["steps"]), float(cfg["macro_step"])
        die_at = int(os.environ.get("HPFC_HELICS_DIE_AT_STEP", "-1"))  # for the tests
        fmu = HpfcFmu(fmu_path, cfg["start_values"], name=name)
        fmu.set_voltages(*cfg["voltages"])
        fmu.exit_initialization()
        h.helicsPublicationPublishVector(pub, [0.0, *fmu.outputs()])
        for k in range(steps):
            if k == die_at:
                os.kill(os.getpid(), signal.SIGKILL)
            t = k * dt
            fed.request((k + 1) * dt)
            if not h.helicsInputIsUpdated(sub_v):
                fed.fail(f"{name}: no bus voltages for t = {t:.9g} s")
            v = h.helicsInputGetVector(sub_v)
            if len(v) != 8 or abs(v[0] - t) > 1e-9:
                fed.fail(f"{name}: bus voltages {v[:1]} where t = {t:.9g} s was due")
            fmu.set_references(*v[5:8])
            fmu.set_voltages(*v[1:5])
            try:
                fmu.step(t, dt)
            except Exception as exc:
                fed.fail(str(exc))
            h.helicsPublicationPublishVector(pub, [(k + 1) * dt, *fmu.outputs()])
    finally:
        if fmu is not None:
            fmu.close()
        fed.close()


def free_port():
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_listening(port, timeout_s, proc):
    import socket

    deadline = _time.monotonic() + timeout_s
    while _time.monotonic() < deadline and proc.poll() is None:
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return
        _time.sleep(0.02)
    # let the federates' own connection timeout report it


def broker_command(federates, port, interface=LOOPBACK, loglevel="warning", max_duration_s=None):
    """The helics_broker command line of a zmq broker for `federates` federates, bound to
    `interface` (loopback by default; `tcp://*` or a host address to accept other machines)."""
    exe = Path(sys.executable).with_name("helics_broker")
    exe = str(exe) if exe.exists() else "helics_broker"
    return [exe, f"--federates={federates}", "--coretype=zmq", f"--port={port}",
            f"--local_interface={interface}", f"--loglevel={loglevel}", f"--tick={TICK_MS}ms"] + (
                [f"--maxcosimduration={int(max_duration_s * 1000)}ms"] if max_duration_s else [])


def run_federation(grid_command, hpfc_names, timeout_s=120.0, fed_timeout_s=DEFAULT_TIMEOUT_S,
                   fmu_path=None, env=None, cwd=None, grid_stdout=subprocess.DEVNULL):
    """Start a broker, one HPFC federate per name and the grid federate (`grid_command`, an
    argv list to which `--broker-address ADDR` is appended) on this machine, loopback only.
    Waits at most `timeout_s`; returns {process name: (return code, stderr text)} and
    ends every process it started that is still alive then. grid_stdout=None lets the grid
    federate write to this process's stdout (its progress bar)."""
    port = free_port()
    address = f"{LOOPBACK}:{port}"
    env = dict(os.environ if env is None else env)
    procs = {}

    def start(key, argv, stdout=subprocess.DEVNULL):
        procs[key] = subprocess.Popen(argv, stdout=stdout, stderr=subprocess.PIPE,
                                      env=env, cwd=cwd, text=True)

    start("broker", broker_command(1 + len(hpfc_names), port, max_duration_s=timeout_s))
    _wait_listening(port, min(10.0, timeout_s), procs["broker"])
    for name in hpfc_names:
        argv = [sys.executable, "-m", "hpfc_grid.helics", "hpfc", "--name", name,
                "--broker-address", address, "--timeout", str(fed_timeout_s)]
        if fmu_path:
            argv += ["--fmu", str(fmu_path)]
        start(name, argv)
    start("grid", [*grid_command, "--broker-address", address], grid_stdout)
    deadline = _time.monotonic() + timeout_s
    result = {}
    try:
        for key, p in procs.items():
            try:
                _, err = p.communicate(timeout=max(0.1, deadline - _time.monotonic()))
                result[key] = (p.returncode, err)
            except subprocess.TimeoutExpired:
                pass
    finally:
        for key, p in procs.items():
            if p.poll() is None:
                p.kill()
                _, err = p.communicate()
                result[key] = (None, (err or "") + f"\n[{key} killed after {timeout_s:g} s]")
    return result


def main(argv=None):
    import argparse

    p = argparse.ArgumentParser(prog="python -m hpfc_grid.helics",
                                description="HELICS federates of hpfc_grid")
    sub = p.add_subparsers(dest="cmd", required=True)
    q = sub.add_parser("hpfc", help="one HPFC federate")
    q.add_argument("--name", required=True, help="the HPFC's name in the grid federate")
    q.add_argument("--broker-address", default=None, help="tcp://HOST:PORT of the broker")
    q.add_argument("--interface", default=LOOPBACK,
                   help="local interface to bind (default tcp://127.0.0.1; the machine's "
                        "address when the broker runs elsewhere)")
    q.add_argument("--fmu", default=None, help="FMU (default: the packaged one)")
    q.add_argument("--timeout", type=float, default=DEFAULT_TIMEOUT_S,
                   help="wall-clock bound of every wait, s")
    args = p.parse_args(argv)
    try:
        run_hpfc_federate(args.name, args.broker_address, args.interface, args.fmu,
                          args.timeout)
    except Exception as exc:
        print(f"hpfc federate {args.name}: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
