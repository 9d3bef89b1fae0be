"""Model Exchange: fmpy integrates the FMU's continuous states with CVode (BDF, its stiff
solver) and must reproduce the co-simulation run of scenario 1."""

import numpy as np
import pytest

import hpfc_testlib as lib

# CS results are recorded after each step; at an input event the ME result also holds the
# value right after the event, where P_r, Q_r jump with v_r. Compare at the other points.
EVENTS = np.array(lib.STEP_TIMES)


def after_events(result):
    """Keep the last sample of every time (fmpy records event times twice)."""
    t = result["time"]
    return result[np.append(t[1:] != t[:-1], True)]


def simulate_me(fmu_path, table, controller, observer):
    import fmpy

    return fmpy.simulate_fmu(
        str(fmu_path),
        fmi_type="ModelExchange",
        solver="CVode",
        relative_tolerance=1e-6,
        start_time=0.0,
        stop_time=lib.STOP_TIME,
        output_interval=1e-4,
        start_values={"controller": controller, "observer": observer},
        input=table,
        output=["P_r", "Q_r"],
    )


@pytest.mark.parametrize("observer", [False, True], ids=["centralised", "decentralised"])
@pytest.mark.parametrize("name", ["FT-C", "ECN-C", "PI-C"])
def test_cvode_reproduces_co_simulation(fmu_path, scenario_input, sim, name, observer):
    controller = lib.CONTROLLERS[name]
    cs = sim(controller, observer, 1e-4)
    me = after_events(simulate_me(fmu_path, scenario_input, controller, observer))
    assert me["time"][-1] == pytest.approx(lib.STOP_TIME)
    off_event = ~np.isin(np.round(cs["time"], 9), EVENTS)
    for var in ("P_r", "Q_r"):
        on_cs_grid = np.interp(cs["time"], me["time"], me[var])
        err = np.abs(on_cs_grid - cs[var])[off_event]
        worst = int(np.argmax(err))
        assert err[worst] < 1e-4, f"{name} {var}: |ME - CS| = {err[worst]:.3g} at t = {cs['time'][off_event][worst]}"


def test_dft_c_is_refused_as_model_exchange(fmu_path, scenario_input):
    from fmpy.fmi1 import FMICallException

    with pytest.raises(FMICallException):
        simulate_me(fmu_path, scenario_input, lib.CONTROLLERS["DFT-C"], False)
