//! Helpers for the programs' integration tests (feature `testkit`, dev-dependencies only; not a
//! public API).

/// A command for the program `bin`; with `ignore_int` != 0 it starts with SIGINT ignored, as a
/// shell starts `cmd &` in a script (`trap '' INT`, then `exec`), so a test can check that the
/// program handles SIGINT itself rather than inheriting "ignore". The argument is a number, not
/// a bool, so call sites read as the signal disposition they ask for (0 default, 1 ignored).
pub fn spawn_cmd(bin: &str, ignore_int: u64) -> std::process::Command {
    if ignore_int == 0 {
        return std::process::Command::new(bin);
    }
    let mut c = std::process::Command::new("sh");
    c.args(["-c", "trap '' INT; exec \"$0\" \"$@\"", bin]);
    c
}
