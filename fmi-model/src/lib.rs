//! # fmi-model: the model's side of FMI, and what is generated from its variable table
//!
//! [`table::FmuModel`] is the narrow interface the FMI plumbing (`fmi-abi`) sees of a model:
//! its variable table (name, value reference = position, causality, variability, unit,
//! description, getter and setter), its units, identity, default experiment, documentation
//! prose and resources. From a table come the modelDescription.xml ([`xml`]), the GUID
//! ([`guid`]), the probed ModelStructure ([`structure`]), the HTML documentation
//! ([`docs`]) and every fmi2Get/fmi2Set in `fmi-abi`. Nothing about a variable is written
//! down twice.
//!
//! Not here: physics, tables and C. Each model implements the trait next to itself
//! (`fmu_core::fmi` for the HPFC, `twobus::table` for the two-bus network); fmi-abi turns
//! any implementation into the fmi2* functions.

pub mod docs;
pub mod structure;
pub mod table;
pub mod xml;
pub mod xml3;

#[cfg(test)]
mod tests;

pub use table::{
    Access, BaseType, Causality, Feedthrough, FmuModel, Item, Known, ModelDocs, UnitDefinition,
    Unknown, Variability, Variable,
};

/// A GUID derived from everything the table declares and the model version: it changes
/// when a variable, its reference, type, causality, variability, unit or start value
/// changes, and is stable otherwise.
pub fn guid<M: FmuModel>() -> String {
    token::<M>("fmi2")
}

/// FMI 3.0's instantiationToken: made as the GUID is, for the FMI 3.0 description, so that
/// neither standard's XML instantiates the other's binary interface, and a serialised FMU
/// state of one is refused by the other.
pub fn instantiation_token<M: FmuModel>() -> String {
    token::<M>("fmi3")
}

fn token<M: FmuModel>(standard: &str) -> String {
    let start = M::with_start_values();
    let mut canon = format!("{}|{}|{standard}\n", M::MODEL_IDENTIFIER, M::VERSION);
    for (vr, v) in M::variables().iter().enumerate() {
        let (ty, unit) = (v.type_name(), v.unit());
        let value = v.start_text(&start).unwrap_or_default();
        canon.push_str(&format!(
            "{vr}|{}|{ty}|{}|{}|{unit}|{value}\n",
            v.name,
            v.causality.as_str(),
            v.variability.as_str()
        ));
    }
    let (a, b) = (
        fnv1a64(canon.as_bytes(), 0xcbf2_9ce4_8422_2325),
        fnv1a64(canon.as_bytes(), 0x84222325_cbf29ce4),
    );
    let hex = format!("{a:016x}{b:016x}");
    format!(
        "{{{}-{}-{}-{}-{}}}",
        &hex[0..8],
        &hex[8..12],
        &hex[12..16],
        &hex[16..20],
        &hex[20..32]
    )
}

fn fnv1a64(bytes: &[u8], seed: u64) -> u64 {
    bytes.iter().fold(seed, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3)
    })
}
