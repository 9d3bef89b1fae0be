"""Helpers shared by the Python tests of the hpfc FMU (imported by conftest.py and the tests).

Scenario 1 (docs/model.md section 9) is driven by the input table that the FMU bundles as
resources/scenario1_input.csv: an fmpy input table whose segments are constant, with
duplicated time rows at the steps (0.1, 0.3, 0.5 s).
"""

import io
import math
import os
import zipfile
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
# HPFC_FMU overrides the FMU under test (e.g. to check that the tests catch a broken one).
FMU_PATH = Path(os.environ.get("HPFC_FMU") or REPO / "target" / "fmu" / "hpfc.fmu")
SCENARIO_CSV_MEMBER = "resources/scenario1_input.csv"

CONTROLLERS = {"FT-C": 1, "ECN-C": 2, "DFT-C": 3, "PI-C": 4}
STEP_TIMES = (0.1, 0.3, 0.5)
STOP_TIME = 0.7

MEASURES = ("MISE_P", "MIAE_P", "MITAE_P", "MISE_Q", "MIAE_Q", "MITAE_Q")
EFFORTS = ("effort_u1_d", "effort_u1_q", "effort_u2_d", "effort_u2_q")

# Everything the tests look at; recorded in every simulation (a superset is cheap).
RECORDED = (
    "P_r", "Q_r", "P_s", "Q_s", "v_dc", "u1_d", "u1_q", "u2_d", "u2_q",
    "vr_hat_d", "vr_hat_q", "vr_err_d", "vr_err_q",
) + MEASURES + EFFORTS

# Time tolerance for matching communication points (n*h in double) with table times.
T_EPS = 1e-9


def scenario_csv_bytes(fmu_path):
    """The bundled scenario-1 input table, as bytes, read from the .fmu zip."""
    with zipfile.ZipFile(fmu_path) as z:
        return z.read(SCENARIO_CSV_MEMBER)


def parse_input_table(data):
    """fmpy-style input table (structured array, first field `time`) from CSV bytes."""
    table = np.genfromtxt(io.BytesIO(data), delimiter=",", names=True, dtype=np.float64)
    assert table.dtype.names[0] == "time", table.dtype.names
    return table


def held(table, name, t):
    """Value of input `name` at time(s) t, piecewise constant and right-continuous: the
    last row with time <= t applies (so a duplicated time row is a step at that time)."""
    t = np.asarray(t, dtype=float)
    i = np.searchsorted(table["time"], t + T_EPS, side="right") - 1
    return table[name][np.clip(i, 0, len(table) - 1)]


def index_at(result, t):
    """Index of the communication point closest to t (asserting it is on the grid)."""
    i = int(np.argmin(np.abs(result["time"] - t)))
    assert abs(result["time"][i] - t) < T_EPS, (t, result["time"][i])
    return i


def simulate(fmu_path, table, controller, observer, step, outputs=RECORDED,
             stop_time=STOP_TIME, start_values=None):
    """Scenario 1 through fmpy.simulate_fmu with communication step = output interval."""
    import fmpy

    values = {"controller": int(controller), "observer": bool(observer)}
    values.update(start_values or {})
    return fmpy.simulate_fmu(
        str(fmu_path),
        start_time=0.0,
        stop_time=stop_time,
        step_size=step,
        output_interval=step,
        start_values=values,
        input=table,
        output=list(outputs),
    )


def window_measures(time, signal, reference, t_a, t_b):
    """docs/model.md section 7, re-computed with the trapezoidal rule from sampled values:
    MISE = (1/t_d) int e^2, MIAE = (1/t_d) int |e|, MITAE = (1/t_d) int (t - t_a)|e|."""
    m = (time >= t_a - T_EPS) & (time <= t_b + T_EPS)
    t = time[m]
    e = (signal - reference)[m]
    assert abs(t[0] - t_a) < T_EPS and abs(t[-1] - t_b) < T_EPS, (t[0], t[-1])
    t_d = t_b - t_a
    return {
        "MISE": np.trapezoid(e * e, t) / t_d,
        "MIAE": np.trapezoid(np.abs(e), t) / t_d,
        "MITAE": np.trapezoid((t - t_a) * np.abs(e), t) / t_d,
    }


def total_variation(x):
    return float(np.sum(np.abs(np.diff(x))))


def rel(a, b):
    """Relative difference of a with respect to b."""
    return abs(a - b) / abs(b) if b != 0 else (0.0 if a == 0 else math.inf)
