//! The generators against a small model written for them: two states, an input, two
//! outputs, a parameter of each type, and a description that needs escaping.

use crate::table::{
    Access, Causality, Feedthrough, FmuModel, ModelDocs, Setter, UnitDefinition, Variability,
    Variable,
};
use crate::{docs, guid, structure, xml};
use serde::{Deserialize, Serialize};

/// der(a) = u - k m a, der(b) = a; outputs y = b and z = a + u (u only if `on`).
#[derive(Clone, Default, Serialize, Deserialize)]
struct Tank {
    k: f64,
    mode: i32,
    on: bool,
    u: f64,
    x: [f64; 2],
    t: f64,
    y: f64,
    z: f64,
}

fn real(
    name: &'static str,
    causality: Causality,
    variability: Variability,
    unit: &'static str,
    description: &'static str,
    get: fn(&Tank) -> f64,
    set: Option<Setter<Tank, f64>>,
) -> Variable<Tank> {
    Variable {
        name,
        causality,
        variability,
        description,
        access: Access::Real {
            unit,
            display_unit: (unit == "rad").then_some("deg"),
            get,
            set,
        },
        feedthrough: Feedthrough::None,
        derivative_of: None,
    }
}

static VARIABLES: std::sync::LazyLock<Vec<Variable<Tank>>> = std::sync::LazyLock::new(|| {
    use Causality::*;
    use Variability::*;
    vec![
        real(
            "k",
            Parameter,
            Fixed,
            "1/s",
            "rate",
            |m| m.k,
            Some(|m, v| {
                m.k = v;
                Ok(())
            }),
        ),
        Variable {
            name: "mode",
            causality: Parameter,
            variability: Fixed,
            description: "multiplies k",
            access: Access::Integer {
                get: |m| m.mode,
                set: Some(|m, v| {
                    m.mode = v;
                    Ok(())
                }),
                min: 1,
                max: 3,
            },
            feedthrough: Feedthrough::None,
            derivative_of: None,
        },
        Variable {
            name: "on",
            causality: Parameter,
            variability: Fixed,
            description: "z sees u",
            access: Access::Boolean {
                get: |m| m.on,
                set: Some(|m, v| {
                    m.on = v;
                    Ok(())
                }),
            },
            feedthrough: Feedthrough::None,
            derivative_of: None,
        },
        real(
            "u",
            Input,
            Continuous,
            "pu",
            "inflow <a & \"b\">\tc\nd, it's",
            |m| m.u,
            Some(|m, v| {
                m.u = v;
                Ok(())
            }),
        ),
        real("y", Output, Continuous, "pu", "b", |m| m.y, None),
        Variable {
            feedthrough: Feedthrough::Inputs(&["u"]),
            ..real("z", Output, Continuous, "rad", "a + u", |m| m.z, None)
        },
        real("a", Local, Continuous, "pu", "state a", |m| m.x[0], None),
        Variable {
            derivative_of: Some("a"),
            ..real(
                "der(a)",
                Local,
                Continuous,
                "pu/s",
                "rate of a",
                |m| m.u - m.k * m.mode as f64 * m.x[0],
                None,
            )
        },
        real("b", Local, Continuous, "pu", "state b", |m| m.x[1], None),
        Variable {
            derivative_of: Some("b"),
            ..real(
                "der(b)",
                Local,
                Continuous,
                "pu/s",
                "rate of b",
                |m| m.x[0],
                None,
            )
        },
    ]
});

impl FmuModel for Tank {
    type Error = String;
    const MODEL_NAME: &'static str = "tank";
    const MODEL_IDENTIFIER: &'static str = "tank";
    const DESCRIPTION: &'static str = "a test model";
    const VERSION: &'static str = "1";
    const DEFAULT_EXPERIMENT: (f64, f64, f64) = (0.0, 1.0, 0.5);
    const DOCS: ModelDocs = ModelDocs {
        title: "test",
        body: "",
        capability_notes: "",
    };
    const GENERATION_TOOL: &'static str = "the tank test";
    const UNITS: &'static [UnitDefinition] = &[
        UnitDefinition::RADIAN,
        UnitDefinition::plain("pu"),
        UnitDefinition::plain("unused"),
        UnitDefinition::per_second("1/s"),
        UnitDefinition::per_second("pu/s"),
    ];
    const CONTINUOUS_STATES: usize = 2;

    fn with_start_values() -> Self {
        Tank {
            k: 2.0,
            mode: 1,
            on: true,
            ..Tank::default()
        }
    }
    fn variables() -> &'static [Variable<Self>] {
        &VARIABLES
    }
    fn domain(name: &str) -> Option<(f64, f64)> {
        match name {
            "k" => Some((0.0, 10.0)),
            "u" => Some((-1.0, 1.0)),
            _ => None,
        }
    }
    fn initialize(&mut self, t_start: f64) -> Result<(), String> {
        self.t = t_start;
        self.x = [0.5, 0.25];
        self.refresh_outputs()
    }
    fn advance_to(&mut self, t_end: f64) -> Result<(), String> {
        self.t = t_end;
        Ok(())
    }
    fn time(&self) -> f64 {
        self.t
    }
    fn refresh_outputs(&mut self) -> Result<(), String> {
        self.y = self.x[1];
        self.z = self.x[0] + if self.on { self.u } else { 0.0 };
        Ok(())
    }
    fn set_time(&mut self, t: f64) {
        self.t = t;
    }
    fn continuous_states(&mut self, x: &mut [f64]) -> Result<(), String> {
        x.copy_from_slice(&self.x);
        Ok(())
    }
    fn set_continuous_states(&mut self, x: &[f64]) -> Result<(), String> {
        self.x.copy_from_slice(x);
        Ok(())
    }
    fn derivatives(&mut self, dx: &mut [f64]) -> Result<(), String> {
        self.refresh_outputs()?;
        dx[0] = self.u - self.k * self.mode as f64 * self.x[0];
        dx[1] = self.x[0];
        Ok(())
    }
    fn nominals(x: &mut [f64]) {
        x.fill(1.0);
    }
}

fn names(indices: &[usize]) -> Vec<&'static str> {
    indices.iter().map(|&k| Tank::variables()[k].name).collect()
}

#[test]
fn the_probe_finds_the_dependencies_of_the_equations() {
    let deps = structure::dependencies::<Tank>();
    assert_eq!(names(&deps.derivatives[0]), ["u", "a"]);
    assert_eq!(names(&deps.derivatives[1]), ["a"]);
    assert_eq!(names(&deps.outputs[0]), ["b"]);
    assert_eq!(names(&deps.outputs[1]), ["u", "a"]);
}

#[test]
fn the_probe_visits_every_combination_of_the_discrete_parameters_once() {
    let mut configs = structure::configurations::<Tank>();
    assert_eq!(configs.len(), 3 * 2);
    configs.sort();
    configs.dedup();
    assert_eq!(configs.len(), 6);
    for c in &configs {
        assert_eq!(
            names(&c.iter().map(|p| p.0).collect::<Vec<_>>()),
            ["mode", "on"]
        );
    }
}

#[test]
fn type_names_are_fmi_s() {
    let v = Tank::variables();
    assert_eq!(
        [v[0].type_name(), v[1].type_name(), v[2].type_name()],
        ["Real", "Integer", "Boolean"]
    );
}

#[test]
fn the_guid_is_stable_and_has_the_form_of_one() {
    let g = guid::<Tank>();
    assert_eq!(g, guid::<Tank>());
    assert_eq!((g.len(), &g[..1], &g[37..], &g[9..10]), (38, "{", "}", "-"));
}

/// The whole document, written out by hand: the units the table uses in the model's
/// order (not `unused`), the generation tool from the model, the markup of a description
/// as entities, and the structure the probe finds.
#[test]
fn the_xml_is_the_table_with_the_model_s_units_and_tool_and_escaped_text() {
    let xml = xml::model_description_xml::<Tank>();
    let guid = guid::<Tank>();
    let expected = format!(
        r#"<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="tank" guid="{guid}" description="a test model" version="1" generationTool="the tank test" variableNamingConvention="structured" numberOfEventIndicators="0">
  <ModelExchange modelIdentifier="tank" needsExecutionTool="false" completedIntegratorStepNotNeeded="true" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>
  <CoSimulation modelIdentifier="tank" needsExecutionTool="false" canHandleVariableCommunicationStepSize="true" canInterpolateInputs="false" maxOutputDerivativeOrder="0" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="true" canSerializeFMUstate="true" providesDirectionalDerivative="false"/>
  <UnitDefinitions>
    <Unit name="rad">
      <BaseUnit rad="1"/>
      <DisplayUnit name="deg" factor="57.29577951308232"/>
    </Unit>
    <Unit name="pu"/>
    <Unit name="1/s">
      <BaseUnit s="-1"/>
    </Unit>
    <Unit name="pu/s">
      <BaseUnit s="-1"/>
    </Unit>
  </UnitDefinitions>
  <LogCategories>
{categories}
  </LogCategories>
  <DefaultExperiment startTime="0.0" stopTime="1.0" stepSize="0.5"/>
  <ModelVariables>
    <ScalarVariable name="k" valueReference="0" description="rate" causality="parameter" variability="fixed">
      <Real unit="1/s" min="0.0" max="10.0" start="2.0"/>
    </ScalarVariable>
    <ScalarVariable name="mode" valueReference="1" description="multiplies k" causality="parameter" variability="fixed">
      <Integer min="1" max="3" start="1"/>
    </ScalarVariable>
    <ScalarVariable name="on" valueReference="2" description="z sees u" causality="parameter" variability="fixed">
      <Boolean start="true"/>
    </ScalarVariable>
    <ScalarVariable name="u" valueReference="3" description="inflow &lt;a &amp; &quot;b&quot;&gt;&#9;c&#10;d, it's" causality="input" variability="continuous">
      <Real unit="pu" min="-1.0" max="1.0" start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="y" valueReference="4" description="b" causality="output" variability="continuous">
      <Real unit="pu"/>
    </ScalarVariable>
    <ScalarVariable name="z" valueReference="5" description="a + u" causality="output" variability="continuous">
      <Real unit="rad" displayUnit="deg"/>
    </ScalarVariable>
    <ScalarVariable name="a" valueReference="6" description="state a" causality="local" variability="continuous">
      <Real unit="pu"/>
    </ScalarVariable>
    <ScalarVariable name="der(a)" valueReference="7" description="rate of a" causality="local" variability="continuous">
      <Real unit="pu/s" derivative="7"/>
    </ScalarVariable>
    <ScalarVariable name="b" valueReference="8" description="state b" causality="local" variability="continuous">
      <Real unit="pu"/>
    </ScalarVariable>
    <ScalarVariable name="der(b)" valueReference="9" description="rate of b" causality="local" variability="continuous">
      <Real unit="pu/s" derivative="9"/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs>
      <Unknown index="5" dependencies="9"/>
      <Unknown index="6" dependencies="4 7"/>
    </Outputs>
    <Derivatives>
      <Unknown index="8" dependencies="4 7"/>
      <Unknown index="10" dependencies="7"/>
    </Derivatives>
    <InitialUnknowns>
      <Unknown index="5"/>
      <Unknown index="6"/>
      <Unknown index="7"/>
      <Unknown index="8"/>
      <Unknown index="9"/>
      <Unknown index="10"/>
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
"#,
        categories = [
            r#"    <Category name="logStatusWarning" description="calls that return fmi2Warning, and fixed parameters set after initialisation to the value they hold (fmi2OK)"/>"#,
            r#"    <Category name="logStatusDiscard" description="rejected values and steps (fmi2Discard)"/>"#,
            r#"    <Category name="logStatusError" description="errors: illegal calls, bad arguments, numerical failure (fmi2Error)"/>"#,
            r#"    <Category name="logStatusFatal" description="internal failures (fmi2Fatal)"/>"#,
            r#"    <Category name="logCalls" description="every FMI call with its arguments (debug logging)"/>"#,
        ]
        .join("\n"),
    );
    for (k, (got, want)) in xml.lines().zip(expected.lines()).enumerate() {
        assert_eq!(got, want, "line {}", k + 1);
    }
    assert_eq!(xml, expected);
}

#[test]
#[should_panic(expected = "holds the control character U+0007")]
fn a_control_character_xml_cannot_hold_stops_the_generation() {
    let mut out = String::new();
    xml::escape_attribute("bell \u{7}", &mut out);
}

#[test]
#[should_panic(expected = "none of FMI's base units")]
fn a_base_unit_fmi_does_not_know_stops_the_generation() {
    xml::unit_element(&UnitDefinition {
        name: "furlong",
        base: &[("furlong", 1)],
        display: &[],
    });
}

/// Every attribute the XML's interface elements have is explained (the docs refuse one
/// without a meaning: a new one fails here, not in the packaging) and tabulated with its
/// value.
#[test]
fn every_capability_attribute_is_explained_and_tabulated() {
    let html = docs::documentation_html::<Tank>();
    let interfaces = xml::interfaces::<Tank>();
    let [(_, cs), (_, me)] = interfaces.attributes();
    for (name, value) in cs.unwrap() {
        let row = format!("<tr><td><code>{name}</code></td><td>{value}</td>");
        assert!(html.contains(&row), "{row}");
    }
    let row = "<tr><td><code>completedIntegratorStepNotNeeded</code></td><td>—</td><td>true</td>";
    assert!(me.is_some() && html.contains(row), "{row}");
}
