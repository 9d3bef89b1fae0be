"""Build hook: copy the built hpfc.fmu into the package (hpfc_grid/data/hpfc.fmu).

The FMU is taken from $HPFC_FMU if set, else from <repo>/target/fmu/hpfc.fmu, which
`cargo build --release` in the repository root leaves there. Without it the build stops
with a message saying so: a package without its FMU would only fail later, at run time.
"""

import os
import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]


class BuildPyWithFmu(build_py):
    def run(self):
        source = Path(os.environ.get("HPFC_FMU") or REPO / "target" / "fmu" / "hpfc.fmu")
        if not source.is_file():
            raise SystemExit(
                f"hpfc-grid: the FMU {source} does not exist. Build it first in the "
                f"repository root with `cargo build --release` (or point HPFC_FMU at an "
                f"hpfc.fmu), then install this package again.")
        data = HERE / "src" / "hpfc_grid" / "data"
        data.mkdir(exist_ok=True)
        shutil.copyfile(source, data / "hpfc.fmu")
        super().run()


setup(cmdclass={"build_py": BuildPyWithFmu})
