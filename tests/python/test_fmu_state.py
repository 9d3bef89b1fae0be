"""fmi2Get/SetFMUstate and fmi2(De)SerializeFMUstate through fmpy's low-level FMU2Slave.

FT-C scenario 1 (centralised) is run to t = 0.35 s, the state is taken, and the rest of
the run (to 0.7 s) is repeated from it: after setFMUstate in the same instance, and after
deSerializeFMUstate + setFMUstate in a new, freshly initialised instance. All three
continuations must be bit-for-bit identical. The scenario inputs are applied here by hand:
piecewise constant, the value after a step applies from the step time on.
"""

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

import hpfc_testlib as lib

H = 1e-4
N_END = int(round(lib.STOP_TIME / H))
N_SNAP = int(round(0.35 / H))
INPUTS = ("Vs_mag", "Vs_angle", "Vr_mag", "Vr_angle", "P_ref", "Q_ref", "Qsh1_ref")
RECORD = ("P_r", "Q_r")


class Driver:
    def __init__(self, fmu_path, table, tmp_dir):
        self.md = read_model_description(str(fmu_path))
        self.unzipdir = extract(str(fmu_path), unzipdir=str(tmp_dir))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.table = table
        self.in_vrs = [self.vr[n] for n in INPUTS]
        self.out_vrs = [self.vr[n] for n in RECORD]

    def inputs(self, n):
        t = n * H
        return [float(lib.held(self.table, name, t)) for name in INPUTS]

    def new_instance(self, name):
        fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.unzipdir,
                        modelIdentifier=self.md.coSimulation.modelIdentifier,
                        instanceName=name)
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.setInteger([self.vr["controller"]], [lib.CONTROLLERS["FT-C"]])
        fmu.setBoolean([self.vr["observer"]], [False])
        fmu.setReal(self.in_vrs, self.inputs(0))
        fmu.exitInitializationMode()
        return fmu

    def run(self, fmu, n0, n1):
        """Steps n0 -> n1; returns the recorded outputs after each step."""
        out = np.empty((n1 - n0, len(RECORD)))
        for k, n in enumerate(range(n0, n1)):
            fmu.setReal(self.in_vrs, self.inputs(n))
            fmu.doStep(currentCommunicationPoint=n * H, communicationStepSize=H)
            out[k] = fmu.getReal(self.out_vrs)
        return out


@pytest.fixture(scope="module")
def runs(fmu_path, scenario_input, tmp_path_factory):
    d = Driver(fmu_path, scenario_input, tmp_path_factory.mktemp("fmu_state"))
    first = d.new_instance("first")
    head = d.run(first, 0, N_SNAP)
    state = first.getFMUstate()
    tail_a = d.run(first, N_SNAP, N_END)
    first.setFMUstate(state)
    tail_b = d.run(first, N_SNAP, N_END)
    serialized = first.serializeFMUstate(state)
    first.freeFMUstate(state)
    first.terminate()
    first.freeInstance()

    second = d.new_instance("second")
    state2 = second.deSerializeFMUstate(serialized)
    second.setFMUstate(state2)
    tail_c = d.run(second, N_SNAP, N_END)
    second.freeFMUstate(state2)
    second.terminate()
    second.freeInstance()
    return dict(head=head, a=tail_a, b=tail_b, c=tail_c, serialized=serialized)


def test_manual_loop_reproduces_fmpy(runs, sim):
    """The hand-made input loop is the scenario (guards the other tests of this module)."""
    ref = sim(lib.CONTROLLERS["FT-C"], False, H)
    mine = np.vstack([runs["head"], runs["a"]])
    for j, var in enumerate(RECORD):
        assert np.max(np.abs(mine[:, j] - ref[var][1:])) < 1e-9, var


def test_set_state_repeats_bit_for_bit(runs):
    assert runs["a"].shape == runs["b"].shape == (N_END - N_SNAP, len(RECORD))
    assert np.all(np.isfinite(runs["a"]))
    assert np.array_equal(runs["a"], runs["b"]), \
        f"max difference {np.max(np.abs(runs['a'] - runs['b'])):.3e}"
    # the continuation is not trivially constant: the 0.5 s step is in it
    assert np.ptp(runs["a"][:, 0]) > 0.01


def test_serialized_state_in_new_instance_bit_for_bit(runs):
    assert isinstance(runs["serialized"], bytes) and len(runs["serialized"]) > 0
    assert np.array_equal(runs["a"], runs["c"]), \
        f"max difference {np.max(np.abs(runs['a'] - runs['c'])):.3e}"
