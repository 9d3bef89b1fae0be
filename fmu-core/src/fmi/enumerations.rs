//! The named options of hpfc.fmu's choice parameters (`controller`, `converter_model`,
//! `solver`): FMI 3.0 declares each as an Enumeration of these items, FMI 2.0 as the
//! Integer it is.

use crate::{ControllerKind, ConverterModel, SolverKind};
use fmi_model::Item;

/// The items of the Integer parameters that choose among named options (FMI 3.0
/// Enumerations, [`fmi_model::FmuModel::items`]).
pub fn items(name: &str) -> &'static [Item] {
    match name {
        "controller" => CONTROLLER_ITEMS,
        "converter_model" => CONVERTER_MODEL_ITEMS,
        "solver" => SOLVER_ITEMS,
        _ => &[],
    }
}

/// The controller parameter's items.
const CONTROLLER_ITEMS: &[Item] = &[
    Item {
        value: ControllerKind::FiniteTime as i32,
        name: "FT-C",
        description: "finite-time controller with the tanh switching term",
    },
    Item {
        value: ControllerKind::ExponentialConvergent as i32,
        name: "ECN-C",
        description: "exponentially convergent nonlinear controller with tanh",
    },
    Item {
        value: ControllerKind::DiscontinuousFiniteTime as i32,
        name: "DFT-C",
        description: "finite-time controller with the plain sign",
    },
    Item {
        value: ControllerKind::ProportionalIntegral as i32,
        name: "PI-C",
        description: "decoupled PI current controller",
    },
];

/// The converter_model parameter's items.
const CONVERTER_MODEL_ITEMS: &[Item] = &[
    Item {
        value: ConverterModel::Average as i32,
        name: "average",
        description: "average dq model, continuous control",
    },
    Item {
        value: ConverterModel::ThreeLevel as i32,
        name: "three-level",
        description: "three-level NPC converters with carrier PWM and a sampled controller (Co-Simulation only)",
    },
];

/// The solver parameter's items.
const SOLVER_ITEMS: &[Item] = &[
    Item {
        value: SolverKind::DormandPrince as i32,
        name: "Dormand-Prince",
        description: "explicit Dormand-Prince 5(4)",
    },
    Item {
        value: SolverKind::Rosenbrock as i32,
        name: "ROS34PW2",
        description: "linearly implicit Rosenbrock-W method ROS34PW2 (default)",
    },
];
