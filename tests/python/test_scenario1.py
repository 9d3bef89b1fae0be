"""Scenario 1 (docs/model.md section 9) through fmpy: the four controllers, centralised and
decentralised, against the orderings and tracking claims of sections 7-8.

The centralised runs use a 1e-5 s communication step (output interval = step). The FMU's
own measures come from its 5 us RK4; re-computing them with the trapezoidal rule needs
samples fine enough to resolve the sub-millisecond transients after the steps: at 1e-4 s
the trapezoidal estimate of MIAE_P (FT-C) is about 3 % low, at 1e-5 s about 0.1 %.
"""

import numpy as np
import pytest

import hpfc_testlib as lib

H_CENTRAL = 1e-5
H_OBSERVER = 1e-4


@pytest.fixture(scope="module")
def central(sim):
    """controller name -> centralised (observer=false) scenario-1 result."""
    return {name: sim(code, False, H_CENTRAL) for name, code in lib.CONTROLLERS.items()}


@pytest.fixture(scope="module")
def decentral(sim):
    """Decentralised (observer=true) FT-C scenario-1 result."""
    return sim(lib.CONTROLLERS["FT-C"], True, H_OBSERVER)


def final(result, name):
    return float(result[name][-1])


def test_runs_reach_stop_time(central, decentral):
    for name, r in {**central, "FT-C/observer": decentral}.items():
        assert r["time"][-1] == pytest.approx(lib.STOP_TIME, abs=1e-12), name
        for var in lib.RECORDED:
            assert np.all(np.isfinite(r[var])), f"{name}: {var} not finite"


def test_start_in_steady_state(central, scenario_input):
    """Section 8: the plant starts in the steady state of the t = 0 references."""
    p0 = float(lib.held(scenario_input, "P_ref", 0.0))
    q0 = float(lib.held(scenario_input, "Q_ref", 0.0))
    for name, r in central.items():
        assert r["P_r"][0] == pytest.approx(p0, abs=1e-9), name
        assert r["Q_r"][0] == pytest.approx(q0, abs=1e-9), name
        assert r["v_dc"][0] == pytest.approx(1.0, abs=1e-9), name


@pytest.mark.parametrize("quantity", ["P", "Q"])
def test_mise_ordering(central, quantity):
    """FT-C lowest MISE, then ECN-C and DFT-C, PI-C worst (section 8)."""
    mise = {name: final(r, f"MISE_{quantity}") for name, r in central.items()}
    assert all(v > 0 for v in mise.values()), mise
    assert mise["FT-C"] < mise["ECN-C"], mise
    assert mise["FT-C"] < mise["DFT-C"], mise
    assert mise["ECN-C"] < mise["PI-C"], mise
    assert mise["DFT-C"] < mise["PI-C"], mise


@pytest.mark.parametrize("quantity", ["P", "Q"])
def test_pi_much_worse_than_ft(central, quantity):
    """Section 8: PI-C about ten times worse than FT-C in MISE; require at least 5x."""
    ft = final(central["FT-C"], f"MISE_{quantity}")
    pi = final(central["PI-C"], f"MISE_{quantity}")
    assert pi >= 5.0 * ft, f"MISE_{quantity}: PI-C {pi:.3e} < 5 x FT-C {ft:.3e}"


@pytest.mark.parametrize("controller", list(lib.CONTROLLERS))
@pytest.mark.parametrize("quantity", ["P", "Q"])
def test_measures_match_recomputation(central, scenario_input, controller, quantity):
    """The FMU's MISE/MIAE/MITAE equal the section-7 integrals of the recorded outputs."""
    r = central[controller]
    t = r["time"]
    ref = lib.held(scenario_input, f"{quantity}_ref", t)
    t_a, t_b = 0.3, 0.7  # metric_t_start, metric_t_end defaults
    mine = lib.window_measures(t, r[f"{quantity}_r"], ref, t_a, t_b)
    for kind, value in mine.items():
        fmu_value = final(r, f"{kind}_{quantity}")
        assert fmu_value > 0, (controller, kind, fmu_value)
        assert lib.rel(value, fmu_value) < 0.01, (
            f"{controller} {kind}_{quantity}: FMU {fmu_value:.6e}, "
            f"trapezoidal from outputs {value:.6e} ({100 * lib.rel(value, fmu_value):.2f} %)")


def test_measures_zero_before_window(central):
    """Before metric_t_start nothing has been accumulated yet."""
    for name, r in central.items():
        i = lib.index_at(r, 0.29)
        for m in lib.MEASURES + lib.EFFORTS:
            assert r[m][i] == 0.0, (name, m, r[m][i])


def test_measures_accumulate_monotonically(central):
    for name, r in central.items():
        for m in lib.MEASURES + lib.EFFORTS:
            assert np.all(np.diff(r[m]) >= 0.0), (name, m)


def test_efforts_match_recomputation(central):
    """Control effort (1/t_d) int u^2 dt per channel (section 7). DFT-C is left out: its
    u chatters at the 5 us solver rate, which 1e-5 s samples alias (about 1 % off)."""
    for name, r in central.items():
        if name == "DFT-C":
            continue
        t = r["time"]
        m = (t >= 0.3 - lib.T_EPS) & (t <= 0.7 + lib.T_EPS)
        for ch in ("u1_d", "u1_q", "u2_d", "u2_q"):
            mine = np.trapezoid(r[ch][m] ** 2, t[m]) / 0.4
            fmu_value = final(r, f"effort_{ch}")
            assert lib.rel(mine, fmu_value) < 0.01, (name, ch, mine, fmu_value)


@pytest.mark.parametrize("t_step", lib.STEP_TIMES)
def test_ftc_tracks_p_20ms_after_steps(central, scenario_input, t_step):
    r = central["FT-C"]
    t = t_step + 0.020
    p_ref = float(lib.held(scenario_input, "P_ref", t))
    p = float(r["P_r"][lib.index_at(r, t)])
    assert abs(p - p_ref) < 0.01 * abs(p_ref), f"t={t}: P_r={p}, P_ref={p_ref}"


def test_dftc_chatters_ftc_does_not(central):
    """Section 8: DFT-C chatters visibly in v_dc and u, FT-C does not (last 0.1 s)."""
    def tv(r, names):
        m = r["time"] >= 0.6 - lib.T_EPS
        return sum(lib.total_variation(r[n][m]) for n in names)

    for names in (["v_dc"], ["u1_d", "u1_q", "u2_d", "u2_q"]):
        ft = tv(central["FT-C"], names)
        dft = tv(central["DFT-C"], names)
        assert dft > 100.0 * ft, (names, ft, dft)


@pytest.mark.parametrize("t_step", lib.STEP_TIMES)
def test_decentralised_ftc_tracks_p_20ms_after_steps(decentral, scenario_input, t_step):
    r = decentral
    t = t_step + 0.020
    p_ref = float(lib.held(scenario_input, "P_ref", t))
    p = float(r["P_r"][lib.index_at(r, t)])
    assert abs(p - p_ref) < 0.02 * abs(p_ref), f"t={t}: P_r={p}, P_ref={p_ref}"


def test_decentralised_estimation_error(decentral, scenario_input):
    r = decentral
    err_d, err_q = r["vr_err_d"], r["vr_err_q"]
    assert np.all(np.isfinite(err_d)) and np.all(np.isfinite(err_q))
    e_end = np.hypot(err_d[-1], err_q[-1])
    print(f"decentralised FT-C: |vr_err| at t=0.7 s = {e_end:.4g} "
          f"(d {err_d[-1]:+.4g}, q {err_q[-1]:+.4g}); "
          f"max over t>=0.05 s = {np.hypot(err_d, err_q)[r['time'] >= 0.05].max():.4g}")
    assert e_end < 0.05, (err_d[-1], err_q[-1])
    # vr_err is theta_hat - v_r with v_r the true phasor of the inputs
    mag = float(lib.held(scenario_input, "Vr_mag", r["time"][-1]))
    ang = float(lib.held(scenario_input, "Vr_angle", r["time"][-1]))
    assert err_d[-1] == pytest.approx(r["vr_hat_d"][-1] - mag * np.cos(ang), abs=1e-9)
    assert err_q[-1] == pytest.approx(r["vr_hat_q"][-1] - mag * np.sin(ang), abs=1e-9)


def test_decentralised_differs_from_centralised(decentral, sim):
    """observer=true really switches the reference calculator to the estimate."""
    c = sim(lib.CONTROLLERS["FT-C"], False, H_OBSERVER)
    assert np.max(np.abs(decentral["P_r"] - c["P_r"])) > 1e-4
