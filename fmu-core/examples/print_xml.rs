//! Prints hpfc.fmu's generated modelDescription.xml: `cargo run -p fmu-core --example print_xml`.
fn main() {
    print!(
        "{}",
        fmi_model::xml::model_description_xml::<fmu_core::Hpfc>()
    );
}
