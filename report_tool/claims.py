"""The claims of the paper's abstract and section 4 that the report gives a verdict on.

Each verdict line in index.md reads
    - **ID** text: **verdict** (the numbers that decide)
with verdict one of VERDICTS. tests/python/test_report.py checks one line per ID.
"""

VERDICTS = ("reproduced", "partly reproduced", "not reproduced", "not available")

CLAIMS = [
    # abstract
    ("A1", "abstract", "The controllers track the desired power references (FT-C, scenario 1)"),
    ("A2", "abstract", "Parameter variations of line and converters (+-10 %) are properly "
                       "compensated (Monte Carlo, FT-C)"),
    ("A3", "abstract", "Disturbances are rejected: the load-angle step of scenario 1 at 0.5 s"),
    ("A4", "abstract", "The adaptive observer estimates the remote receiving-end voltage v_r"),
    ("A5", "abstract", "The decentralised scheme (observer, no communication) tracks like the "
                       "centralised one"),
    ("A6", "abstract", "Lyapunov stability: V of Eq. 15 decreases to zero"),
    ("A7", "abstract", "FT-C shortens the settling time of the states (line-current error) "
                       "compared with ECN-C and PI-C"),
    # section 4.1
    ("S1", "4.1, Fig. 3", "Settling time and overshoot of P_r, Q_r are improved by FT-C against "
                          "ECN-C and PI-C"),
    ("S2", "4.1, Fig. 3", "FT-C diminishes the interaction between active and reactive power"),
    ("S3", "4.1, Figs. 4-5", "Converter currents and voltages stay bounded in a practical range"),
    ("S4", "4.1", "VSC1 regulates the DC-link voltage"),
    ("S5", "4.1, Table 4", "FT-C has the lowest MISE of P and Q"),
    ("S6", "4.1, Table 4", "FT-C has the lowest MIAE of P and Q"),
    ("S7", "4.1, Table 4", "FT-C has the lowest MITAE of P and Q"),
    ("S8", "4.1, Table 4", "PI-C's MISE is about ten times FT-C's (paper: 16x for P, 11x for Q)"),
    ("S9", "4.1, Table 4", "Table 4's magnitudes (FT-C MISE_P 2.06e-4, MISE_Q 6.87e-4)"),
    ("S10", "4.1, Table 5", "The control efforts of FT-C, ECN-C and PI-C are similar"),
    ("S11", "4.1, Table 5", "Table 5's magnitudes (VSC2 d 1.02, q 0.20; VSC1 d 0.99, q 0.07)"),
    ("S12", "4.1, Fig. 6", "DFT-C chatters; the continuous FT-C (tanh) removes the chattering"),
    ("S13", "4.1, Table 6", "Tracking is less accurate with chattering: DFT-C's MISE exceeds FT-C's"),
    ("S14", "4.1, Fig. 7", "The observer estimates v_r precisely and fast"),
    ("S15", "4.1", "The steady-state 1-norms of the observer matrices S_x and S_th are 0.001"),
    ("M1", "4.1 (+-10 %)", "FT-C stays the best of FT-C, ECN-C, PI-C for plants within +-10 %"),
    # section 4.2
    ("F1", "4.2", "P and Q are restored to their pre-fault values immediately after the fault"),
    ("F2", "4.2, Fig. 9", "VSC1 regulates the DC-link voltage through the voltage sag"),
    ("F3", "4.2, Fig. 11", "The VSC2 current magnitude increases during the fault"),
    ("F4", "4.2, Fig. 11", "The VSC2 current returns to its steady state immediately after "
                           "clearance"),
    ("F5", "4.2, Fig. 11", "The 3-level VSC2 injects a sinusoidal current (THD of the VSC2 and line "
                           "currents against IEEE 519's 5 %)"),
    ("C1", "4.2, three-level VSCs", "The current laws work with the three-level converters at "
                                    "the specified 2 kHz carrier (carrier sweep, constant inputs)"),
    # section 4.3
    ("G1", "4.3, Fig. 12a", "A larger beta shortens the settling time"),
    ("G2", "4.3, Fig. 12b", "A smaller alpha shortens the settling time"),
    ("G3", "4.3, Eq. 25", "The settling time is known in advance: the FMU settles within the "
                          "finite-time bound"),
    ("G4", "4.3, Fig. 13", "The phase margin decreases as the control gain increases (with delay)"),
    ("G5", "4.3, Fig. 13", "With a 100 ms delay and gain 100 the system is unstable "
                           "(negative gain margin)"),
    # section 4.4
    ("H1", "4.4, Fig. 15", "In the IEEE 30-bus grid the HPFC holds P_r = 1.722 pu, "
                           "Q_r = -0.326 pu while the wind varies"),
]

CLAIM_IDS = [c[0] for c in CLAIMS]


def line(cid, verdict, detail):
    assert verdict in VERDICTS, verdict
    text = dict((c[0], c[2]) for c in CLAIMS)[cid]
    return f"- **{cid}** {text}: **{verdict}** ({detail})"
