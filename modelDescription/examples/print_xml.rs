//! Prints the generated modelDescription.xml: `cargo run -p model-description --example print_xml`.
fn main() {
    print!(
        "{}",
        model_description::xml::model_description_xml::<fmu_core::Hpfc>()
    );
}
