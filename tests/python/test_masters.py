"""Two independent co-simulation masters (DNV libcosim, Ecos) give fmpy's results.

The runners (tests/python/masters/) exit non-zero on a failure of the FMU and can crash
the process on a bad FMU, so they run in subprocesses. They hold inputs piecewise constant
while fmpy interpolates linearly between rows; the bundled scenario table has constant
segments, so the inputs are the same.
"""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import hpfc_testlib as lib

MASTERS_DIR = Path(__file__).resolve().parent / "masters"
RUNNERS = {"libcosim": MASTERS_DIR / "run_libcosim.py", "ecos": MASTERS_DIR / "run_ecos.py"}
H = 1e-4
RECORD = ("P_r", "Q_r")
TIMEOUT = 300


@pytest.fixture(scope="module")
def master_results(fmu_path, scenario_csv, tmp_path_factory):
    """master name -> (returncode, stdout, stderr, csv path); both masters run in parallel."""
    out_dir = tmp_path_factory.mktemp("masters")
    procs = {}
    for name, script in RUNNERS.items():
        out = out_dir / f"{name}.csv"
        cmd = [sys.executable, str(script), str(fmu_path),
               "--step", repr(H), "--stop", repr(lib.STOP_TIME), "--out", str(out),
               "--set", f"controller={lib.CONTROLLERS['FT-C']}", "--set", "observer=false",
               "--input-csv", str(scenario_csv)]
        for var in RECORD:
            cmd += ["--record", var]
        procs[name] = (subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                        text=True), out)
    results = {}
    for name, (proc, out) in procs.items():
        try:
            stdout, stderr = proc.communicate(timeout=TIMEOUT)
        except subprocess.TimeoutExpired:
            proc.kill()
            stdout, stderr = proc.communicate()
            stderr += f"\n[test] killed after {TIMEOUT} s"
        results[name] = (proc.returncode, stdout, stderr, out)
    return results


@pytest.fixture(scope="module")
def fmpy_result(sim):
    return sim(lib.CONTROLLERS["FT-C"], False, H)


def load(name, master_results):
    rc, stdout, stderr, out = master_results[name]
    assert rc == 0, (f"{name} runner exited with status {rc}\n"
                     f"--- stderr ---\n{stderr[-4000:]}\n--- stdout ---\n{stdout[-2000:]}")
    assert out.is_file(), f"{name} runner wrote no {out}"
    data = np.genfromtxt(out, delimiter=",", names=True)
    assert data.dtype.names == ("time",) + RECORD, data.dtype.names
    return data


@pytest.mark.parametrize("master", list(RUNNERS))
def test_master_matches_fmpy(master, master_results, fmpy_result):
    data = load(master, master_results)
    n = int(round(lib.STOP_TIME / H))
    assert len(data) == n + 1, f"{master}: {len(data)} rows, expected {n + 1}"
    assert len(fmpy_result) == n + 1
    assert np.allclose(data["time"], fmpy_result["time"], rtol=0, atol=1e-9)
    for var in RECORD:
        assert np.all(np.isfinite(data[var])), (master, var)
        diff = np.abs(data[var] - fmpy_result[var])
        i = int(np.argmax(diff))
        assert diff[i] < 1e-6, (f"{master} {var}: max |difference| to fmpy {diff[i]:.3e} "
                                f"at t={data['time'][i]:.4f} ({data[var][i]} vs {fmpy_result[var][i]})")


@pytest.mark.parametrize("master", list(RUNNERS))
def test_master_log_has_no_error(master, master_results):
    rc, stdout, stderr, _ = master_results[master]
    log = stdout + stderr
    for word in ("fmi2Error", "fmi2Fatal", "illegal call sequence"):
        assert word not in log, f"{master}: '{word}' in its output:\n{log[-4000:]}"
