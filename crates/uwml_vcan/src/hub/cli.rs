//! The `uwml vcan` program: signal handling, argument parsing, binding and the final stats.

use std::io::{self, Write};
use std::os::unix::net::UnixStream;

use uwml_can::{cli, exit};

use super::stats::print_stats;
use super::{Hub, VcanArgs};

/// `uwml vcan` / `uwml-vcan`: run the hub with `args` (without the program name); exit code
/// ([`uwml_can::exit`]) 0 on a clean stop (or `--help`), 2 on bad arguments, 1 when it cannot
/// listen. The listening address and the final stats go to stdout (scripts read them), the
/// diagnostics to stderr through `tracing` (`-v`, `-q`, `RUST_LOG`).
pub fn cli_main(args: &[String]) -> i32 {
    // SIGINT/SIGTERM write to a self-pipe the loop polls. Registered before anything else, so
    // a signal during parsing or binding is not lost (it waits in the pipe; the loop's first
    // poll sees it); unregistered on every way out, so the Python process that may host us
    // gets its handlers' behaviour back.
    let (stop_rx, stop_tx) = match UnixStream::pair() {
        Ok(p) => p,
        Err(e) => {
            tracing::error!("self-pipe: {e}");
            return exit::RUN_ERROR;
        }
    };
    struct Unregister(Vec<signal_hook::SigId>);
    impl Drop for Unregister {
        fn drop(&mut self) {
            for id in self.0.drain(..) {
                signal_hook::low_level::unregister(id);
            }
        }
    }
    let mut ids = Unregister(Vec::new());
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        let tx = match stop_tx.try_clone() {
            Ok(t) => t,
            Err(e) => {
                tracing::error!("self-pipe: {e}");
                return exit::RUN_ERROR;
            }
        };
        match signal_hook::low_level::pipe::register(sig, tx) {
            Ok(id) => ids.0.push(id),
            Err(e) => {
                tracing::error!("cannot handle signal {sig}: {e}");
                return exit::RUN_ERROR;
            }
        }
    }
    let cfg = match cli::parse::<VcanArgs>(args) {
        Ok(a) => {
            cli::init_logging(a.verbosity);
            a.into_config()
        }
        Err(e) => return cli::exit_code(&e),
    };
    let mut hub = match Hub::bind(cfg) {
        Ok(h) => h,
        Err(e) => {
            tracing::error!("{e}");
            return exit::RUN_ERROR;
        }
    };
    println!(
        "uwml vcan: listening on {} (socketcand protocol; join with socketcand://{}/vcan0 or python-can interface=\"socketcand\")",
        hub.local_addr(),
        hub.local_addr()
    );
    if let Some(p) = &hub.cfg.unix {
        println!(
            "uwml vcan: also listening on {} (join with socketcand://{}/vcan0)",
            p.display(),
            p.display()
        );
    }
    let _ = io::stdout().flush();
    let result = hub.run(Some(&stop_rx));
    drop(ids);
    match result {
        Ok(s) => {
            print_stats(&s);
            let _ = io::stdout().flush();
            exit::OK
        }
        Err(e) => {
            tracing::error!("{e}");
            exit::RUN_ERROR
        }
    }
}
