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


def test_fmpy_reads_exact_directional_derivatives(fmu_path, tmp_path):
    """Both interfaces declare directional derivatives; through fmpy's
    getDirectionalDerivative, d der(i_sh2d) / d (i_sh2d, v_cq) and d P_r / d Vr_angle agree
    with central differences through setContinuousStates / getDerivatives and setReal."""
    import ctypes

    import fmpy
    from fmpy.fmi2 import FMU2Model

    md = fmpy.read_model_description(str(fmu_path))
    assert md.modelExchange.providesDirectionalDerivative
    assert md.coSimulation.providesDirectionalDerivative
    vr = {v.name: v.valueReference for v in md.modelVariables}
    states = [u.variable.derivative.name for u in md.derivatives]
    unzipped = fmpy.extract(str(fmu_path), unzipdir=str(tmp_path / "fmu"))
    fmu = FMU2Model(guid=md.guid, unzipDirectory=unzipped,
                    modelIdentifier=md.modelExchange.modelIdentifier, instanceName="jacobian")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    fmu.enterContinuousTimeMode()
    fmu.setReal([vr["P_ref"], vr["Q_ref"]], [1.2, -0.8])
    n = len(states)
    buffer = (ctypes.c_double * n)()

    def set_states(y):
        fmu.setContinuousStates((ctypes.c_double * n)(*y), n)

    fmu.getContinuousStates(buffer, n)
    x = np.array(buffer)
    # Off the operating point, where the current errors are well away from FT-C's kink.
    x[:8] += 1e-2 * np.array([1.0, -0.5, 0.3, 0.8, -0.7, 0.2, 0.4, -0.6])
    set_states(x)
    k_sh2d = states.index("state.i_sh2d")
    der_sh2d = md.derivatives[k_sh2d].variable.valueReference
    for name in ("state.i_sh2d", "state.v_cq"):
        k = states.index(name)
        (exact,) = fmu.getDirectionalDerivative([der_sh2d], [vr[name]], [1.0])
        h = 1e-6
        rates = []
        for d in (h, -h):
            y = x.copy()
            y[k] += d
            set_states(y)
            fmu.getDerivatives(buffer, n)
            rates.append(buffer[k_sh2d])
        set_states(x)
        fd = (rates[0] - rates[1]) / (2 * h)
        assert exact == pytest.approx(fd, rel=1e-5), name
    (exact,) = fmu.getDirectionalDerivative([vr["P_r"]], [vr["Vr_angle"]], [1.0])
    angle = fmu.getReal([vr["Vr_angle"]])[0]
    p = []
    for d in (1e-6, -1e-6):
        fmu.setReal([vr["Vr_angle"]], [angle + d])
        p.append(fmu.getReal([vr["P_r"]])[0])
    assert exact == pytest.approx((p[0] - p[1]) / 2e-6, rel=1e-6)
    fmu.terminate()
    fmu.freeInstance()
