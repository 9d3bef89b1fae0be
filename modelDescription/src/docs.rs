//! documentation/index.html of the FMU, generated from the same table as the XML.

use crate::table::FmuModel;

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The FMU's HTML documentation: the model, every variable, the scenarios, and how to
/// couple it to a grid master.
pub fn documentation_html<M: FmuModel>() -> String {
    let start = M::with_start_values();
    let mut rows = String::new();
    for (vr, v) in M::variables().iter().enumerate() {
        let (ty, unit) = (v.type_name(), v.unit());
        let value = v.start_text(&start).unwrap_or_default();
        rows.push_str(&format!(
            "<tr><td><code>{}</code></td><td>{vr}</td><td>{ty}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n",
            escape(v.name),
            v.causality.as_str(),
            v.variability.as_str(),
            escape(unit),
            value,
            escape(v.description)
        ));
    }
    format!(
        r#"<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{name} FMU</title>
<style>body{{font-family:sans-serif;max-width:72em;margin:2em auto;line-height:1.4}}table{{border-collapse:collapse}}td,th{{border:1px solid #ccc;padding:2px 6px;font-size:90%}}code{{font-size:95%}}</style>
</head><body>
<h1>{name}: hybrid power flow controller (FMI 2.0 co-simulation)</h1>
<p>{desc}</p>
<h2>The model</h2>
<p>An average model of the HPFC of Shotorbani et al. (JOAPE 5(2), 2017): two shunt voltage-source
converters (VSC1 at the sending bus s, VSC2 at node 2) sharing a DC link, and a series capacitor
between bus s and node 2, in front of a transmission line (R, L) from node 2 to the receiving bus r.
Nine plant states in a synchronous dq frame (amplitude-invariant Park transform, per unit on 100 MVA):
line current i, VSC currents i_sh1 and i_sh2, capacitor voltage v_c and the DC-link voltage v_dc.
The power references P*, Q* at bus r are turned into a line-current reference (paper Eq. 6); VSC2 supplies
it through the capacitor, VSC1 holds the DC link with a PI and returns the power VSC2 draws.
Four current controllers can be chosen: FT-C (finite-time), ECN-C (exponentially convergent), DFT-C
(finite-time with a plain sign, chattering) and PI-C. In decentralised mode (<code>observer = true</code>)
an adaptive observer estimates v_r from local measurements; in centralised mode v_r is measured,
optionally with a communication delay.</p>
<p>The plant uses its own parameter set (<code>plant.*</code>, by default 10 % above nominal) while the
controllers and the observer use <code>nominal.*</code>: the paper's robustness study.</p>
<h2>Solver</h2>
<p>An error-controlled Dormand-Prince 5(4) method (<code>solver_tolerance</code>, default 1e-7) with
steps <code>solver_step</code> 2^k (default 5 us; k = -4 ... 6, so 0.31 us to 320 us), ending at every
communication point and at the bounds of the metrics window. The observer is advanced exactly (matrix
exponentials of the ladder's step lengths) once its gain matrices settle, and the error control also
weighs how far the references' extrapolated v_r^u is from the observer's. Results depend on the
master's step size only at the level of the tolerance. DFT-C (a sign sampled every
<code>solver_step</code>), a communication delay, and <code>solver_tolerance = 0</code> use classical
RK4 on the fixed grid <code>solver_step</code>, whose results do not depend at all on communication points
on that grid. Inputs are held constant over a communication step. A state that diverges or a DC-link
voltage that collapses ends the step with fmi2Error and a log message naming the cause.</p>
<h2>Scenarios</h2>
<p><b>Scenario 1</b> (paper 4.1, the default experiment, 0 to 0.7 s, step 1e-4 s): |v_s| = |v_r| = 1,
P* = 0.8, 1.2 from 0.1 s, 1.0 from 0.3 s; Q* = -0.5, -0.8 from 0.1 s, 0 from 0.3 s;
<code>Vr_angle</code> = +5 deg, -5 deg from 0.5 s. The input table ships as
<code>resources/scenario1_input.csv</code> (fmpy input format). The performance measures MISE, MIAE and
MITAE cover 0.3 to 0.7 s.</p>
<p><b>Scenario 2</b> (paper 4.2): a fault on a parallel line appears as a sag of <code>Vs_mag</code> and
<code>Vr_mag</code> for five cycles from 0.2 s, driven by the master.</p>
<h2>Coupling to a grid master</h2>
<p>Each macro step: set <code>Vs_mag</code>, <code>Vs_angle</code>, <code>Vr_mag</code>, <code>Vr_angle</code>
from the last load-flow solution (angles relative to the dq frame's reference, bus s), call fmi2DoStep,
then inject <code>P_s</code>, <code>Q_s</code> as a load at bus s and <code>P_r</code>, <code>Q_r</code> as a
generation at bus r, and solve the load flow again. The HPFC replaces the branch between the two buses.</p>
<h2>Variables</h2>
<p>Value reference = position in this table. Angles in rad (display unit deg), everything else in pu or s.</p>
<table><tr><th>name</th><th>vr</th><th>type</th><th>causality</th><th>variability</th><th>unit</th><th>start</th><th>description</th></tr>
{rows}</table>
<h2>Not provided</h2>
<p>Model Exchange, directional derivatives, input interpolation and output derivatives: these calls
return fmi2Error with a log message.</p>
</body></html>
"#,
        name = escape(M::MODEL_NAME),
        desc = escape(M::DESCRIPTION),
    )
}
