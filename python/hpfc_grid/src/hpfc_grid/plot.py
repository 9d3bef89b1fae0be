"""Plots of a `GridCoupling.run` table: each HPFC's schedule against what it delivers, and
its DC-link voltage (matplotlib, the package's `[plot]` extra).

    from hpfc_grid.plot import plot_schedules
    fig = plot_schedules(table)                  # every HPFC of the table
    fig.savefig("hpfcs.png")
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import pandas as pd

from .errors import UnknownHpfcError
from .fmu import S_BASE_MVA


def hpfc_names(table: pd.DataFrame) -> list[str]:
    """The HPFCs of a run table (those with a `<name>.P_r` column), in column order."""
    return [c[:-len(".P_r")] for c in table.columns if c.endswith(".P_r")]


def plot_schedules(table: pd.DataFrame, names: Sequence[str] | None = None,
                   mw: bool = True, ax: Any = None) -> Any:
    """A figure of three panels sharing the time axis: P_r against P_ref, Q_r against
    Q_ref (MW and Mvar, or pu on 100 MVA with mw=False) and v_dc (pu), one colour per HPFC
    (schedule dashed). `names`: which HPFCs (default: all of the table); `ax`: three axes
    to draw on instead of a new figure. Returns the figure."""
    import matplotlib.pyplot as plt

    known = hpfc_names(table)
    names = list(names) if names is not None else known
    missing = [n for n in names if n not in known]
    if missing or not names:
        raise UnknownHpfcError(f"no HPFC {missing or ''} in the table (HPFCs: {known})")
    if ax is None:
        fig, ax = plt.subplots(3, 1, figsize=(9, 7.5), sharex=True)
    else:
        fig = ax[0].figure
    scale, unit = (S_BASE_MVA, ("MW", "Mvar")) if mw else (1.0, ("pu", "pu"))
    t = table["time"]
    for i, name in enumerate(names):
        colour = f"C{i}"
        for a, q, u in zip(ax[:2], ("P", "Q"), unit):
            a.plot(t, table[f"{name}.{q}_r"] * scale, color=colour, lw=1.5,
                   label=f"{name} {q}_r")
            a.plot(t, table[f"{name}.{q}_ref"] * scale, color=colour, lw=1, ls="--",
                   label=f"{name} {q}_ref")
            a.set_ylabel(f"{q} into bus r, {u}")
        ax[2].plot(t, table[f"{name}.v_dc"], color=colour, lw=1.5, label=f"{name} v_dc")
    ax[2].set_ylabel("v_dc, pu")
    ax[2].set_xlabel("time, s")
    for a in ax:
        a.grid(alpha=0.3)
        a.legend(fontsize="small", loc="best")
    ax[0].set_title("HPFC schedules (dashed) and deliveries")
    fig.tight_layout()
    return fig
