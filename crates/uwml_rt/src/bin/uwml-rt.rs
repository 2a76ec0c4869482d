//! Standalone `uwml-rt` for deployment on a motion controller without Python.
fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    std::process::exit(uwml_rt::cli_main(&args));
}
