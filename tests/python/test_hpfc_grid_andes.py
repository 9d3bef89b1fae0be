"""hpfc_grid.andes: the HPFC on a tie-line circuit of Kundur's two-area system in ANDES,
a three-phase fault next to it, macro steps of 10 ms and 1 ms (short runs: the fault at
0.2-0.3 s, 0.8 s in all)."""

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "examples" / "andes"))

import kundur  # noqa: E402

from hpfc_grid import FmuError, UnknownLineError  # noqa: E402

DURATION = 0.8
FAULT = (kundur.FAULT_BUS, 0.2, 0.3, kundur.FAULT_XF)


@pytest.fixture(scope="module")
def runs(fmu_path):
    return {h: kundur.run(DURATION, h, fmu_path=fmu_path, fault=FAULT) for h in (0.01, 0.001)}


@pytest.fixture(scope="module")
def plain():
    return kundur.run(DURATION, 0.01, with_hpfc=False, fault=FAULT)


def test_hpfc_holds_its_schedule_through_the_fault(runs, plain):
    t = runs[0.01]
    P = t.attrs["P_ref"]
    assert 0.5 < P < 1.0  # the line's own flow in the case's power flow
    # the fault is real: about half the voltage at the HPFC's bus 8, and the plain line's
    # flow collapses and swings
    assert 0.3 < t["v.8"].min() < 0.7
    after = plain.time >= 0.3
    assert np.ptp(plain.P_line[after]) > 0.3
    # the HPFC's flow stays on schedule before and from 0.1 s after clearing
    held = (t.time < 0.2) | (t.time >= 0.4)
    assert np.max(np.abs(t.P_line[held] - P)) < 1e-3
    assert np.max(np.abs(t.Q_line[held] - t.attrs["Q_ref"])) < 5e-3


def test_start_is_the_plain_cases_steady_state(runs, plain):
    t = runs[0.01]
    before = t.time < 0.2
    s_h, s_p = kundur.interarea(t), kundur.interarea(plain)
    # the schedule is the line's own flow, so the generators start where the plain case
    # does, but for the HPFC's losses and the line charging it drops (measured 1.6e-3 rad)
    assert abs(s_h.iloc[0] - s_p.iloc[0]) < 5e-3
    # before the fault nothing swings; what drifts (4e-5 rad in 0.2 s) is FT-C's settling
    # to its steady-state offset of 1.4e-4 pu against the plant's 10 % mismatch
    assert np.ptp(s_h[before]) < 2e-4 and np.ptp(t["omega.1"][before]) < 1e-5


def test_coupling_is_stable_at_10_ms_and_1_ms(runs):
    d = kundur.compare(runs[0.01], runs[0.001])
    # measured: 4e-5 rad, 2e-6 pu speed, 2.5e-4 pu flow, 1.4e-4 pu voltage (5 s run)
    assert d["interarea"] < 1e-3, d
    assert d["omega"] < 1e-4, d
    assert d["P_line"] < 2e-3, d
    for t in runs.values():
        assert np.all(np.isfinite(t.select_dtypes(float).to_numpy()))
        assert np.max(np.abs(t["hpfc.v_dc"] - 1.0)) < 0.2


def test_the_hpfc_draws_its_delivery_plus_losses(runs):
    t = runs[0.01].iloc[-1]
    assert 0 < t["hpfc.P_s"] - t["hpfc.P_r"] < 0.05


def test_a_bolted_fault_at_the_hpfc_bus_is_refused_by_the_fmu(fmu_path):
    with pytest.raises(FmuError, match=r"Vr_mag = .* rejected: must be finite and lie in \[1e-2, 1e1\]"):
        kundur.run(0.3, 0.01, fmu_path=fmu_path, fault=(8, 0.1, 0.2, 1e-4))


def test_unknown_line(fmu_path):
    from hpfc_grid.andes import AndesCoupling

    with pytest.raises(UnknownLineError, match="no line 'Line_99'"):
        AndesCoupling(kundur.case(), "Line_99", 0.5, 0.0, fmu_path=fmu_path)
