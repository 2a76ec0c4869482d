//! The `uwml vcan` program: signal handling, argument parsing, binding and the final stats.

use std::io::{self, Write};
use std::os::unix::net::UnixStream;

use uwml_can::exit;

use super::stats::print_stats;
use super::{Hub, HubConfig, USAGE};

/// `uwml vcan` / `uwml-vcan`: run the hub with `args` (without the program name); exit code
/// ([`uwml_can::exit`]) 0 on a clean stop, 2 on bad arguments, 1 when it cannot listen.
pub fn cli_main(args: &[String]) -> i32 {
    // SIGINT/SIGTERM write to a self-pipe the loop polls. Registered before anything else, so
    // a signal during parsing or binding is not lost (it waits in the pipe; the loop's first
    // poll sees it); unregistered on every way out, so the Python process that may host us
    // gets its handlers' behaviour back.
    let (stop_rx, stop_tx) = match UnixStream::pair() {
        Ok(p) => p,
        Err(e) => {
            eprintln!("uwml vcan: self-pipe: {e}");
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
                eprintln!("uwml vcan: self-pipe: {e}");
                return exit::RUN_ERROR;
            }
        };
        match signal_hook::low_level::pipe::register(sig, tx) {
            Ok(id) => ids.0.push(id),
            Err(e) => {
                eprintln!("uwml vcan: cannot handle signal {sig}: {e}");
                return exit::RUN_ERROR;
            }
        }
    }
    let cfg = match HubConfig::from_args(args) {
        Ok(Some(c)) => c,
        Ok(None) => {
            print!("{USAGE}");
            return exit::OK;
        }
        Err(e) => {
            eprintln!("uwml vcan: {e}");
            return exit::USAGE;
        }
    };
    let quiet = cfg.quiet;
    let mut hub = match Hub::bind(cfg) {
        Ok(h) => h,
        Err(e) => {
            eprintln!("uwml vcan: {e}");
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
    let _ = quiet;
    let result = hub.run(Some(&stop_rx));
    drop(ids);
    match result {
        Ok(s) => {
            print_stats(&s);
            let _ = io::stdout().flush();
            exit::OK
        }
        Err(e) => {
            eprintln!("uwml vcan: {e}");
            exit::RUN_ERROR
        }
    }
}
