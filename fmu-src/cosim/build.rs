fn main() {
    // The importer's fmi2CallbackLogger is C-variadic: it can only be written in C (stable Rust
    // cannot define variadic functions). The shim formats the message and calls back into Rust.
    println!("cargo:rerun-if-changed=src/logger_shim.c");
    cc::Build::new().file("src/logger_shim.c").warnings(true).compile("hev_logger_shim");
}
