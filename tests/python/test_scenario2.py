"""Scenario 2 (paper 4.2, docs/model.md section 2.2): the two-bus network of examples/scenario2, its
coupling to the FMU, the THD helper and the ride-through criteria of issue 13.

The network tests need no FMU. The ride-through runs start closer to the fault than the
example (fault at 0.04 s instead of 0.2 s: the FMU starts in steady state), last 0.2 s and
are memoised per session. Tests marked `converter_model_2` need the three-level NPC model
and fail, naming the parameter, on an FMU without it.
"""

import cmath
import math
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO))

from examples.scenario2 import master as m  # noqa: E402
from examples.scenario2 import network as nw  # noqa: E402

T_ON, DURATION, STOP = 0.04, 0.1, 0.2
CYCLE = 0.02


# ---------------------------------------------------------------- the network alone

@pytest.fixture(scope="module")
def data():
    return nw.scenario_data()


@pytest.fixture(scope="module")
def design_currents(data):
    S_s, S_r = nw.HPFC_DESIGN_INJECTIONS
    pre = nw.TwoBusNetwork(data).solve_powers(S_s, S_r)
    return (S_s / pre.V_s).conjugate(), (S_r / pre.V_r).conjugate()


def kcl_residual(sol, S_s, S_r):
    """Largest current mismatch at s, r and m, each branch current from its own law."""
    d = sol.data
    z = d.Z_line / 2
    i_src_s = (d.E_s - sol.V_s) / (1j * d.X_s)
    i_src_r = (d.E_r - sol.V_r) / (1j * d.X_r)
    i_sm, i_mr = (sol.V_s - sol.V_m) / z, (sol.V_m - sol.V_r) / z
    i_f = 0 if sol.R_f is None else sol.V_m / sol.R_f
    hpfc_s = (S_s / sol.V_s).conjugate()  # drawn from s
    hpfc_r = (S_r / sol.V_r).conjugate()  # delivered into r
    return max(abs(i_src_s - i_sm - hpfc_s), abs(i_src_r + i_mr + hpfc_r),
               abs(i_sm - i_mr - i_f))


def test_pre_fault_voltages_are_within_two_percent_of_nominal(data):
    S_s, S_r = nw.HPFC_DESIGN_INJECTIONS
    # from the network without the HPFC, not from the design point
    sol = nw.TwoBusNetwork(data).solve_powers(S_s, S_r)
    assert abs(abs(sol.V_s) - 1) < 0.02 and abs(abs(sol.V_r) - 1) < 0.02, sol
    assert abs(cmath.phase(sol.V_s)) < 1e-9  # the FMU's frame is aligned with v_s
    assert math.degrees(cmath.phase(sol.V_s) - cmath.phase(sol.V_r)) == pytest.approx(5.0, abs=1e-6)
    assert kcl_residual(sol, S_s, S_r) < 1e-9


@pytest.mark.parametrize("R_f, injection", [(None, "power"), (0.5, "power"), (0.2, "power"),
                                             (0.07, "current"), (0.01, "current")])
def test_network_solution_obeys_kirchhoff_and_balances_power(data, R_f, injection):
    net = nw.TwoBusNetwork(data)
    if injection == "power":  # Newton from a flat start
        S_s, S_r = complex(1.1, 0.05), complex(1.0, -0.1)
        sol = net.solve_powers(S_s, S_r, R_f, start=np.array([1.0, 1.0], dtype=complex))
    else:  # deep in a fault constant power has no solution here (see the next tests)
        sol = net.solve_currents(0.9, 0.9 * cmath.exp(-0.3j), R_f)
        S_s, S_r = sol.S_s, sol.S_r
    assert kcl_residual(sol, S_s, S_r) < 1e-9
    b = sol.balance()
    assert abs(b["remainder"]) < 1e-9, b
    # the fault dissipates, line 2 dissipates, the sources' reactances do not
    assert b["line2"] > 0 and (b["fault"] > 0) == (R_f is not None)


def test_power_and_current_injection_agree_at_the_same_point(data):
    """A constant-power solution and the current-injection solve with the currents of that
    solution are the same network state."""
    net = nw.TwoBusNetwork(data)
    S_s, S_r = complex(1.05, 0.02), complex(0.98, -0.03)
    a = net.solve_powers(S_s, S_r, 0.3)
    b = net.solve_currents((S_s / a.V_s).conjugate(), (S_r / a.V_r).conjugate(), 0.3)
    assert abs(a.V_s - b.V_s) < 1e-10 and abs(a.V_r - b.V_r) < 1e-10


@pytest.mark.parametrize("fault, target", [(nw.paper_fault, 0.5), (nw.deep_fault, 0.3)])
def test_fault_retains_the_designed_voltage(data, design_currents, fault, target):
    """The fault's first step, as the coupling gives it to the network: the HPFC's
    pre-fault currents, R_f on."""
    f = fault(data)
    sol = nw.TwoBusNetwork(data).solve_currents(*design_currents, f.R_f)
    mean = 0.5 * (abs(sol.V_s) + abs(sol.V_r))
    assert mean == pytest.approx(target, abs=0.02), (abs(sol.V_s), abs(sol.V_r))
    assert abs(sol.V_s) < abs(sol.V_r) < 1.0  # the HPFC draws at s and injects at r
    assert abs(sol.balance()["remainder"]) < 1e-9
    # a bolted fault sags deeper, no fault not at all
    bolted = nw.TwoBusNetwork(data).solve_currents(*design_currents, 1e-9)
    assert 0.5 * (abs(bolted.V_s) + abs(bolted.V_r)) < mean


@pytest.mark.parametrize("S_s, S_r, X_s, X_r, delta_deg, V", [
    (complex(1.06, 0.0), complex(1.0, 0.0), 0.25, 0.25, 5.0, 1.0),
    (complex(0.5, -0.2), complex(0.45, 0.3), 0.1, 0.4, -8.0, 1.03),
    (complex(1.7, 0.4), complex(1.6, -0.3), 0.15, 0.15, 12.0, 0.98)])
def test_designed_sources_put_the_buses_where_asked(S_s, S_r, X_s, X_r, delta_deg, V):
    """design_sources is exact: solving the network it returns (Newton, from the network
    without the HPFC) gives the requested bus voltages back."""
    d = nw.design_sources(S_s, S_r, X_s, X_r, math.radians(delta_deg), V)
    sol = nw.TwoBusNetwork(d).solve_powers(S_s, S_r, start=np.array([1.0, 1.0], dtype=complex))
    assert abs(sol.V_s - V) < 1e-9
    assert abs(sol.V_r - V * cmath.exp(-1j * math.radians(delta_deg))) < 1e-9
    assert kcl_residual(sol, S_s, S_r) < 1e-9


def test_constant_power_beyond_the_transfer_limit_names_the_cause(data):
    net = nw.TwoBusNetwork(data)
    with pytest.raises(nw.NetworkDidNotConverge, match=r"Newton did not converge.*S_s = 3\.0000"):
        net.solve_powers(3.0, 3.0, nw.deep_fault(data).R_f)


def test_fault_schedule_switches_at_the_communication_points():
    f = nw.Fault(R_f=0.1, t_on=0.2, duration=0.1)
    h = 1e-4
    on = [k for k in range(4000) if f.active(k * h)]
    assert on[0] == 2000 and on[-1] == 2999 and len(on) == 1000  # 5 cycles of 100 steps


def test_coupling_step_at_the_design_point_returns_the_design_voltages(data):
    net = nw.TwoBusNetwork(data)
    S_s, S_r = nw.HPFC_DESIGN_INJECTIONS
    y = {"P_s": S_s.real, "Q_s": S_s.imag, "P_r": S_r.real, "Q_r": S_r.imag}
    held = (1.0, 0.0, 1.0, -math.radians(5))
    for injection in ("power", "current"):
        sol = m.coupling_step(net, nw.paper_fault(data), 0.0, y, held, injection)
        assert np.allclose(sol.phasors(), held, atol=1e-9), (injection, sol.phasors())
        during = m.coupling_step(net, nw.paper_fault(data), 0.25, y, held, "current")
        assert during.R_f is not None and abs(during.V_s) < 0.6


# ---------------------------------------------------------------- THD

def test_thd_of_a_synthetic_waveform():
    dt, f0 = 1e-5, 50.0
    t = np.arange(int(round(2 / f0 / dt))) * dt  # two cycles
    x = (0.3 + 2.0 * np.cos(2 * np.pi * f0 * t + 0.4) + 0.2 * np.sin(2 * np.pi * 5 * f0 * t)
         + 0.1 * np.cos(2 * np.pi * 41 * f0 * t - 1.0) + 0.05 * np.cos(2 * np.pi * 7.5 * f0 * t))
    # the interharmonic at 7.5 f0 and the DC offset are not harmonics
    assert m.thd(x, dt) == pytest.approx(math.hypot(0.2, 0.1) / 2.0, rel=1e-9)
    assert m.thd(x, dt, max_harmonic=40) == pytest.approx(0.2 / 2.0, rel=1e-9)
    with pytest.raises(ValueError, match="whole number"):
        m.thd(x[:-7], dt)


def test_thd_of_a_square_wave_approaches_its_known_value():
    """A square wave's THD is sqrt(pi^2/8 - 1) = 0.4834 with all odd harmonics."""
    dt = 1e-6
    t = np.arange(20000) * dt  # one cycle, 20000 samples
    x = np.sign(np.sin(2 * np.pi * 50 * t + 1e-9))
    assert m.thd(x, dt) == pytest.approx(math.sqrt(math.pi ** 2 / 8 - 1), rel=2e-3)


# ---------------------------------------------------------------- the FMU in the network

def test_a_bad_parameter_is_an_fmu_error_naming_it(fmu_path):
    with pytest.raises(m.FmuError, match="plant.X_line"):
        m.run(start_values={"plant.X_line": 1e300}, fmu_path=fmu_path, stop=0.001)


@pytest.fixture(scope="session")
def ride(fmu_path):
    cache = {}

    def get(model, observer, fault, controller=1):
        key = (model, observer, fault, controller)
        if key not in cache:
            make = {"paper": nw.paper_fault, "deep": nw.deep_fault}[fault]
            r = m.run(converter_model=model, observer=observer, controller=controller,
                      fault=make(t_on=T_ON, duration=DURATION), stop=STOP, fmu_path=fmu_path)
            cache[key] = (r, m.ride_through(r))
        return cache[key]

    return get


def needs_model(fmu_path, model):
    if model == 2 and "converter_model" not in m.fmu_variables(fmu_path):
        pytest.fail(f"{fmu_path} has no parameter converter_model: the three-level NPC model "
                    "(converter_model = 2) is missing from this build", pytrace=False)


# The runs use scenario 2's protections (master.PROTECTIONS). Measured on main 86491c0: the
# three-level model's DC link dips to 0.786 (centralised) and 0.782 (decentralised) in the
# deep fault, 2 % below the band. The marker is strict: the day the FMU meets the criterion
# the XPASS fails the suite and the marker goes. It is not a skip: the case runs and every
# assertion is evaluated.
NOT_YET = pytest.mark.xfail(strict=True, reason=(
    "issue 13: in the network's deep fault (0.3 pu, phase jump -13/-24 deg) the three-level "
    "model's v_dc dips to 0.78-0.79 pu with the protections, below the 0.8 pu of the "
    "criterion; everything else is met"))
CASES = [pytest.param(model, obs, fault, id=f"{'npc' if model == 2 else 'average'}-"
                      f"{'dec' if obs else 'cen'}-{fault}",
                      marks=([pytest.mark.converter_model_2] if model == 2 else [])
                      + ([NOT_YET] if (model, fault) == (2, "deep") else []))
         for model in (1, 2) for obs in (False, True) for fault in ("paper", "deep")]


@pytest.mark.parametrize("model, observer, fault", CASES)
def test_ft_c_rides_through(fmu_path, ride, model, observer, fault):
    needs_model(fmu_path, model)
    r, rt = ride(model, observer, fault)
    assert r.ok, f"{r.label()}: {r.error}"
    assert len(r.table) and r.table["time"].iloc[-1] == pytest.approx(STOP)
    # the sag the FMU saw came from the network and is the one designed
    target = 0.5 if fault == "paper" else 0.3
    first = r.table[r.table.fault == 1].iloc[0]
    assert 0.5 * (first.Vs_mag + first.Vr_mag) == pytest.approx(target, abs=0.02)
    assert rt["vdc_min"] >= 0.8 and rt["vdc_max"] <= 1.2, (rt["vdc_min"], rt["vdc_max"])
    assert rt["t_restore_P"] <= CYCLE, f"P_r restored {rt['t_restore_P']} s after clearance"
    assert rt["t_restore_Q"] <= CYCLE, f"Q_r restored {rt['t_restore_Q']} s after clearance"


def test_without_the_protections_the_run_ends_with_the_fmus_message(fmu_path):
    """The FMU's defaults (no protection): the average model's centralised DC link
    collapses in the paper's fault (docs/model.md section 5). The run stops at the failed
    step and carries the FMU's own log message."""
    r = m.run(converter_model=1, observer=False, fault=nw.paper_fault(t_on=T_ON, duration=DURATION),
              stop=STOP, fmu_path=fmu_path, protections=False)
    assert not r.ok and "DC-link voltage collapsed" in r.error, r.error
    assert T_ON < r.table.time.iloc[-1] < T_ON + DURATION


def test_constant_power_coupling_stops_at_the_fault_with_the_networks_message(fmu_path):
    """With the HPFC as constant powers the network has no solution at the fault's first
    step (bus s cannot deliver the pre-fault 1.06 pu at that sag): the run ends there and
    says so."""
    r = m.run(converter_model=1, observer=False, fault=nw.paper_fault(t_on=T_ON, duration=DURATION),
              stop=STOP, fmu_path=fmu_path, injection="power")
    assert not r.ok and "Newton did not converge" in r.error and "R_f = 0.07" in r.error, r.error
    assert r.table.time.iloc[-1] == pytest.approx(T_ON)


@pytest.mark.parametrize("observer", [False, True], ids=["cen", "dec"])
def test_pre_fault_state_is_the_networks_steady_state(fmu_path, ride, observer):
    """Before the fault the network stays at its design point with the FMU in the loop."""
    r, rt = ride(1, observer, "paper")
    pre = r.table[r.table.time < T_ON - 1e-9]
    assert np.all(np.abs(pre.Vs_mag - 1) < 0.02) and np.all(np.abs(pre.Vr_mag - 1) < 0.02)
    assert rt["P_pre"] == pytest.approx(m.P_REF, rel=0.01)


@pytest.mark.converter_model_2
def test_the_run_is_the_coupling_function_step_by_step(fmu_path, ride, data):
    """Replaying coupling_step on the recorded outputs reproduces, step by step, the inputs
    the master gave the FMU: the loop is the one-step-lag scheme and nothing else (what
    another master is compared against)."""
    needs_model(fmu_path, 2)
    r, _ = ride(2, False, "paper")
    fault = nw.paper_fault(data, t_on=T_ON, duration=DURATION)
    tab = r.table
    assert len(tab) > 1000
    net = nw.TwoBusNetwork(data)
    t, flag = tab.time.to_numpy(), tab.fault.to_numpy()
    inputs = tab[list(m.INPUTS)].to_numpy()
    powers = tab[["P_s", "Q_s", "P_r", "Q_r"]].to_numpy()
    worst = 0.0
    for k in range(len(tab) - 1):
        y = dict(zip(("P_s", "Q_s", "P_r", "Q_r"), powers[k]))
        sol = m.coupling_step(net, fault, t[k], y, tuple(inputs[k]), "current")
        worst = max(worst, float(np.max(np.abs(np.subtract(sol.phasors(), inputs[k + 1])))))
        assert (sol.R_f is not None) == bool(flag[k + 1]), t[k]
    assert worst < 1e-12, worst
