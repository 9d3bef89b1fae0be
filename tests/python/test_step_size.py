"""Results do not depend on the communication step (all steps are multiples of the
FMU's 5 us solver grid): FT-C scenario 1 with steps 1e-3, 1e-4 and 1e-5 s."""

import numpy as np
import pytest

import hpfc_testlib as lib

STEPS = (1e-3, 1e-4, 1e-5)
COARSE = STEPS[0]


@pytest.fixture(scope="module")
def runs(sim):
    return {h: sim(lib.CONTROLLERS["FT-C"], False, h) for h in STEPS}


def on_coarse_grid(result, h):
    k = int(round(COARSE / h))
    sub = result[::k]
    return sub


def test_communication_points(runs):
    for h, r in runs.items():
        n = int(round(lib.STOP_TIME / h))
        assert len(r) == n + 1, (h, len(r))
        assert np.allclose(r["time"], np.arange(n + 1) * h, rtol=0, atol=1e-12), h


@pytest.mark.parametrize("h", STEPS[1:])
@pytest.mark.parametrize("var", ["P_r", "Q_r"])
def test_same_results_on_coarse_grid(runs, h, var):
    ref = runs[COARSE]
    sub = on_coarse_grid(runs[h], h)
    assert len(sub) == len(ref)
    assert np.allclose(sub["time"], ref["time"], rtol=0, atol=1e-12)
    diff = np.abs(sub[var] - ref[var])
    i = int(np.argmax(diff))
    assert diff[i] < 1e-6, (
        f"{var}: step {h} vs {COARSE}: max difference {diff[i]:.3e} at t={ref['time'][i]:.4f}")


def test_same_final_measures(runs):
    ref = runs[COARSE]
    for h in STEPS[1:]:
        for m in lib.MEASURES:
            assert runs[h][m][-1] == pytest.approx(ref[m][-1], rel=1e-9, abs=1e-15), (h, m)
