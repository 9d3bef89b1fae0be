"""IEEE 30-bus co-simulation (examples/ieee30, paper section 4.4): the pandapower master
with the HPFC on branch 1-2 and a wind farm at bus 4.

Short runs (1.5 s of the wind profile, 10 ms macro steps), each memoised per module.
"""

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "examples" / "ieee30"))

import ieee30  # noqa: E402

DURATION = 1.5
MACRO_STEP = 0.01


@pytest.fixture(scope="module")
def wind():
    return ieee30.WindProfile.load()


@pytest.fixture(scope="module")
def consistency(fmu_path):
    return ieee30.consistency(fmu_path, duration=0.2, macro_step=MACRO_STEP)


@pytest.fixture(scope="module")
def centralised(fmu_path, wind):
    return ieee30.run_with_hpfc(DURATION, MACRO_STEP, wind=wind, observer=False,
                                fmu_path=fmu_path)


@pytest.fixture(scope="module")
def decentralised(fmu_path, wind):
    return ieee30.run_with_hpfc(DURATION, MACRO_STEP, wind=wind, observer=True,
                                fmu_path=fmu_path)


@pytest.fixture(scope="module")
def plain(wind):
    return ieee30.run_without_hpfc(DURATION, MACRO_STEP, wind=wind)


def test_consistency_with_plain_power_flow(consistency):
    """Wind off, references = the plain branch's own flow into bus 2: every bus voltage of
    the coupled steady state equals the plain power flow's."""
    c = consistency
    assert c["max_dvm_pu"] < 1e-3, c
    assert c["max_dva_deg"] < 0.05, c
    # Bus 2 is a PV bus, so Q_r shows in its generator, not in its voltage: the generator
    # makes up the HPFC's Q tracking error and nothing more.
    assert abs(c["d_gen2_q"] + c["dQ_r"]) < 5e-4, c
    assert abs(c["d_gen2_q"]) < 0.01, c
    # The schedule really is the plain branch's flow (the line's to-end, sign flipped).
    assert c["P_ref"] == pytest.approx(1.681, abs=1e-3)
    assert c["Q_ref"] == pytest.approx(-0.345, abs=1e-3)


def test_sending_end_power_is_receiving_end_plus_losses(consistency):
    """P_s (a load at bus 1) = P_r (a generation at bus 2) + the line's and the converters'
    copper losses; the rest (series capacitor, DC link in steady state) is negligible."""
    run = consistency["run"]
    split = ieee30.losses(run)
    last = run.table.iloc[-1]
    assert last.P_1 > last.P_12 > 0
    assert 0 < split["total"] < 0.1 * last.P_12, split
    assert abs(split["rest"]) < 1e-4, split
    # The slack supplies the HPFC's draw: it carries P_s - p_from more than without it,
    # less what the HPFC delivers to bus 2 beyond the plain flow (its tracking error).
    c = consistency
    assert c["d_slack_p"] == pytest.approx(c["P_s"] - c["p_from"] - c["dP_r"], abs=1e-4)


def test_hpfc_holds_schedule_while_wind_varies(centralised, plain):
    s = ieee30.summary(centralised, plain)
    # the wind profile does vary over the run
    assert s["wind_max"] - s["wind_min"] > 0.1, s
    assert s["P_err_rel"] < 0.01, s
    assert s["Q_err"] < 0.01, s
    # without the HPFC the same wind moves the branch flow by more than 5 %
    assert s["plain_P_move_rel"] > 0.05, s


def test_decentralised_matches_centralised(centralised, decentralised):
    a, b = centralised.table, decentralised.table
    assert len(a) == len(b) == round(DURATION / MACRO_STEP) + 1
    for col in ("P_12", "Q_12", "P_1", "slack_p", "p_1_3", "p_2_4", "va_2"):
        scale = np.max(np.abs(a[col]))
        dev = np.max(np.abs(b[col] - a[col])) / scale
        assert dev < 0.02, (col, dev)
