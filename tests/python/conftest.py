"""Fixtures of the Python test suite of the hpfc FMU.

The FMU is the one `cargo build --release` (or `cargo test --workspace`) packages into
<repo>/target/fmu/hpfc.fmu. Simulations are memoised per session (`sim`), so a scenario
that several modules need runs once.
"""

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

import hpfc_testlib as lib  # noqa: E402


@pytest.fixture(scope="session")
def fmu_path():
    path = lib.FMU_PATH
    if not path.is_file():
        pytest.fail(
            f"FMU not found: {path}\n"
            "Build it first from the repository root: `cargo build --release` "
            "(or run scripts/test, which runs `cargo test --workspace`).",
            pytrace=False,
        )
    return path


@pytest.fixture(scope="session")
def scenario_csv(fmu_path, tmp_path_factory):
    """Path of the scenario-1 input table extracted from the FMU's resources/."""
    try:
        data = lib.scenario_csv_bytes(fmu_path)
    except KeyError:
        pytest.fail(f"{fmu_path} has no {lib.SCENARIO_CSV_MEMBER}", pytrace=False)
    path = tmp_path_factory.mktemp("scenario1") / "scenario1_input.csv"
    path.write_bytes(data)
    return path


@pytest.fixture(scope="session")
def scenario_input(scenario_csv):
    """The scenario-1 input table as an fmpy structured array."""
    table = lib.parse_input_table(scenario_csv.read_bytes())
    for name in ("Vs_mag", "Vs_angle", "Vr_mag", "Vr_angle", "P_ref", "Q_ref", "Qsh1_ref"):
        assert name in table.dtype.names, f"scenario table lacks column {name}"
    return table


@pytest.fixture(scope="session")
def sim(fmu_path, scenario_input):
    """sim(controller, observer, step, **start_values) -> fmpy result of scenario 1
    (memoised)."""
    cache = {}

    def run(controller, observer, step, **start_values):
        key = (int(controller), bool(observer), float(step), tuple(sorted(start_values.items())))
        if key not in cache:
            cache[key] = lib.simulate(fmu_path, scenario_input, controller, observer, step,
                                      start_values=start_values)
        return cache[key]

    return run


def pytest_configure(config):
    config.addinivalue_line(
        "markers", "converter_model_2: needs the three-level NPC model (converter_model = 2)")

