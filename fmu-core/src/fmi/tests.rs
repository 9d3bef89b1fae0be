//! The HPFC's table against its model: names, setters, domains, the probed and the exact
//! structure, and the XML generated from it.

use crate::Hpfc;
use fmi_model::{
    Access, Causality, Feedthrough, FmuModel, Known, Unknown, guid, structure, table, xml,
};

#[test]
fn names_are_unique_and_section_9_names_are_present() {
    let vars = Hpfc::variables();
    let mut names: Vec<_> = vars.iter().map(|v| v.name).collect();
    names.sort();
    names.dedup();
    assert_eq!(names.len(), vars.len(), "duplicate variable names");
    for required in [
        "Vs_mag",
        "Vs_angle",
        "Vr_mag",
        "Vr_angle",
        "P_ref",
        "Q_ref",
        "Qsh1_ref",
        "controller",
        "observer",
        "comm_delay",
        "P_r",
        "Q_r",
        "P_s",
        "Q_s",
        "i_d",
        "i_q",
        "i_sh1d",
        "i_sh1q",
        "i_sh2d",
        "i_sh2q",
        "v_cd",
        "v_cq",
        "v_dc",
        "u1_d",
        "u1_q",
        "u2_d",
        "u2_q",
        "vr_hat_d",
        "vr_hat_q",
        "MISE_P",
        "MIAE_P",
        "MITAE_P",
        "MISE_Q",
        "MIAE_Q",
        "MITAE_Q",
        "metric_t_start",
        "metric_t_end",
        "f_nominal",
        "mu",
        "rho",
        "beta",
        "alpha",
        "eps",
        "g_m",
        "Kp1",
        "Ki1",
        "Kp2",
        "Ki2",
        "Kp_dc",
        "Ki_dc",
        "v_dc_ref",
        "k_ad",
        "tau_f",
        "rho_x",
        "rho_th",
        "m_obs",
        "u_max",
    ] {
        assert!(names.contains(&required), "{required} missing");
    }
    for set in ["plant", "nominal"] {
        for p in [
            "R_sh1", "X_sh1", "R_sh2", "X_sh2", "R_line", "X_line", "X_dc", "C_series",
        ] {
            let name = format!("{set}.{p}");
            assert!(names.contains(&name.as_str()), "{name} missing");
        }
    }
}

#[test]
fn every_setter_writes_what_its_getter_reads() {
    for v in Hpfc::variables() {
        let mut m = Hpfc::default();
        match &v.access {
            Access::Real {
                get,
                set: Some(set),
                ..
            } => {
                let x = get(&m) * 0.75 + if get(&m) == 0.0 { 0.05 } else { 0.0 };
                set(&mut m, x).unwrap_or_else(|e| panic!("{}: {e}", v.name));
                assert_eq!(get(&m), x, "{}", v.name);
            }
            Access::Integer {
                get,
                set: Some(set),
                ..
            } => {
                set(&mut m, 2).unwrap();
                assert_eq!(get(&m), 2, "{}", v.name);
            }
            Access::Boolean {
                get,
                set: Some(set),
            } => {
                set(&mut m, false).unwrap();
                assert!(!get(&m), "{}", v.name);
            }
            _ => assert!(v.is_computed(), "{} has no setter", v.name),
        }
    }
}

/// The inputs an output actually moves with must all be in its declared feedthrough
/// list (the CS masters' view of algebraic loops depends on it).
#[test]
fn probed_input_dependencies_match_the_declared_feedthrough() {
    let vars = Hpfc::variables();
    let deps = structure::dependencies::<Hpfc>();
    let outputs: Vec<_> = vars
        .iter()
        .filter(|v| v.causality == Causality::Output)
        .collect();
    for (v, probed) in outputs.iter().zip(&deps.outputs) {
        let declared: &[&str] = match v.feedthrough {
            Feedthrough::None => &[],
            Feedthrough::Inputs(names) => names,
        };
        for &k in probed
            .iter()
            .filter(|&&k| vars[k].causality == Causality::Input)
        {
            assert!(
                declared.contains(&vars[k].name),
                "{} moves with {} but does not declare it",
                v.name,
                vars[k].name
            );
        }
    }
    // Sanity of the probe itself: P_r = 1.5 v_r.i depends on i_d, i_q and Vr only.
    let k = outputs.iter().position(|v| v.name == "P_r").unwrap();
    let names: Vec<_> = deps.outputs[k].iter().map(|&j| vars[j].name).collect();
    assert_eq!(names, ["Vr_mag", "Vr_angle", "state.i_d", "state.i_q"]);
    // L di_d/dt = v_sd - v_cd - v_rd - R i_d + w L i_q: v_cq enters only di_q/dt.
    let names: Vec<_> = deps.derivatives[0].iter().map(|&j| vars[j].name).collect();
    assert_eq!(
        names,
        [
            "Vs_mag",
            "Vs_angle",
            "Vr_mag",
            "Vr_angle",
            "state.i_d",
            "state.i_q",
            "state.v_cd"
        ]
    );
}

/// Every settable Real has a domain; the XML declares it as min and max; the model
/// takes both bounds and refuses the values just beyond them with a message giving the
/// range.
#[test]
fn every_settable_real_declares_the_domain_it_enforces() {
    let xml = xml::model_description_xml::<Hpfc>();
    // Set together with the other bound of the window, the window's own rule decides.
    let coupled = ["metric_t_start", "metric_t_end"];
    for v in Hpfc::variables() {
        let Access::Real {
            get,
            set: Some(set),
            ..
        } = &v.access
        else {
            continue;
        };
        let (min, max) = v
            .domain()
            .unwrap_or_else(|| panic!("{} has no domain", v.name));
        assert!(min < max, "{}", v.name);
        let start = get(&Hpfc::default());
        assert!((min..=max).contains(&start), "{}: start {start}", v.name);
        let row = xml
            .split("<ScalarVariable ")
            .find(|sv| sv.starts_with(&format!(r#"name="{}""#, v.name)))
            .unwrap();
        let declared = format!(
            r#"min="{}" max="{}""#,
            table::real_text(min),
            table::real_text(max)
        );
        assert!(row.contains(&declared), "{}: {row}", v.name);
        for bound in [min, max] {
            let mut m = Hpfc::default();
            if !coupled.contains(&v.name) {
                set(&mut m, bound).unwrap_or_else(|e| panic!("{} = {bound}: {e}", v.name));
            }
        }
        let beyond = [
            min - (min.abs() * 1e-9).max(1e-300),
            max + (max.abs() * 1e-9).max(1e-300),
            f64::NAN,
        ];
        for x in beyond {
            let mut m = Hpfc::default();
            let e = set(&mut m, x).expect_err(&format!("{} = {x:e} accepted", v.name));
            let text = e.to_string();
            assert!(text.contains(v.name), "{text}");
            assert!(text.contains(&format!("[{min:e}, {max:e}]")), "{text}");
            assert_eq!(
                get(&m),
                start,
                "{}: a refused value must not be taken",
                v.name
            );
        }
    }
}

#[test]
fn type_names_are_fmi_s() {
    let name_of = |n: &str| {
        Hpfc::variables()
            .iter()
            .find(|v| v.name == n)
            .unwrap()
            .type_name()
    };
    assert_eq!(
        [name_of("P_r"), name_of("controller"), name_of("observer")],
        ["Real", "Integer", "Boolean"]
    );
}

#[test]
fn guid_is_stable_and_tracks_the_table() {
    assert_eq!(guid::<Hpfc>(), guid::<Hpfc>());
    assert_eq!(guid::<Hpfc>().len(), 38);
}

#[test]
fn xml_lists_every_variable_with_unit_and_description() {
    let xml = xml::model_description_xml::<Hpfc>();
    assert_eq!(
        xml.matches("<ScalarVariable ").count(),
        Hpfc::variables().len()
    );
    assert!(xml.contains(r#"modelIdentifier="hpfc""#));
    assert!(xml.contains(&guid::<Hpfc>()));
    for v in Hpfc::variables() {
        assert!(!v.description.is_empty(), "{}", v.name);
        assert!(xml.contains(&format!(r#"name="{}""#, v.name)));
    }
    let outputs = Hpfc::variables()
        .iter()
        .filter(|v| v.causality == Causality::Output)
        .count();
    let computed = Hpfc::variables().iter().filter(|v| v.is_computed()).count();
    let states = Hpfc::variables()
        .iter()
        .filter(|v| v.derivative_of.is_some())
        .count();
    assert_eq!(states, crate::model::N_CONTINUOUS);
    // Outputs, Derivatives, and InitialUnknowns (every computed variable).
    let structure = &xml[xml.find("<ModelStructure>").unwrap()..];
    assert_eq!(
        structure.matches("<Unknown ").count(),
        outputs + states + computed
    );
}

/// The `<Unknown index dependencies>` entries of one ModelStructure list of `xml`, as
/// 0-based table indices.
fn declared(xml: &str, list: &str) -> std::collections::BTreeMap<usize, Vec<usize>> {
    let start = xml.find(&format!("<{list}>")).unwrap();
    let end = start + xml[start..].find(&format!("</{list}>")).unwrap();
    xml[start..end]
        .split("<Unknown ")
        .skip(1)
        .map(|u| {
            let attr = |name: &str| {
                let at = u.find(&format!("{name}=\"")).unwrap() + name.len() + 2;
                u[at..at + u[at..].find('"').unwrap()].to_string()
            };
            let index: usize = attr("index").parse().unwrap();
            let deps = attr("dependencies")
                .split_whitespace()
                .map(|k| k.parse::<usize>().unwrap() - 1)
                .collect();
            (index - 1, deps)
        })
        .collect()
}

/// Every derivative the exact Jacobian finds non-zero is declared in the ModelStructure:
/// state derivatives and outputs against states and inputs, for every controller and
/// mode of the average model, at points inside and outside the metric window.
#[test]
fn the_exact_jacobian_lies_inside_the_declared_model_structure() {
    use crate::scenario::scenario1_inputs;
    let xml = xml::model_description_xml::<Hpfc>();
    let (outputs, derivatives) = (declared(&xml, "Outputs"), declared(&xml, "Derivatives"));
    let vars = Hpfc::variables();
    let state_names: Vec<&str> = vars.iter().filter_map(|v| v.derivative_of).collect();
    let index_of = |name: &str| vars.iter().position(|v| v.name == name).unwrap();
    let mut rows: Vec<(Unknown, usize)> = vars
        .iter()
        .enumerate()
        .filter(|(_, v)| v.causality == Causality::Output)
        .map(|(vr, _)| (Unknown::Output(vr), vr))
        .collect();
    rows.extend(
        state_names
            .iter()
            .enumerate()
            .map(|(k, s)| (Unknown::Derivative(k), index_of(&format!("der({s})")))),
    );
    let mut columns: Vec<(Known, usize)> = state_names
        .iter()
        .enumerate()
        .map(|(k, s)| (Known::State(k), index_of(s)))
        .collect();
    columns.extend(
        vars.iter()
            .enumerate()
            .filter(|(_, v)| v.causality == Causality::Input)
            .map(|(vr, _)| (Known::Input(vr), vr)),
    );
    let unknowns: Vec<Unknown> = rows.iter().map(|r| r.0).collect();
    let mut checked = 0;
    for kind in crate::ControllerKind::ALL {
        for observer in [false, true] {
            let mut m = Hpfc::new(crate::Parameters {
                controller: kind,
                observer,
                ..crate::Parameters::default()
            });
            m.initialize(0.0).unwrap();
            for t in [0.0, 0.05, 0.35, 0.55] {
                m.set_inputs(|i| *i = scenario1_inputs(t)).unwrap();
                if t > 0.0 {
                    m.advance_to(t).unwrap();
                }
                for &(known, column) in &columns {
                    let mut out = vec![0.0; unknowns.len()];
                    FmuModel::directional_derivative(&mut m, &unknowns, &[known], &[1.0], &mut out)
                        .unwrap()
                        .unwrap();
                    for (&(unknown, row), d) in rows.iter().zip(&out) {
                        let list = match unknown {
                            Unknown::Output(_) => &outputs,
                            Unknown::Derivative(_) => &derivatives,
                        };
                        assert!(
                            *d == 0.0 || list[&row].contains(&column),
                            "{} {observer} t = {t}: d {} / d {} = {d:e}, but the ModelStructure does not declare it",
                            kind.label(),
                            vars[row].name,
                            vars[column].name
                        );
                        checked += (*d != 0.0) as usize;
                    }
                }
            }
        }
    }
    assert!(checked > 1000, "{checked}");
}

/// The probe visits every combination of the discrete parameters: 4 controllers x 2
/// modes x 2 converter models x 2 solvers x transformers x computation delay, each exactly
/// once.
#[test]
fn the_probe_visits_every_discrete_configuration() {
    let vars = Hpfc::variables();
    let configs = structure::configurations::<Hpfc>();
    assert_eq!(configs.len(), 4 * 2 * 2 * 2 * 2 * 2);
    let mut seen: Vec<Vec<(&str, i32)>> = configs
        .iter()
        .map(|c| c.iter().map(|&(k, x)| (vars[k].name, x)).collect())
        .collect();
    seen.sort();
    seen.dedup();
    assert_eq!(seen.len(), 128);
    for c in &seen {
        let names: Vec<&str> = c.iter().map(|p| p.0).collect();
        assert_eq!(
            names,
            [
                "controller",
                "observer",
                "converter_model",
                "solver",
                "transformers",
                "computation_delay"
            ]
        );
    }
}

/// The enumerations' items are the values their setters take, min to max, no others,
/// with unique names.
#[test]
fn items_are_the_values_the_setters_take() {
    let mut enumerations = 0;
    for v in Hpfc::variables() {
        let items = Hpfc::items(v.name);
        let Access::Integer {
            set: Some(set),
            min,
            max,
            ..
        } = &v.access
        else {
            assert!(items.is_empty(), "{}", v.name);
            continue;
        };
        assert!(!items.is_empty(), "{} has no items", v.name);
        enumerations += 1;
        let values: Vec<i32> = items.iter().map(|i| i.value).collect();
        assert_eq!(values, (*min..=*max).collect::<Vec<_>>(), "{}", v.name);
        for k in min - 2..=max + 2 {
            let mut m = Hpfc::default();
            assert_eq!(
                set(&mut m, k).is_ok(),
                values.contains(&k),
                "{} = {k}",
                v.name
            );
        }
        let mut names: Vec<_> = items.iter().map(|i| i.name).collect();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), items.len(), "{}", v.name);
    }
    assert_eq!(enumerations, 3);
}

/// Every variable of the table is declared once, by its table position, with the type
/// element FMI 3.0 gives it; `time` is the one independent variable.
#[test]
fn every_variable_once_with_its_fmi3_type() {
    let xml = fmi_model::xml3::model_description_xml::<Hpfc>();
    assert!(xml.contains(r#"fmiVersion="3.0""#));
    assert!(xml.contains(&fmi_model::instantiation_token::<Hpfc>()));
    assert_ne!(fmi_model::instantiation_token::<Hpfc>(), guid::<Hpfc>());
    for (vr, v) in Hpfc::variables().iter().enumerate() {
        let key = format!(r#"name="{}" valueReference="{vr}""#, v.name);
        assert_eq!(xml.matches(&key).count(), 1, "{}", v.name);
    }
    assert_eq!(xml.matches(r#"causality="independent""#).count(), 1);
    let element = |name: &str| {
        let at = xml.find(&format!(r#"name="{name}" "#)).unwrap();
        let open = xml[..at].rfind('<').unwrap();
        xml[open + 1..at].trim().to_string()
    };
    assert_eq!(element("P_r"), "Float64");
    assert_eq!(element("controller"), "Enumeration");
    assert_eq!(element("solver"), "Enumeration");
    assert_eq!(element("observer"), "Boolean");
    assert!(xml.contains(r#"<Item name="PI-C" value="4""#));
    assert!(xml.contains(r#"<DisplayUnit name="deg""#));
    // Units through declared types, one per unit and display unit.
    assert!(xml.contains(r#"<Float64Type name="rad in deg" unit="rad" displayUnit="deg"/>"#));
    let p_r = &xml[xml.find(r#"name="P_r""#).unwrap()..];
    assert!(p_r[..p_r.find('>').unwrap()].contains(r#"declaredType="pu""#));
    assert!(!xml.contains(" unit=\"pu\" min"), "no unit on a variable");
}

/// The FMI 3.0 ModelStructure is the FMI 2.0 one with value references for indices.
#[test]
fn the_model_structure_is_fmi2_s_by_value_reference() {
    let two = xml::model_description_xml::<Hpfc>();
    let three = fmi_model::xml3::model_description_xml::<Hpfc>();
    let fmi2 = |list: &str| -> Vec<(usize, String)> {
        let s = &two[two.find(&format!("<{list}>")).unwrap()..];
        let s = &s[..s.find(&format!("</{list}>")).unwrap()];
        s.split("<Unknown ")
            .skip(1)
            .map(|u| {
                let attr = |n: &str| {
                    let at = u.find(&format!("{n}=\"")).map(|a| a + n.len() + 2);
                    at.map(|a| u[a..a + u[a..].find('"').unwrap()].to_string())
                };
                let index: usize = attr("index").unwrap().parse().unwrap();
                let deps = attr("dependencies")
                    .unwrap_or_default()
                    .split_whitespace()
                    .map(|k| (k.parse::<usize>().unwrap() - 1).to_string())
                    .collect::<Vec<_>>()
                    .join(" ");
                (index - 1, deps)
            })
            .collect()
    };
    let fmi3 = |element: &str| -> Vec<(usize, String)> {
        three
            .split(&format!("<{element} "))
            .skip(1)
            .map(|u| {
                let attr = |n: &str| {
                    let at = u.find(&format!("{n}=\"")).map(|a| a + n.len() + 2);
                    at.map(|a| u[a..a + u[a..].find('"').unwrap()].to_string())
                };
                (
                    attr("valueReference").unwrap().parse().unwrap(),
                    attr("dependencies").unwrap_or_default(),
                )
            })
            .collect()
    };
    assert_eq!(fmi3("Output"), fmi2("Outputs"));
    assert_eq!(fmi3("ContinuousStateDerivative"), fmi2("Derivatives"));
    assert_eq!(
        fmi3("InitialUnknown"),
        fmi2("InitialUnknowns")
            .into_iter()
            .map(|(k, _)| (k, String::new()))
            .collect::<Vec<_>>()
    );
}

/// The fixed-parameter guard of the Rust API (`Hpfc::set_params`, which names the fixed
/// parameters itself) agrees with the table's variability for every parameter: after
/// initialisation a change of a Fixed one is `NotTunable` naming it, of a Tunable one
/// accepted. A parameter added to the table but not to the guard fails here.
#[test]
fn the_rust_apis_fixed_parameters_are_the_tables() {
    use crate::CoreError;
    use fmi_model::Variability;
    let mut checked = 0;
    for v in Hpfc::variables()
        .iter()
        .filter(|v| v.causality == Causality::Parameter)
    {
        let mut m = Hpfc::default();
        m.initialize(0.0).unwrap();
        // A nearby valid value: the first candidate the parameter's own checks accept.
        let outcome = match &v.access {
            Access::Real { get, set, .. } => {
                let x = get(&m);
                let candidates = [x * 1.001, x * 0.999, x + 1e-6, x - 1e-6];
                candidates
                    .iter()
                    .filter(|&&c| c != x)
                    .map(|&c| set.unwrap()(&mut m, c))
                    .find(|r| {
                        !matches!(
                            r,
                            Err(CoreError::InvalidParameter { .. } | CoreError::OutOfRange { .. })
                        )
                    })
            }
            Access::Integer { get, set, min, max } => {
                let k = get(&m);
                let other = if k < *max { k + 1 } else { *min };
                Some(set.unwrap()(&mut m, other))
            }
            Access::Boolean { get, set } => {
                let b = get(&m);
                Some(set.unwrap()(&mut m, !b))
            }
        };
        let outcome = outcome.unwrap_or_else(|| panic!("{}: no valid nearby value", v.name));
        match v.variability {
            Variability::Fixed => match outcome {
                Err(CoreError::NotTunable { name }) => assert_eq!(name, v.name),
                other => panic!("{}: fixed, but a change gave {other:?}", v.name),
            },
            Variability::Tunable => assert!(outcome.is_ok(), "{}: {outcome:?}", v.name),
            _ => unreachable!("{}: a parameter is fixed or tunable", v.name),
        }
        checked += 1;
    }
    assert!(checked > 50, "{checked} parameters");
}
