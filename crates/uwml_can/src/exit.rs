//! The exit codes of the uwml programs — `uwml vcan`, `uwml plant`, `uwml rt` and their
//! standalone binaries — one table for all of them (docs/api.md, "Exit codes"). This crate is
//! the one every program links, hence the table lives here.
//!
//! | code | constant | meaning |
//! |---|---|---|
//! | 0 | [`OK`] | ran to its end (or `--help`) |
//! | 1 | [`RUN_ERROR`] | could not run: the bus did not open, a file could not be written, the boot failed |
//! | 2 | [`USAGE`] | bad arguments or configuration (a flag, a value outside its range, a file that does not parse); nothing ran |
//! | 3 | [`FAULT`] | `uwml rt` stopped the leg in its braked safe stop on a fault; the report names it |
//!
//! The Python subcommands keep the same meanings (argparse's usage errors are 2) and add 141
//! (128 + SIGPIPE) for a standard output closed early (`uwml info | head`).

/// Ran to its end, or printed `--help`.
pub const OK: i32 = 0;
/// Could not run: the bus did not open, a file could not be written, the boot failed.
pub const RUN_ERROR: i32 = 1;
/// Bad arguments or configuration; nothing ran.
pub const USAGE: i32 = 2;
/// `uwml rt` stopped the leg in its braked safe stop on a fault (named in the report).
pub const FAULT: i32 = 3;
