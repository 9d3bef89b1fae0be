//! The packaged FMUs' documentation/index.html against their modelDescription.xml: every
//! capability the page states, in its capability table or in prose, is what the XML's
//! `<CoSimulation>` and `<ModelExchange>` elements declare.

use std::collections::BTreeMap;
use std::io::Read;

/// (name, value) of each attribute, in order.
type Attributes = Vec<(String, String)>;

/// The XML element names of the interface types and the column names of the table.
const INTERFACES: [(&str, &str); 2] = [
    ("CoSimulation", "Co-Simulation"),
    ("ModelExchange", "Model Exchange"),
];

fn read(fmu: &str, name: &str) -> String {
    let file = std::fs::File::open(fmu).unwrap_or_else(|e| panic!("{fmu}: {e}"));
    let mut zip = zip::ZipArchive::new(file).unwrap();
    let mut text = String::new();
    zip.by_name(name)
        .unwrap_or_else(|e| panic!("{name} in {fmu}: {e}"))
        .read_to_string(&mut text)
        .unwrap();
    text
}

fn unescape(s: &str) -> String {
    s.replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&quot;", "\"")
        .replace("&amp;", "&")
}

/// The attributes of the first `<element ...>` of `xml`, if it has one.
fn element(xml: &str, element: &str) -> Option<Attributes> {
    let start = xml.find(&format!("<{element} "))? + element.len() + 2;
    let tag = &xml[start..start + xml[start..].find('>')?];
    let mut attributes = Vec::new();
    let mut rest = tag;
    while let Some(eq) = rest.find("=\"") {
        let name = rest[..eq].trim().to_string();
        let after = &rest[eq + 2..];
        let end = after.find('"').expect("a closed attribute value");
        attributes.push((name, unescape(&after[..end])));
        rest = &after[end + 1..];
    }
    Some(attributes)
}

/// The text of each `<tag>` cell of an HTML fragment, tags inside it removed.
fn cells(row: &str, tag: &str) -> Vec<String> {
    row.split(&format!("<{tag}>"))
        .skip(1)
        .map(|c| unescape(&strip_tags(&c[..c.find(&format!("</{tag}>")).unwrap()])))
        .collect()
}

fn strip_tags(html: &str) -> String {
    let mut text = String::new();
    let mut in_tag = false;
    for ch in html.chars() {
        match ch {
            '<' => in_tag = true,
            '>' => {
                in_tag = false;
                text.push(' ');
            }
            _ if !in_tag => text.push(ch),
            _ => {}
        }
    }
    text
}

/// How prose names a capability, for finding sentences that deny a declared one.
const NAMED_AS: [(&str, &str, &[&str]); 8] = [
    ("ModelExchange", "modelIdentifier", &["model exchange"]),
    ("CoSimulation", "modelIdentifier", &["co-simulation"]),
    (
        "",
        "providesDirectionalDerivative",
        &["directional derivative"],
    ),
    (
        "",
        "canInterpolateInputs",
        &["input interpolation", "interpolat"],
    ),
    ("", "maxOutputDerivativeOrder", &["output derivative"]),
    (
        "",
        "canGetAndSetFMUstate",
        &["fmu state", "fmi2getfmustate"],
    ),
    ("", "canSerializeFMUstate", &["serialis", "serializ"]),
    (
        "",
        "canHandleVariableCommunicationStepSize",
        &["variable communication step", "variable step"],
    ),
];

/// Words that say something is missing.
const DENIALS: [&str; 6] = [
    "not provided",
    "not supported",
    "not declared",
    "unsupported",
    "is not available",
    "return fmi2error",
];

/// Whether `interface` (an XML element's attributes) declares `attribute` as a capability
/// it has: present for modelIdentifier, "true" or a positive number otherwise.
fn has(interface: &Option<Attributes>, attribute: &str) -> bool {
    let Some(attributes) = interface else {
        return false;
    };
    attributes.iter().any(|(name, value)| {
        name == attribute
            && (attribute == "modelIdentifier"
                || value == "true"
                || value.parse::<u32>().is_ok_and(|n| n > 0))
    })
}

/// Every disagreement between index.html and modelDescription.xml.
fn disagreements(xml: &str, html: &str) -> Vec<String> {
    let mut problems = Vec::new();
    let declared: BTreeMap<&str, Option<Attributes>> = INTERFACES
        .iter()
        .map(|&(tag, _)| (tag, element(xml, tag)))
        .collect();
    assert!(
        declared["CoSimulation"].is_some(),
        "no <CoSimulation> in the XML"
    );

    // The table: a column per interface type, a row per attribute.
    let marker = r#"<table id="capabilities">"#;
    if html.matches(marker).count() != 1 {
        return vec![format!(
            "{} capability tables",
            html.matches(marker).count()
        )];
    }
    let start = html.find(marker).unwrap();
    let end = start + html[start..].find("</table>").unwrap();
    let table = &html[start..end];
    let rows: Vec<&str> = table.split("<tr>").skip(1).collect();
    let header = cells(rows[0], "th");
    let mut tabulated: Vec<String> = Vec::new();
    for row in &rows[1..] {
        let cells = cells(row, "td");
        let attribute = cells[0].trim().to_string();
        for &(tag, column) in &INTERFACES {
            let Some(k) = header.iter().position(|h| h == column) else {
                problems.push(format!("no column {column}"));
                continue;
            };
            let claimed = cells[k].as_str();
            let truth = match &declared[tag] {
                None => "not provided".to_string(),
                Some(attributes) => attributes
                    .iter()
                    .find(|a| a.0 == attribute)
                    .map_or("—".to_string(), |a| a.1.clone()),
            };
            if claimed != truth {
                problems.push(format!(
                    "{attribute} of {column}: the page says {claimed:?}, the XML {truth:?}"
                ));
            }
        }
        tabulated.push(attribute);
    }
    for (tag, attributes) in &declared {
        for (name, _) in attributes.iter().flatten() {
            if !tabulated.contains(name) {
                problems.push(format!("{tag}'s {name} is not in the table"));
            }
        }
    }

    // The prose: no sentence outside the table denies a capability the XML declares for
    // every interface type the sentence names (for any, if it names none).
    let prose = strip_tags(&format!("{}{}", &html[..start], &html[end..])).to_lowercase();
    let sentences = prose.split(['.', ';', '\n']).map(str::trim);
    for sentence in sentences.filter(|s| DENIALS.iter().any(|d| s.contains(d))) {
        let named: Vec<&str> = INTERFACES
            .iter()
            .filter(|(_, column)| sentence.contains(&column.to_lowercase()))
            .map(|(tag, _)| *tag)
            .collect();
        for &(only, attribute, words) in &NAMED_AS {
            if !words.iter().any(|w| sentence.contains(w)) {
                continue;
            }
            let denied_wrongly = match (only, named.is_empty()) {
                ("", true) => declared.values().any(|i| has(i, attribute)),
                ("", false) => named.iter().all(|t| has(&declared[t], attribute)),
                (tag, _) => has(&declared[tag], attribute),
            };
            if denied_wrongly {
                problems.push(format!(
                    "the page denies {attribute} ({words:?}), which the XML declares: {sentence:?}"
                ));
            }
        }
    }
    problems
}

fn check(fmu: &str) {
    let (xml, html) = (
        read(fmu, "modelDescription.xml"),
        read(fmu, "documentation/index.html"),
    );
    let problems = disagreements(&xml, &html);
    assert!(problems.is_empty(), "{fmu}:\n{}", problems.join("\n"));
}

#[test]
fn hpfc_documentation_states_the_capabilities_of_its_model_description() {
    check(hpfc_fmu::FMU_PATH);
}

#[test]
fn twobus_documentation_states_the_capabilities_of_its_model_description() {
    check(hpfc_fmu::TWOBUS_FMU_PATH);
}

/// The check finds a page that went stale: a flag flipped in the XML, an attribute the
/// table lacks, and prose that still denies what the XML now declares.
#[test]
fn the_check_finds_stale_documentation() {
    let fmu = hpfc_fmu::FMU_PATH;
    let (xml, html) = (
        read(fmu, "modelDescription.xml"),
        read(fmu, "documentation/index.html"),
    );
    let cs = element(&xml, "CoSimulation").unwrap();
    let (name, value) = cs.iter().find(|a| a.1 == "true" || a.1 == "false").unwrap();
    let flipped = if value == "true" { "false" } else { "true" };
    let stale_xml = xml.replacen(
        &format!(r#"{name}="{value}""#),
        &format!(r#"{name}="{flipped}""#),
        1,
    );
    let problems = disagreements(&stale_xml, &html);
    assert!(
        problems.iter().any(|p| p.contains(name.as_str())),
        "{problems:?}"
    );

    let with_new_attribute = xml.replacen(
        "<CoSimulation ",
        r#"<CoSimulation providesAdjointDerivatives="true" "#,
        1,
    );
    let problems = disagreements(&with_new_attribute, &html);
    assert!(
        problems
            .iter()
            .any(|p| p.contains("providesAdjointDerivatives")),
        "{problems:?}"
    );

    // hpfc declares Model Exchange and FMU states; a page saying otherwise is stale.
    assert!(element(&xml, "ModelExchange").is_some());
    let stale_prose = html.replacen(
        "<h2>",
        "<p>Model Exchange is not provided. Saving the FMU state is not supported.</p><h2>",
        1,
    );
    let problems = disagreements(&xml, &stale_prose);
    for denied in ["modelIdentifier", "canGetAndSetFMUstate"] {
        assert!(
            problems.iter().any(|p| p.contains(denied)),
            "{denied}: {problems:?}"
        );
    }
}
