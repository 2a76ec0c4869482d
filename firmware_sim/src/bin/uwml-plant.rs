//! Standalone `uwml-plant` (the same program as `uwml plant`).
fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    std::process::exit(uwml_firmware_sim::cli_main(&args));
}
