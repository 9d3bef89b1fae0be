"""The quick start's pinned packages are the test suite's: scripts/scenario1 installs
requirements-quickstart.txt only, scripts/test all of requirements.txt into the same venv,
so a pin that differed would make the two commands fight over a version."""

import re

import hpfc_testlib as lib


def _pins(path):
    pins = {}
    for line in path.read_text().splitlines():
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        m = re.fullmatch(r"([A-Za-z0-9_.\-]+)==([^\s;]+)", line)
        assert m, f"{path.name}: not an exact pin: {line!r}"
        pins[m.group(1).lower().replace("_", "-")] = m.group(2)
    return pins


def test_the_quick_start_pins_are_the_suites():
    quick = _pins(lib.REPO / "requirements-quickstart.txt")
    full = _pins(lib.REPO / "requirements.txt")
    assert {"fmpy", "numpy", "matplotlib"} <= quick.keys()
    differ = {k: (v, full.get(k)) for k, v in quick.items() if full.get(k) != v}
    assert differ == {}, f"quick start pin -> requirements.txt pin: {differ}"
    assert len(quick) < len(full) / 3, "the quick start should install a small part"
