"""The hpfc_grid package as a user gets it: `pip install python/hpfc_grid` into a clean
directory carries the built FMU and runs from there; without a built FMU the install
stops with a message that says what to do."""

import os
import subprocess
import sys
from pathlib import Path

import hpfc_grid

REPO = Path(__file__).resolve().parents[2]
PACKAGE = REPO / "python" / "hpfc_grid"


def pip_install(target, env=None):
    # --no-deps --no-build-isolation: the dependencies (and setuptools) are the project
    # venv's, so this needs no network; the package itself is built from source
    return subprocess.run(
        [sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--no-build-isolation",
         "--no-index", "--disable-pip-version-check", "--target", str(target), str(PACKAGE)],
        capture_output=True, text=True, timeout=300, env=env)


def test_installed_package_carries_the_built_fmu(fmu_path):
    assert hpfc_grid.fmu_path().read_bytes() == fmu_path.read_bytes(), (
        "the .venv's hpfc_grid carries another FMU than target/fmu/hpfc.fmu: "
        "run scripts/ensure-venv")


def test_pip_install_into_a_clean_directory_runs_from_there(fmu_path, tmp_path):
    site = tmp_path / "site"
    p = pip_install(site)
    assert p.returncode == 0, p.stderr
    code = (
        "import hpfc_grid, pandapower.networks as pn\n"
        "from hpfc_grid.pandapower import GridCoupling\n"
        "print(hpfc_grid.__file__)\n"
        "print(hpfc_grid.fmu_path())\n"
        "c = GridCoupling(pn.case14(), 0.01)  # the packaged FMU\n"
        "c.add_hpfc(3, 0.5, 0.0, name='h')\n"
        "t = c.run(0.05)\n"
        "print(t['h.P_r'].iloc[-1])\n")
    env = dict(os.environ, PYTHONPATH=str(site))
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       timeout=120, env=env, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    module, fmu, p_r = r.stdout.split()
    assert Path(module).is_relative_to(site) and Path(fmu).is_relative_to(site)
    assert Path(fmu).read_bytes() == fmu_path.read_bytes()
    assert abs(float(p_r) - 0.5) < 2e-3


def test_install_without_a_built_fmu_says_how_to_build_it(tmp_path):
    env = dict(os.environ, HPFC_FMU=str(tmp_path / "nowhere" / "hpfc.fmu"))
    p = pip_install(tmp_path / "site", env)
    assert p.returncode != 0
    out = p.stdout + p.stderr
    assert "does not exist" in out and "cargo build --release" in out, out
