//! The one reader of scenario files (docs/scenarios.md, "Custom scenarios from TOML"), used by
//! the Python bindings (`uwml.simulate`, `uwml.simulate_batch`) and by `uwml plant --scenario`.
//!
//! ```toml
//! [scenario]
//! base = "paper-experiment"          # required: a named scenario
//! duration_s = 20.0                  # optional [s], in (0, 1e6]
//! metrics_window_s = [8.0, 20.0]     # optional [s], 0 ≤ t0 < t1 ≤ duration
//! effects = ["torque", "delay"]      # optional, bench scenarios: effect names, "all" or "none"
//! bench_file = "my.bench.toml"       # optional, relative to this file: replaces the bench
//! seed = 4                           # optional default seed, a whole number ≥ 0
//!
//! [uncertainty.link_mass_factor]     # optional: model uncertainty (crate::uncertainty)
//! dist = "uniform"
//! low = 0.9
//! high = 1.1
//! ```
//!
//! The reader is strict, so a typo never silently runs another experiment: unknown keys (in
//! `[scenario]` and at the top level) and duplicate keys are errors, counts (`seed`) must be
//! whole numbers, the metrics window must lie within the run, and every error names the file,
//! the key, the unit and what is allowed.
//!
//! A file without a `[scenario]` table is read as a bench file (the format of
//! `scenarios/paper-experiment.bench.toml`): the `paper-experiment` scenario on that bench with
//! every effect on. Bench files are read by [`BenchParams::from_toml_str`], just as strictly.

use std::fmt;
use std::path::{Path, PathBuf};

use crate::plant::Interval;
use crate::rig::{bench_scenario, BenchParams, BenchSetup, Effects};
use crate::scenario::{by_name, BenchModel, Scenario, SCENARIOS};
use crate::uncertainty::{Dist, Entry, Mode, Uncertainty, NAMES as UNCERTAIN};

/// The keys of the `[scenario]` table.
pub const SCENARIO_KEYS: [&str; 6] = [
    "base",
    "duration_s",
    "metrics_window_s",
    "effects",
    "bench_file",
    "seed",
];

/// Longest run a scenario file may ask for \[s\].
pub const MAX_DURATION_S: f64 = 1e6;

/// A scenario read from a file, with the file's default seed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScenarioSpec {
    /// The scenario (a bench scenario carries its bench and effects).
    pub scenario: Scenario,
    /// The file's `seed`, if it gives one.
    pub seed: Option<u64>,
    /// The file's `[uncertainty]` table (empty without one), see [`crate::uncertainty`].
    pub uncertainty: Uncertainty,
}

/// Why a scenario file, a bench file or an effect list was rejected.
#[derive(Debug)]
pub enum ScenarioFileError {
    /// The file could not be read.
    Read {
        /// The scenario (or bench) file.
        file: PathBuf,
        /// The I/O error.
        error: std::io::Error,
    },
    /// The file is not valid TOML (this includes duplicate keys).
    Toml {
        /// The scenario file.
        file: PathBuf,
        /// The parser's message (with line and column).
        message: String,
    },
    /// A key of `[scenario]` (or the top level) is unknown, missing or out of range.
    Key {
        /// The scenario file.
        file: PathBuf,
        /// The key, e.g. `"[scenario] duration_s"`.
        key: String,
        /// What is wrong and what is allowed.
        message: String,
    },
    /// A bench file (named by `bench_file`, or the file itself without `[scenario]`) was
    /// rejected by the bench reader.
    Bench {
        /// The scenario file that named the bench file (`None`: the bench file was given
        /// directly).
        scenario_file: Option<PathBuf>,
        /// The bench file.
        bench_file: PathBuf,
        /// The bench reader's message (line, key, field, unit and range).
        message: String,
    },
    /// An effect name that is not one of [`Effects::NAMES`], `"all"` or `"none"`.
    UnknownEffect {
        /// Where the list came from (a scenario file, a run of a batch).
        origin: String,
        /// The unknown name.
        name: String,
    },
    /// `effects` or `bench_file` given for a scenario without a bench.
    NoBench {
        /// Where the request came from.
        origin: String,
        /// The scenario's name.
        scenario: &'static str,
    },
}

impl fmt::Display for ScenarioFileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ScenarioFileError::Read { file, error } => {
                write!(f, "scenario file {file:?}: cannot read: {error}")
            }
            ScenarioFileError::Toml { file, message } => {
                write!(f, "scenario file {file:?}: not valid TOML: {message}")
            }
            ScenarioFileError::Key { file, key, message } => {
                write!(f, "scenario file {file:?}: {key}: {message}")
            }
            ScenarioFileError::Bench {
                scenario_file,
                bench_file,
                message,
            } => {
                if let Some(s) = scenario_file {
                    write!(f, "scenario file {s:?}: ")?;
                }
                write!(f, "bench_file {bench_file:?}: {message}")
            }
            ScenarioFileError::UnknownEffect { origin, name } => write!(
                f,
                "{origin}: effects: unknown effect {name:?}; expected \"all\", \"none\" or one of {:?}",
                Effects::NAMES
            ),
            ScenarioFileError::NoBench { origin, scenario } => write!(
                f,
                "{origin}: scenario {scenario:?} has no bench: `effects` and `bench_file` apply to \
                 bench scenarios (paper-experiment)"
            ),
        }
    }
}

impl std::error::Error for ScenarioFileError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            ScenarioFileError::Read { error, .. } => Some(error),
            _ => None,
        }
    }
}

/// The effects named in `names` (`"all"`, `"none"` or names of [`Effects::NAMES`], united);
/// `origin` says where the list came from, for the error.
pub fn effects_from<'a>(
    names: impl IntoIterator<Item = &'a str>,
    origin: &str,
) -> Result<Effects, ScenarioFileError> {
    Effects::from_names(names).map_err(|name| ScenarioFileError::UnknownEffect {
        origin: origin.to_string(),
        name: name.to_string(),
    })
}

/// Read and validate a bench file given directly (`read_bench`, a run's `bench_file`).
pub fn read_bench_file(path: &Path) -> Result<BenchParams, ScenarioFileError> {
    let bench_err = |message: String| ScenarioFileError::Bench {
        scenario_file: None,
        bench_file: path.to_path_buf(),
        message,
    };
    let text = uwml_gains::read_input(path).map_err(|e| bench_err(format!("cannot read: {e}")))?;
    BenchParams::from_toml_str(&text).map_err(|e| bench_err(e.to_string()))
}

/// `base` with its bench replaced by `bench` and/or its effects by `effects` (each if given);
/// name, description, duration and metrics window stay the base's. A scenario without a bench
/// accepts neither (`origin` names the request in the error).
pub fn with_bench(
    base: &Scenario,
    bench: Option<BenchParams>,
    effects: Option<Effects>,
    origin: &str,
) -> Result<Scenario, ScenarioFileError> {
    let (params, fx) = match base.bench {
        BenchModel::Ideal => {
            if bench.is_some() || effects.is_some() {
                return Err(ScenarioFileError::NoBench {
                    origin: origin.to_string(),
                    scenario: base.name,
                });
            }
            return Ok(*base);
        }
        BenchModel::PaperExperiment(fx) => match bench {
            Some(b) => (b, fx),
            None => (
                BenchParams::paper_experiment().map_err(|e| ScenarioFileError::Bench {
                    scenario_file: None,
                    bench_file: PathBuf::from("scenarios/paper-experiment.bench.toml"),
                    message: e.to_string(),
                })?,
                fx,
            ),
        },
        BenchModel::Bench(s) => (bench.unwrap_or(s.params), s.effects),
    };
    let mut s = bench_scenario(BenchSetup {
        params,
        effects: effects.unwrap_or(fx),
    });
    s.name = base.name;
    s.description = base.description;
    s.duration = base.duration;
    s.metrics_window = base.metrics_window;
    Ok(s)
}

/// Read a scenario file (or a bare bench file, see the module docs).
pub fn read_scenario_file(path: &Path) -> Result<ScenarioSpec, ScenarioFileError> {
    let text = uwml_gains::read_input(path).map_err(|error| ScenarioFileError::Read {
        file: path.to_path_buf(),
        error,
    })?;
    parse_scenario_file(&text, path)
}

/// Parse the text of the scenario file at `path` (`bench_file` is relative to its folder).
pub fn parse_scenario_file(text: &str, path: &Path) -> Result<ScenarioSpec, ScenarioFileError> {
    let file = path.to_path_buf();
    let key_err = |key: &str, message: String| ScenarioFileError::Key {
        file: file.clone(),
        key: key.to_string(),
        message,
    };
    let doc: toml::Table = text
        .parse()
        .map_err(|e: toml::de::Error| ScenarioFileError::Toml {
            file: file.clone(),
            message: e.to_string().trim_end().to_string(),
        })?;
    let Some(t) = doc.get("scenario") else {
        // A bare bench file: paper-experiment on that bench, every effect on.
        let params = BenchParams::from_toml_str(text).map_err(|e| ScenarioFileError::Bench {
            scenario_file: None,
            bench_file: file.clone(),
            message: format!(
                "neither a scenario file (needs a [scenario] table) nor a bench file: {e}"
            ),
        })?;
        return Ok(ScenarioSpec {
            scenario: bench_scenario(BenchSetup {
                params,
                effects: Effects::ALL,
            }),
            seed: None,
            uncertainty: Uncertainty::default(),
        });
    };
    if let Some(k) = doc
        .keys()
        .find(|k| k.as_str() != "scenario" && k.as_str() != "uncertainty")
    {
        return Err(key_err(
            k,
            "unknown key: a scenario file has only the [scenario] and [uncertainty] tables".into(),
        ));
    }
    let uncertainty = match doc.get("uncertainty") {
        None => Uncertainty::default(),
        Some(u) => parse_uncertainty(u, &file)?,
    };
    let Some(t) = t.as_table() else {
        return Err(key_err("scenario", "must be a table ([scenario])".into()));
    };
    let key = |k: &str| format!("[scenario] {k}");
    if let Some(k) = t.keys().find(|k| !SCENARIO_KEYS.contains(&k.as_str())) {
        return Err(key_err(
            &key(k),
            format!("unknown key; allowed {}", SCENARIO_KEYS.join(", ")),
        ));
    }
    let names = || {
        SCENARIOS
            .iter()
            .map(|s| s.name)
            .collect::<Vec<_>>()
            .join(", ")
    };
    let base_name = match t.get("base") {
        None => {
            return Err(key_err(
                &key("base"),
                format!("required: one of {}", names()),
            ))
        }
        Some(v) => v.as_str().ok_or_else(|| {
            key_err(
                &key("base"),
                format!("must be a scenario name: one of {}", names()),
            )
        })?,
    };
    let base = by_name(base_name).ok_or_else(|| {
        key_err(
            &key("base"),
            format!("{base_name:?} is not a scenario name: one of {}", names()),
        )
    })?;
    let origin = format!("scenario file {file:?}");
    let effects = match t.get("effects") {
        None => None,
        Some(v) => {
            let list: Option<Vec<&str>> = v
                .as_array()
                .and_then(|a| a.iter().map(|x| x.as_str()).collect());
            let list = list.ok_or_else(|| {
                key_err(
                    &key("effects"),
                    "must be a list of effect names (strings)".into(),
                )
            })?;
            Some(effects_from(list, &origin)?)
        }
    };
    let bench = match t.get("bench_file") {
        None => None,
        Some(v) => {
            let b = v.as_str().ok_or_else(|| {
                key_err(
                    &key("bench_file"),
                    "must be a path (a string, relative to this file)".into(),
                )
            })?;
            let bench_path = path.parent().unwrap_or(Path::new(".")).join(b);
            Some(read_bench_file(&bench_path).map_err(|e| match e {
                ScenarioFileError::Bench {
                    bench_file,
                    message,
                    ..
                } => ScenarioFileError::Bench {
                    scenario_file: Some(file.clone()),
                    bench_file,
                    message,
                },
                other => other,
            })?)
        }
    };
    let mut s = with_bench(base, bench, effects, &origin)?;
    if let Some(v) = t.get("duration_s") {
        let d = number(v).filter(|d| d.is_finite() && *d > 0.0 && *d <= MAX_DURATION_S);
        s.duration = d.ok_or_else(|| {
            key_err(
                &key("duration_s"),
                format!("{v} [s]: must be a number in (0, 1e6]"),
            )
        })?;
    }
    if let Some(v) = t.get("metrics_window_s") {
        let w: Option<Vec<f64>> = v
            .as_array()
            .and_then(|a| a.iter().map(number).collect::<Option<Vec<f64>>>());
        let bad = || {
            key_err(
                &key("metrics_window_s"),
                format!(
                    "{v} [s]: must be [t0, t1] with 0 ≤ t0 < t1 ≤ duration ({} s)",
                    s.duration
                ),
            )
        };
        let w = w.filter(|w| w.len() == 2).ok_or_else(bad)?;
        if !(w[0].is_finite() && w[1].is_finite() && w[0] >= 0.0 && w[1] > w[0])
            || w[1] > s.duration
        {
            return Err(bad());
        }
        // The report windows stay the base's; the metrics window is what counts.
        s.metrics_window = Interval { t0: w[0], t1: w[1] };
    } else if s.metrics_window.t0 >= s.duration {
        return Err(key_err(
            &key("duration_s"),
            format!(
                "{} [s]: ends before the base's metrics window [{}, {}] s starts; give \
                 metrics_window_s within the run",
                s.duration, s.metrics_window.t0, s.metrics_window.t1
            ),
        ));
    }
    let seed = match t.get("seed") {
        None => None,
        Some(v) => Some(
            v.as_integer()
                .filter(|i| *i >= 0)
                .map(|i| i as u64)
                .ok_or_else(|| key_err(&key("seed"), format!("{v}: must be a whole number ≥ 0")))?,
        ),
    };
    Ok(ScenarioSpec {
        scenario: s,
        seed,
        uncertainty,
    })
}

/// Parse the `[uncertainty]` table: `[uncertainty.<name>]` with `dist`, its two parameters and
/// an optional `mode` (default "factor"); names of [`crate::uncertainty::NAMES`].
fn parse_uncertainty(u: &toml::Value, file: &Path) -> Result<Uncertainty, ScenarioFileError> {
    let err = |key: String, message: String| ScenarioFileError::Key {
        file: file.to_path_buf(),
        key,
        message,
    };
    let Some(t) = u.as_table() else {
        return Err(err(
            "uncertainty".into(),
            "must be a table of [uncertainty.<name>] tables".into(),
        ));
    };
    let mut out = Uncertainty::default();
    for (name, v) in t {
        let Some(i) = UNCERTAIN.iter().position(|n| n == name) else {
            return Err(err(
                format!("[uncertainty.{name}]"),
                format!("unknown name; allowed {}", UNCERTAIN.join(", ")),
            ));
        };
        let key = |k: &str| format!("[uncertainty.{name}] {k}");
        let Some(e) = v.as_table() else {
            return Err(err(
                format!("[uncertainty.{name}]"),
                "must be a table with dist and its parameters".into(),
            ));
        };
        let dist_name = e.get("dist").and_then(|d| d.as_str()).ok_or_else(|| {
            err(
                key("dist"),
                "required: \"uniform\", \"normal\" or \"lognormal\"".into(),
            )
        })?;
        let (a, b, allowed): (&str, &str, &[&str]) = match dist_name {
            "uniform" => ("low", "high", &["dist", "low", "high", "mode"]),
            "normal" | "lognormal" => ("mean", "std", &["dist", "mean", "std", "mode"]),
            other => {
                return Err(err(
                    key("dist"),
                    format!("{other:?}: expected \"uniform\", \"normal\" or \"lognormal\""),
                ))
            }
        };
        if let Some(k) = e.keys().find(|k| !allowed.contains(&k.as_str())) {
            return Err(err(
                key(k),
                format!(
                    "unknown key for dist = {dist_name:?}; allowed {}",
                    allowed.join(", ")
                ),
            ));
        }
        let num = |k: &str| -> Result<f64, ScenarioFileError> {
            e.get(k)
                .and_then(number)
                .filter(|x| x.is_finite())
                .ok_or_else(|| {
                    err(
                        key(k),
                        "required: a finite number (units of the target)".into(),
                    )
                })
        };
        let (x, y) = (num(a)?, num(b)?);
        let dist = match dist_name {
            "uniform" if x < y => Dist::Uniform { low: x, high: y },
            "uniform" => return Err(err(key("high"), format!("{y}: must be > low ({x})"))),
            _ if y < 0.0 => return Err(err(key("std"), format!("{y}: must be >= 0"))),
            "normal" => Dist::Normal { mean: x, std: y },
            _ if x <= 0.0 => {
                return Err(err(
                    key("mean"),
                    format!("{x}: the median of a lognormal must be > 0"),
                ))
            }
            _ => Dist::LogNormal { mean: x, std: y },
        };
        let mode = match e.get("mode").map(|m| m.as_str()) {
            None | Some(Some("factor")) => Mode::Factor,
            Some(Some("absolute")) => Mode::Absolute,
            Some(_) => {
                return Err(err(
                    key("mode"),
                    "expected \"factor\" or \"absolute\"".into(),
                ))
            }
        };
        out.entries[i] = Some(Entry { dist, mode });
    }
    Ok(out)
}

/// A TOML number (float, or integer read as `f64`).
fn number(v: &toml::Value) -> Option<f64> {
    v.as_float().or_else(|| v.as_integer().map(|i| i as f64))
}
