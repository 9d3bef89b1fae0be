"""Reproduction report of Shotorbani et al. (JOAPE 2017) with the hpfc FMU.

    scripts/report [--quick] [--out DIR] [--scheduler tcp://HOST:PORT] [--workers N]

runs every experiment through fmpy as Dask tasks and writes DIR/index.md (default
<repo>/report/) with the figures, the tables and one verdict line per claim of the
paper's abstract and section 4. See report_tool/README.md.
"""

# Files every run writes into the output directory (the test checks them).
PROMISED_FILES = (
    "index.md",
    "claims.json",
    "results.json",
    "fig3_power.png",
    "fig4_currents.png",
    "fig5_voltages.png",
    "fig6_chattering.png",
    "fig7_observer.png",
    "fig8_sag.png",
    "fig9_dc.png",
    "fig10_u2.png",
    "fig11_i_sh2.png",
    "fig_fault_power.png",
    "fig_carrier.png",
    "fig12_settling.png",
    "fig13_bode_pi.png",
    "fig13_bode_ecn.png",
    "fig13_fmu_delay.png",
    "fig_monte_carlo.png",
    "fig14_wind.png",
    "fig15_ieee30.png",
)
