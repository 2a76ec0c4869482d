//! `uwml-vcan`: the userspace CAN hub as a standalone program (same as `uwml vcan`).

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    std::process::exit(uwml_vcan::hub::cli_main(&args));
}
