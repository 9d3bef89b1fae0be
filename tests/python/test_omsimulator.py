"""OpenModelica's OMSimulator as a third master of hpfc.fmu: scenario 1 in Co-Simulation
gives fmpy's result to 1e-9 (scenario2.ssp is in test_scenario2_ssp.py).

Runs when an OMSimulator build is found (OMSIMULATOR_HOME, or the cache that
scripts/omsimulator-check builds into); skipped with the reason otherwise. The runner
(tests/python/masters/run_omsimulator.py, the C library through ctypes) runs in a
subprocess, so that a crash inside OMSimulator fails the test instead of the session.
"""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import hpfc_testlib as lib

MASTERS_DIR = Path(__file__).resolve().parent / "masters"
sys.path.insert(0, str(MASTERS_DIR))
import omsimulator  # noqa: E402

OMS_HOME = omsimulator.find_home()
pytestmark = pytest.mark.skipif(
    OMS_HOME is None, reason=f"no OMSimulator build: {omsimulator.where_looked()}; "
    "scripts/omsimulator-check builds one")

H = 1e-4
TOL = 1e-9
RECORD = ("P_r", "Q_r", "P_s", "Q_s", "v_dc", "u1_d", "u2_q")
TIMEOUT = 300


def _run(args):
    env = dict(os.environ, OMSIMULATOR_HOME=str(OMS_HOME))
    proc = subprocess.run([sys.executable, str(MASTERS_DIR / "run_omsimulator.py")]
                          + [str(a) for a in args], capture_output=True, text=True,
                          timeout=TIMEOUT, cwd=MASTERS_DIR, env=env)
    assert proc.returncode == 0, f"run_omsimulator exited with {proc.returncode}:\n{proc.stderr[-4000:]}"
    return proc


@pytest.fixture(scope="module", params=[False, True], ids=["centralised", "decentralised"])
def scenario1(request, fmu_path, scenario_csv, sim, tmp_path_factory):
    observer = request.param
    out = tmp_path_factory.mktemp("oms") / "s1.csv"
    args = [fmu_path, "--step", repr(H), "--stop", repr(lib.STOP_TIME), "--out", out,
            "--input-csv", scenario_csv, "--set", f"controller={lib.CONTROLLERS['FT-C']}",
            "--set", f"observer={str(observer).lower()}"]
    for name in RECORD:
        args += ["--record", name]
    _run(args)
    return np.genfromtxt(out, delimiter=",", names=True), sim(lib.CONTROLLERS["FT-C"], observer, H)


def test_omsimulator_runs_scenario_1_in_co_simulation_as_fmpy_does(scenario1):
    got, ref = scenario1
    n = round(lib.STOP_TIME / H)
    assert len(got) == len(ref) == n + 1
    assert np.allclose(got["time"], ref["time"], rtol=0, atol=1e-9)
    worst = {}
    for name in RECORD:
        diff = np.abs(got[name] - ref[name])
        k = int(np.argmax(diff))
        worst[name] = (float(diff[k]), float(got["time"][k]))
    print(f"OMSimulator vs fmpy (max |diff|, at t): {worst}")
    bad = {n: w for n, w in worst.items() if not w[0] <= TOL}
    assert not bad, f"OMSimulator departs from fmpy by more than {TOL}: {bad}"
    # The run goes through the scenario's reference steps (so a frozen run would fail).
    assert np.ptp(got["P_r"]) > 0.3


def test_the_runner_fails_with_the_reason_on_a_refused_start_value(fmu_path, tmp_path):
    env = dict(os.environ, OMSIMULATOR_HOME=str(OMS_HOME))
    proc = subprocess.run(
        [sys.executable, str(MASTERS_DIR / "run_omsimulator.py"), str(fmu_path), "--step", "1e-4",
         "--stop", "1e-3", "--out", str(tmp_path / "x.csv"), "--set", "i_max=-1",
         "--record", "P_r"], capture_output=True, text=True, timeout=TIMEOUT, cwd=MASTERS_DIR,
        env=env)
    assert proc.returncode == 1, proc.stderr
    assert "i_max" in proc.stderr, proc.stderr
    assert not (tmp_path / "x.csv").exists()


ME_SETTLED = 2e-3  # s after each input change
ME_TOL = 1e-3


def test_omsimulator_model_exchange_differs_from_co_simulation_only_after_input_changes(
        fmu_path, scenario_csv, sim, tmp_path):
    """Model Exchange through OMSimulator's CVODE (its default relative tolerance 1e-4; run
    in CV_NORMAL mode without a stop time, and re-initialised only at events, not when an
    input changes between communication points: SystemSC::doStepCVODE) agrees with fmpy's
    co-simulation to ME_TOL except in the ME_SETTLED after each of scenario 1's reference
    steps, where it takes the new references up to one communication step late. The
    second assertion documents that difference (README, OMSimulator section): if it fails,
    OMSimulator has changed and the README's sentence with it."""
    out = tmp_path / "me.csv"
    _run([fmu_path, "--mode", "me", "--step", repr(H), "--stop", repr(lib.STOP_TIME), "--out", out,
          "--input-csv", scenario_csv, "--set", f"controller={lib.CONTROLLERS['FT-C']}",
          "--set", "observer=false", "--record", "P_r", "--record", "Q_r"])
    got = np.genfromtxt(out, delimiter=",", names=True)
    ref = sim(lib.CONTROLLERS["FT-C"], False, H)
    assert len(got) == len(ref)
    t = got["time"]
    after = np.zeros(len(t), bool)
    for ts in lib.STEP_TIMES:
        after |= (t > ts + 1e-9) & (t < ts + ME_SETTLED - 1e-9)
    for name in ("P_r", "Q_r"):
        diff = np.abs(got[name] - ref[name])
        print(f"OMSimulator ME vs fmpy CS, {name}: {diff[~after].max():.3e} settled, "
              f"{diff[after].max():.3e} within {ME_SETTLED} s of an input change")
        assert diff[~after].max() < ME_TOL, (name, diff[~after].max())
        assert diff[after].max() > 1e-2, (name, diff[after].max())
