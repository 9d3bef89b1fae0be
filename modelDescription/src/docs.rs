//! documentation/index.html of the FMU, generated from the same table as the XML.

use crate::table::FmuModel;

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The FMU's HTML documentation: the heading and description, the model's own prose
/// ([`crate::ModelDocs`]), every variable of the table, and what the FMU does not provide.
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
<h1>{name}: {title}</h1>
<p>{desc}</p>
{body}<h2>Variables</h2>
<p>Value reference = position in this table. Angles in rad (display unit deg), everything else in pu or s.</p>
<table><tr><th>name</th><th>vr</th><th>type</th><th>causality</th><th>variability</th><th>unit</th><th>start</th><th>description</th></tr>
{rows}</table>
{tail}</body></html>
"#,
        name = escape(M::MODEL_NAME),
        desc = escape(M::DESCRIPTION),
        title = M::DOCS.title,
        body = M::DOCS.body,
        tail = M::DOCS.tail,
    )
}
