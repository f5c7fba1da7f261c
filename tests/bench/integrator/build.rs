//! Generates the value references and the variable table from this crate's own
//! modelDescription.xml (outside modelDescription/, so that nothing takes it for a shipped FMU).
fn main() {
    let xml = std::path::Path::new("modelDescription.xml");
    println!("cargo:rerun-if-changed=modelDescription.xml");
    let result = hev_model_description::ModelDescription::read(xml)
        .map_err(|e| e.to_string())
        .and_then(|md| {
            hev_model_description::codegen::rust_source(&md, "tests/bench/integrator/modelDescription.xml")
                .map_err(|p| p.join("; "))
        })
        .and_then(|src| {
            let out = std::env::var("OUT_DIR").map_err(|e| e.to_string())?;
            std::fs::write(std::path::Path::new(&out).join("model_description.rs"), src).map_err(|e| e.to_string())
        });
    if let Err(e) = result {
        println!("cargo:warning={e}");
        std::process::exit(1);
    }
}
