"""Results do not depend on the communication step: FT-C scenario 1, centralised and
decentralised, with steps 1e-3, 1e-4 and 1e-5 s, with the default error-controlled solver (agreement at the level of its
tolerance) and with RK4 on the fixed 5 us grid, to which all three steps are aligned (the
same internal steps, so agreement to rounding)."""

import numpy as np
import pytest

import hpfc_testlib as lib

STEPS = (1e-3, 1e-4, 1e-5)
COARSE = STEPS[0]
SOLVERS = {
    "error-controlled": {},
    "fixed grid": {"solver_tolerance": 0.0},
}
# Largest relative difference of the final performance measures between the steps. The
# error-controlled solver's measures are within about 2e-5 of a 10x finer fixed grid (MIAE,
# whose integrand |e| has kinks, is the worst), so different step sequences differ by as much.
MEASURES_REL = {"error-controlled": 1e-4, "fixed grid": 1e-9}


@pytest.fixture(scope="module", params=[(solver, observer) for solver in SOLVERS
                                         for observer in (False, True)],
                ids=lambda p: f"{p[0]}-{'decentralised' if p[1] else 'centralised'}")
def runs(request, sim):
    solver, observer = request.param
    return solver, {h: sim(lib.CONTROLLERS["FT-C"], observer, h, **SOLVERS[solver])
                    for h in STEPS}


def on_coarse_grid(result, h):
    k = int(round(COARSE / h))
    sub = result[::k]
    return sub


def test_communication_points(runs):
    _, runs = runs
    for h, r in runs.items():
        n = int(round(lib.STOP_TIME / h))
        assert len(r) == n + 1, (h, len(r))
        assert np.allclose(r["time"], np.arange(n + 1) * h, rtol=0, atol=1e-12), h


@pytest.mark.parametrize("h", STEPS[1:])
@pytest.mark.parametrize("var", ["P_r", "Q_r"])
def test_same_results_on_coarse_grid(runs, h, var):
    solver, runs = runs
    ref = runs[COARSE]
    sub = on_coarse_grid(runs[h], h)
    assert len(sub) == len(ref)
    assert np.allclose(sub["time"], ref["time"], rtol=0, atol=1e-12)
    diff = np.abs(sub[var] - ref[var])
    i = int(np.argmax(diff))
    assert diff[i] < 1e-6, (
        f"{solver}: {var}: step {h} vs {COARSE}: max difference {diff[i]:.3e} "
        f"at t={ref['time'][i]:.4f}")


def test_same_final_measures(runs):
    solver, runs = runs
    ref = runs[COARSE]
    for h in STEPS[1:]:
        for m in lib.MEASURES:
            assert runs[h][m][-1] == pytest.approx(
                ref[m][-1], rel=MEASURES_REL[solver], abs=1e-15), (solver, h, m)
