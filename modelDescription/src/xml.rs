//! modelDescription.xml, generated from the variable table with serde + quick-xml.

use crate::table::{Access, Causality, Feedthrough, FmuModel, Variability, real_text};
use quick_xml::events::Event;
use serde::Serialize;

#[derive(Serialize)]
#[serde(rename = "fmiModelDescription")]
struct ModelDescription {
    #[serde(rename = "@fmiVersion")]
    fmi_version: &'static str,
    #[serde(rename = "@modelName")]
    model_name: &'static str,
    #[serde(rename = "@guid")]
    guid: String,
    #[serde(rename = "@description")]
    description: &'static str,
    #[serde(rename = "@version")]
    version: &'static str,
    #[serde(rename = "@generationTool")]
    generation_tool: &'static str,
    #[serde(rename = "@variableNamingConvention")]
    naming: &'static str,
    #[serde(rename = "@numberOfEventIndicators")]
    event_indicators: u32,
    #[serde(rename = "ModelExchange", skip_serializing_if = "Option::is_none")]
    model_exchange: Option<ModelExchange>,
    #[serde(rename = "CoSimulation")]
    co_simulation: CoSimulation,
    #[serde(rename = "UnitDefinitions")]
    units: UnitDefinitions,
    #[serde(rename = "LogCategories")]
    log_categories: LogCategories,
    #[serde(rename = "DefaultExperiment")]
    default_experiment: DefaultExperiment,
    #[serde(rename = "ModelVariables")]
    variables: ModelVariables,
    #[serde(rename = "ModelStructure")]
    structure: ModelStructure,
}

/// The `<CoSimulation>` element: the interface's capability flags.
#[derive(Serialize)]
pub struct CoSimulation {
    #[serde(rename = "@modelIdentifier")]
    model_identifier: &'static str,
    #[serde(rename = "@needsExecutionTool")]
    needs_execution_tool: bool,
    #[serde(rename = "@canHandleVariableCommunicationStepSize")]
    variable_step: bool,
    #[serde(rename = "@canInterpolateInputs")]
    interpolate_inputs: bool,
    #[serde(rename = "@maxOutputDerivativeOrder")]
    max_output_derivative_order: u32,
    #[serde(rename = "@canRunAsynchronuously")]
    asynchronous: bool,
    #[serde(rename = "@canBeInstantiatedOnlyOncePerProcess")]
    only_once: bool,
    #[serde(rename = "@canNotUseMemoryManagementFunctions")]
    no_memory_functions: bool,
    #[serde(rename = "@canGetAndSetFMUstate")]
    get_set_state: bool,
    #[serde(rename = "@canSerializeFMUstate")]
    serialize_state: bool,
    #[serde(rename = "@providesDirectionalDerivative")]
    directional_derivative: bool,
}

/// The `<ModelExchange>` element: the interface's capability flags.
#[derive(Serialize)]
pub struct ModelExchange {
    #[serde(rename = "@modelIdentifier")]
    model_identifier: &'static str,
    #[serde(rename = "@needsExecutionTool")]
    needs_execution_tool: bool,
    #[serde(rename = "@completedIntegratorStepNotNeeded")]
    completed_step_not_needed: bool,
    #[serde(rename = "@canBeInstantiatedOnlyOncePerProcess")]
    only_once: bool,
    #[serde(rename = "@canNotUseMemoryManagementFunctions")]
    no_memory_functions: bool,
    #[serde(rename = "@canGetAndSetFMUstate")]
    get_set_state: bool,
    #[serde(rename = "@canSerializeFMUstate")]
    serialize_state: bool,
    #[serde(rename = "@providesDirectionalDerivative")]
    directional_derivative: bool,
}

#[derive(Serialize)]
struct UnitDefinitions {
    #[serde(rename = "Unit")]
    units: Vec<Unit>,
}

#[derive(Serialize)]
struct Unit {
    #[serde(rename = "@name")]
    name: &'static str,
    #[serde(rename = "BaseUnit", skip_serializing_if = "Option::is_none")]
    base: Option<BaseUnit>,
    #[serde(rename = "DisplayUnit", skip_serializing_if = "Vec::is_empty")]
    display: Vec<DisplayUnit>,
}

#[derive(Serialize, Default)]
struct BaseUnit {
    #[serde(rename = "@s", skip_serializing_if = "Option::is_none")]
    s: Option<i32>,
    #[serde(rename = "@rad", skip_serializing_if = "Option::is_none")]
    rad: Option<i32>,
}

#[derive(Serialize)]
struct DisplayUnit {
    #[serde(rename = "@name")]
    name: &'static str,
    #[serde(rename = "@factor")]
    factor: String,
}

#[derive(Serialize)]
struct LogCategories {
    #[serde(rename = "Category")]
    categories: Vec<Category>,
}

#[derive(Serialize)]
struct Category {
    #[serde(rename = "@name")]
    name: &'static str,
    #[serde(rename = "@description")]
    description: &'static str,
}

#[derive(Serialize)]
struct DefaultExperiment {
    #[serde(rename = "@startTime")]
    start: String,
    #[serde(rename = "@stopTime")]
    stop: String,
    #[serde(rename = "@stepSize")]
    step: String,
}

#[derive(Serialize)]
struct ModelVariables {
    #[serde(rename = "ScalarVariable")]
    variables: Vec<ScalarVariable>,
}

#[derive(Serialize)]
struct ScalarVariable {
    #[serde(rename = "@name")]
    name: &'static str,
    #[serde(rename = "@valueReference")]
    value_reference: u32,
    #[serde(rename = "@description")]
    description: &'static str,
    #[serde(rename = "@causality")]
    causality: &'static str,
    #[serde(rename = "@variability")]
    variability: &'static str,
    #[serde(rename = "$value")]
    ty: TypeElement,
}

#[derive(Serialize)]
enum TypeElement {
    Real(RealAttributes),
    Integer(IntegerAttributes),
    Boolean(BooleanAttributes),
}

#[derive(Serialize)]
struct RealAttributes {
    #[serde(rename = "@unit")]
    unit: &'static str,
    #[serde(rename = "@displayUnit", skip_serializing_if = "Option::is_none")]
    display_unit: Option<&'static str>,
    #[serde(rename = "@min", skip_serializing_if = "Option::is_none")]
    min: Option<String>,
    #[serde(rename = "@max", skip_serializing_if = "Option::is_none")]
    max: Option<String>,
    #[serde(rename = "@start", skip_serializing_if = "Option::is_none")]
    start: Option<String>,
    #[serde(rename = "@derivative", skip_serializing_if = "Option::is_none")]
    derivative: Option<usize>,
}

#[derive(Serialize)]
struct IntegerAttributes {
    #[serde(rename = "@min")]
    min: i32,
    #[serde(rename = "@max")]
    max: i32,
    /// None for a computed (output) variable: FMI 2.0 allows no start with
    /// initial="calculated".
    #[serde(rename = "@start", skip_serializing_if = "Option::is_none")]
    start: Option<i32>,
}

#[derive(Serialize)]
struct BooleanAttributes {
    #[serde(rename = "@start", skip_serializing_if = "Option::is_none")]
    start: Option<bool>,
}

#[derive(Serialize)]
struct ModelStructure {
    #[serde(rename = "Outputs")]
    outputs: Unknowns,
    #[serde(rename = "Derivatives", skip_serializing_if = "Option::is_none")]
    derivatives: Option<Unknowns>,
    #[serde(rename = "InitialUnknowns")]
    initial_unknowns: Unknowns,
}

#[derive(Serialize)]
struct Unknowns {
    #[serde(rename = "Unknown")]
    unknowns: Vec<Unknown>,
}

#[derive(Serialize)]
struct Unknown {
    #[serde(rename = "@index")]
    index: usize,
    #[serde(rename = "@dependencies", skip_serializing_if = "Option::is_none")]
    dependencies: Option<String>,
}

/// The catalogue of units a table may use (each table unit must be listed here); the XML
/// declares those the model's table uses, in this order.
fn unit_catalogue() -> Vec<Unit> {
    let plain = |name| Unit {
        name,
        base: None,
        display: vec![],
    };
    let per_second = |name| Unit {
        name,
        base: Some(BaseUnit {
            s: Some(-1),
            ..BaseUnit::default()
        }),
        display: vec![],
    };
    vec![
        plain("pu"),
        plain("pu2"),
        plain("1"),
        plain("pu.s"),
        plain("pu2.s"),
        plain("pu.s2"),
        per_second("pu/s"),
        per_second("1/s"),
        per_second("Hz"),
        Unit {
            name: "s",
            base: Some(BaseUnit {
                s: Some(1),
                ..BaseUnit::default()
            }),
            display: vec![],
        },
        Unit {
            name: "rad",
            base: Some(BaseUnit {
                rad: Some(1),
                ..BaseUnit::default()
            }),
            display: vec![DisplayUnit {
                name: "deg",
                factor: real_text(180.0 / std::f64::consts::PI),
            }],
        },
    ]
}

/// A unit of the catalogue as facts, for the FMI 3.0 description ([`crate::xml3`]).
pub struct UnitFacts {
    pub name: &'static str,
    pub s: Option<i32>,
    pub rad: Option<i32>,
    /// (display unit, factor as the XML writes it).
    pub display: Vec<(&'static str, String)>,
}

/// The units of the catalogue that `M`'s table uses, in the catalogue's order.
pub fn units_of<M: FmuModel>() -> Vec<UnitFacts> {
    let vars = M::variables();
    unit_catalogue()
        .into_iter()
        .filter(|u| vars.iter().any(|v| v.unit() == u.name))
        .map(|u| UnitFacts {
            name: u.name,
            s: u.base.as_ref().and_then(|b| b.s),
            rad: u.base.as_ref().and_then(|b| b.rad),
            display: u.display.into_iter().map(|d| (d.name, d.factor)).collect(),
        })
        .collect()
}

/// Log categories the FMU declares and honours in fmi2SetDebugLogging.
pub const LOG_CATEGORIES: [(&str, &str); 5] = [
    (
        "logStatusWarning",
        "calls that return fmi2Warning, and fixed parameters set after initialisation to the value they hold (fmi2OK)",
    ),
    (
        "logStatusDiscard",
        "rejected values and steps (fmi2Discard)",
    ),
    (
        "logStatusError",
        "errors: illegal calls, bad arguments, numerical failure (fmi2Error)",
    ),
    ("logStatusFatal", "internal failures (fmi2Fatal)"),
    (
        "logCalls",
        "every FMI call with its arguments (debug logging)",
    ),
];

/// What modelDescription.xml declares of the model's variables.
struct Contents {
    units: UnitDefinitions,
    variables: ModelVariables,
    structure: ModelStructure,
}

fn contents<M: FmuModel>() -> Contents {
    let start = M::with_start_values();
    let vars = M::variables();
    let table_units: Vec<Unit> = unit_catalogue()
        .into_iter()
        .filter(|u| vars.iter().any(|v| v.unit() == u.name))
        .collect();
    let index_of = |name: &str| {
        vars.iter()
            .position(|v| v.name == name)
            .unwrap_or_else(|| panic!("unknown variable {name}"))
            + 1
    };

    let mut scalar = Vec::with_capacity(vars.len());
    for (vr, v) in vars.iter().enumerate() {
        let ty = match &v.access {
            Access::Real {
                unit, display_unit, ..
            } => {
                assert!(
                    table_units.iter().any(|u| u.name == *unit),
                    "unit {unit} of {} is not defined",
                    v.name
                );
                let domain = v.domain();
                TypeElement::Real(RealAttributes {
                    unit,
                    display_unit: *display_unit,
                    min: domain.map(|d| real_text(d.0)),
                    max: domain.map(|d| real_text(d.1)),
                    start: v.start_text(&start),
                    derivative: v.derivative_of.map(&index_of),
                })
            }
            Access::Integer { get, min, max, .. } => TypeElement::Integer(IntegerAttributes {
                min: *min,
                max: *max,
                start: (!v.is_computed()).then(|| get(&start)),
            }),
            Access::Boolean { get, .. } => TypeElement::Boolean(BooleanAttributes {
                start: (!v.is_computed()).then(|| get(&start)),
            }),
        };
        scalar.push(ScalarVariable {
            name: v.name,
            value_reference: vr as u32,
            description: v.description,
            causality: v.causality.as_str(),
            variability: v.variability.as_str(),
            ty,
        });
    }
    // Which states (and inputs) each derivative and output depends on, probed from the
    // model; the outputs' inputs are the table's declared feedthrough (tests check that the
    // probe finds no other).
    let deps = crate::structure::dependencies::<M>();
    let list = |ks: &mut dyn Iterator<Item = usize>| {
        ks.map(|k| (k + 1).to_string())
            .collect::<Vec<_>>()
            .join(" ")
    };
    let outputs: Vec<Unknown> = vars
        .iter()
        .enumerate()
        .filter(|(_, v)| v.causality == Causality::Output)
        .zip(&deps.outputs)
        .map(|((k, v), probed)| {
            let declared: Vec<usize> = match v.feedthrough {
                Feedthrough::None => vec![],
                Feedthrough::Inputs(names) => names.iter().map(|n| index_of(n) - 1).collect(),
            };
            let states = probed
                .iter()
                .copied()
                .filter(|&j| vars[j].causality == Causality::Local);
            let mut all: Vec<usize> = states.chain(declared).collect();
            all.sort_unstable();
            Unknown {
                index: k + 1,
                dependencies: Some(list(&mut all.into_iter())),
            }
        })
        .collect();
    let derivatives: Vec<Unknown> = vars
        .iter()
        .enumerate()
        .filter(|(_, v)| v.derivative_of.is_some())
        .zip(&deps.derivatives)
        .map(|((k, _), probed)| Unknown {
            index: k + 1,
            dependencies: Some(list(&mut probed.iter().copied())),
        })
        .collect();
    let mut initial: Vec<Unknown> = vars
        .iter()
        .enumerate()
        .filter(|(_, v)| v.is_computed())
        .map(|(k, _)| Unknown {
            index: k + 1,
            dependencies: None,
        })
        .collect();
    initial.sort_by_key(|u| u.index);
    debug_assert!(
        vars.iter().all(
            |v| v.causality != Causality::Parameter || v.variability != Variability::Continuous
        )
    );

    Contents {
        units: UnitDefinitions { units: table_units },
        variables: ModelVariables { variables: scalar },
        structure: ModelStructure {
            outputs: Unknowns { unknowns: outputs },
            derivatives: (!derivatives.is_empty()).then_some(Unknowns {
                unknowns: derivatives,
            }),
            initial_unknowns: Unknowns { unknowns: initial },
        },
    }
}

/// The interface types the FMU declares, with their capability flags.
pub struct Interfaces {
    /// Declared for a model with continuous states.
    pub model_exchange: Option<ModelExchange>,
    pub co_simulation: CoSimulation,
}

/// The one source of what the FMU can do: modelDescription.xml writes it and
/// documentation/index.html tabulates it ([`crate::docs`]).
pub fn interfaces<M: FmuModel>() -> Interfaces {
    Interfaces {
        model_exchange: (M::CONTINUOUS_STATES > 0).then_some(ModelExchange {
            model_identifier: M::MODEL_IDENTIFIER,
            needs_execution_tool: false,
            completed_step_not_needed: true,
            only_once: false,
            no_memory_functions: true,
            get_set_state: true,
            serialize_state: true,
            directional_derivative: M::PROVIDES_DIRECTIONAL_DERIVATIVE,
        }),
        co_simulation: CoSimulation {
            model_identifier: M::MODEL_IDENTIFIER,
            needs_execution_tool: false,
            variable_step: true,
            interpolate_inputs: false,
            max_output_derivative_order: 0,
            asynchronous: false,
            only_once: false,
            no_memory_functions: true,
            get_set_state: true,
            serialize_state: true,
            directional_derivative: M::PROVIDES_DIRECTIONAL_DERIVATIVE,
        },
    }
}

impl Interfaces {
    /// Each interface type, Co-Simulation first, with its element's attributes as
    /// modelDescription.xml writes them; `None` if the FMU does not declare it.
    pub fn attributes(&self) -> [(&'static str, Option<Attributes>); 2] {
        [
            ("Co-Simulation", Some(attributes_of(&self.co_simulation))),
            (
                "Model Exchange",
                self.model_exchange.as_ref().map(attributes_of),
            ),
        ]
    }
}

/// An element's attributes in document order: (name, value).
pub type Attributes = Vec<(String, String)>;

/// The attributes of `element`, read back from its serialised form so that their names
/// and values are the XML's, not a second list of them.
fn attributes_of<T: Serialize>(element: &T) -> Attributes {
    let text = quick_xml::se::to_string(element).expect("an interface element serialises");
    let mut reader = quick_xml::Reader::from_str(&text);
    let (Ok(Event::Empty(e)) | Ok(Event::Start(e))) = reader.read_event() else {
        panic!("{text} is not an element");
    };
    e.attributes()
        .map(|a| {
            let a = a.expect("a serialised attribute is well formed");
            let value = a.unescape_value().expect("a serialised value unescapes");
            (
                String::from_utf8_lossy(a.key.as_ref()).into_owned(),
                value.into_owned(),
            )
        })
        .collect()
}

/// The complete modelDescription.xml of model `M`.
pub fn model_description_xml<M: FmuModel>() -> String {
    let Contents {
        units,
        variables,
        structure,
    } = contents::<M>();
    let Interfaces {
        model_exchange,
        co_simulation,
    } = interfaces::<M>();
    let md = ModelDescription {
        fmi_version: "2.0",
        model_name: M::MODEL_NAME,
        guid: crate::guid::<M>(),
        description: M::DESCRIPTION,
        version: M::VERSION,
        generation_tool: "hpfc-fmu modelDescription crate",
        naming: "structured",
        event_indicators: 0,
        model_exchange,
        co_simulation,
        units,
        log_categories: LogCategories {
            categories: LOG_CATEGORIES
                .iter()
                .map(|&(name, description)| Category { name, description })
                .collect(),
        },
        default_experiment: DefaultExperiment {
            start: real_text(M::DEFAULT_EXPERIMENT.0),
            stop: real_text(M::DEFAULT_EXPERIMENT.1),
            step: real_text(M::DEFAULT_EXPERIMENT.2),
        },
        variables,
        structure,
    };
    let mut body = String::new();
    let mut ser = quick_xml::se::Serializer::new(&mut body);
    ser.indent(' ', 2);
    md.serialize(ser).expect("the model description serialises");
    format!("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n{body}\n")
}
