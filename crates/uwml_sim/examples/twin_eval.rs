//! `twin_eval FILE`: run the twin of a twin file for the calibration and comparison scripts.
//!
//! Reads one request per stdin line, `CONTROLLER SEED [section.key=value ...]` (`value` a number,
//! or `true`/`false` for `effects.NAME`), runs 40 s (the file's experiment) and prints one JSON
//! line: the 27 numbers (`me`, `mu`, `sigma` per axis, mm), `sat` (fraction of the window the
//! drive clipped), `hf_ratio`, `hf_rms` [rad] per joint, `secs` (wall time of the rollout) — or
//! `{"error": "..."}`. Errors in FILE name the file, key, unit and range, and exit with status 2.
//!
//! `twin_eval --list-effects` prints the effect switches (`effects.NAME`, in the ablation's
//! order) as one JSON array, so the scripts take the names from the twin itself.
use std::io::{BufRead, Write};
use std::time::Instant;

use uwml_core::control::AnyParams;
use uwml_sim::twin::{run_twin_with, table6_params, TwinController, TwinEffects, TwinParams};

fn arr(v: &[f64; 3]) -> String {
    format!("[{:e}, {:e}, {:e}]", v[0], v[1], v[2])
}

fn one(base: &TwinParams, line: &str) -> Result<String, String> {
    let mut it = line.split_whitespace();
    let ctrl = it.next().ok_or("empty request")?;
    let which = TwinController::from_name(ctrl).ok_or(format!("unknown controller {ctrl}"))?;
    let seed: u64 = it
        .next()
        .ok_or("missing seed")?
        .parse()
        .map_err(|_| "seed must be an unsigned integer")?;
    let mut p = *base;
    // Gain changes (exploration only: `gain.delta_scale`, `gain.switch_scale` scale SMC's δ and
    // λr; `gain.lambda_scale` every controller's surface slope λ1); applied after the twin file so ω0 and h come from it.
    let (mut delta_scale, mut switch_scale, mut lambda_scale) = (1.0, 1.0, 1.0);
    for kv in it {
        let (k, v) = kv
            .split_once('=')
            .ok_or(format!("expected key=value: {kv}"))?;
        let (sec, key) = k
            .split_once('.')
            .ok_or(format!("expected section.key: {k}"))?;
        if sec == "gain" {
            let x: f64 = v.parse().map_err(|_| format!("{k} must be a number"))?;
            match key {
                "delta_scale" => delta_scale = x,
                "switch_scale" => switch_scale = x,
                "lambda_scale" => lambda_scale = x,
                _ => return Err(format!("unknown gain key {k}")),
            }
        } else if v == "true" || v == "false" {
            p.set_flag(sec, key, v == "true")
                .map_err(|e| format!("{k}: {e}"))?;
        } else {
            let x: f64 = v.parse().map_err(|_| format!("{k} must be a number"))?;
            p.set(sec, key, x).map_err(|e| format!("{k}: {e}"))?;
        }
    }
    p.validate().map_err(|e| e.to_string())?;
    let t0 = Instant::now();
    let mut params = table6_params(&p, which);
    if let AnyParams::Smc(s) = &mut params {
        s.delta = s.delta.map(|d| d * delta_scale);
        s.lambda_r = s.lambda_r.map(|d| d * switch_scale);
    }
    match &mut params {
        AnyParams::Smc(s) => s.lambda1 = s.lambda1.map(|d| d * lambda_scale),
        AnyParams::Afsmc(s) => s.lambda1 = s.lambda1.map(|d| d * lambda_scale),
        AnyParams::AstSmcEso(s) => s.lambda1 = s.lambda1.map(|d| d * lambda_scale),
        AnyParams::SmcEso(s) => s.lambda1 = s.lambda1.map(|d| d * lambda_scale),
    }
    let s = run_twin_with(&p, &params, seed, |_, _, _, _| {}).map_err(|e| e.to_string())?;
    let secs = t0.elapsed().as_secs_f64();
    let f = s.metrics.overall.foot();
    Ok(format!(
        "{{\"me\": {}, \"mu\": {}, \"sigma\": {}, \"sat\": {:e}, \"hf_ratio\": {}, \"hf_rms\": {}, \"dtau_rms\": {}, \"tau_peak\": {}, \"secs\": {:e}}}",
        arr(&f.me),
        arr(&f.mu_e),
        arr(&f.sigma_e),
        s.saturated_fraction,
        arr(&s.hf_ratio),
        arr(&s.hf_rms),
        arr(&s.dtau_rms),
        arr(&s.metrics.overall.tau_peak),
        secs
    ))
}

fn main() {
    let path = std::env::args().nth(1).unwrap_or_else(|| {
        eprintln!("usage: twin_eval FILE < requests | twin_eval --list-effects");
        std::process::exit(2)
    });
    if path == "--list-effects" {
        println!("{:?}", TwinEffects::NAMES);
        return;
    }
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| {
        eprintln!("{path}: {e}");
        std::process::exit(2)
    });
    let base = TwinParams::from_toml_str(&text).unwrap_or_else(|e| {
        eprintln!("{path}: {e}");
        std::process::exit(2)
    });
    let stdin = std::io::stdin();
    let mut out = std::io::stdout().lock();
    for line in stdin.lock().lines() {
        let line = line.expect("stdin");
        if line.trim().is_empty() {
            continue;
        }
        let reply = match one(&base, &line) {
            Ok(s) => s,
            Err(e) => format!("{{\"error\": {:?}}}", e),
        };
        writeln!(out, "{reply}").unwrap();
        out.flush().unwrap();
    }
}
