//! The one reader of the small TOML subset shared by the bench file
//! (`scenarios/paper-experiment.bench.toml`) and the twin files (`scenarios/twin*.toml`):
//! `[section]` headers, `key = value` lines, `#` comments, and number, bool and `[n, n, ...]`
//! values — parsed without allocation. Each file keeps its own key table and error enum; the
//! tokenizer, the value readers and the error type live here so both formats split lines and
//! report errors the same way.

use core::fmt;

use uwml_core::error::ParamError;

/// One `key = value` line (key and value trimmed, comment dropped).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Entry<'a> {
    /// Line number (1-based).
    pub line: usize,
    /// The section the line sits in (`""` before any header).
    pub section: &'a str,
    /// The key.
    pub key: &'a str,
    /// The value text (not yet interpreted).
    pub value: &'a str,
}

impl<'a> Entry<'a> {
    /// This line's value is not `expected` (e.g. "a number").
    pub fn wrong_value<const K: u8>(&self, expected: &'static str) -> FileError<'a, K> {
        FileError::Value {
            line: self.line,
            section: self.section,
            key: self.key,
            expected,
        }
    }

    /// This line's key is not in the file's table.
    pub fn unknown_key<const K: u8>(&self) -> FileError<'a, K> {
        FileError::UnknownKey {
            line: self.line,
            section: self.section,
            key: self.key,
        }
    }

    /// This line's key was given before.
    pub fn duplicate<const K: u8>(&self) -> FileError<'a, K> {
        FileError::Duplicate {
            line: self.line,
            section: self.section,
            key: self.key,
        }
    }
}

/// A line that is neither `[section]` nor `key = value`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct SyntaxError {
    /// Line number (1-based).
    pub line: usize,
    /// What was expected.
    pub message: &'static str,
}

/// The entries of `text` in order; lines inside a section named in `skip` are not looked at
/// (those sections are another reader's business, so their syntax is not checked here).
pub(crate) fn entries<'a>(
    text: &'a str,
    skip: &'a [&'a str],
) -> impl Iterator<Item = Result<Entry<'a>, SyntaxError>> + 'a {
    let mut section = "";
    text.lines().enumerate().filter_map(move |(n, raw)| {
        let line_no = n + 1;
        let line = strip_comment(raw).trim();
        if line.is_empty() {
            return None;
        }
        if let Some(rest) = line.strip_prefix('[') {
            return match rest.strip_suffix(']') {
                Some(s) => {
                    section = s.trim();
                    None
                }
                None => Some(Err(SyntaxError {
                    line: line_no,
                    message: "a section header must end with ']'",
                })),
            };
        }
        if skip.contains(&section) {
            return None;
        }
        Some(match line.split_once('=') {
            Some((key, value)) => Ok(Entry {
                line: line_no,
                section,
                key: key.trim(),
                value: value.trim(),
            }),
            None => Err(SyntaxError {
                line: line_no,
                message: "expected `key = value`",
            }),
        })
    })
}

/// Drop a `#` comment (the subset has no `#` inside values).
fn strip_comment(line: &str) -> &str {
    match line.find('#') {
        Some(i) => &line[..i],
        None => line,
    }
}

/// A number value (surrounding blanks allowed).
pub(crate) fn number(value: &str) -> Option<f64> {
    value.trim().parse::<f64>().ok()
}

/// A `true`/`false` value.
pub(crate) fn boolean(value: &str) -> Option<bool> {
    match value {
        "true" => Some(true),
        "false" => Some(false),
        _ => None,
    }
}

/// An array of exactly `N` numbers, `[a, b, ...]`, into `out` (`None` on any other shape; `out`
/// may then be partly written, the caller rejects the file anyway).
pub(crate) fn array<const N: usize>(value: &str, out: &mut [f64; N]) -> Option<()> {
    let inner = value.strip_prefix('[')?.strip_suffix(']')?;
    let mut it = inner.split(',');
    for x in out.iter_mut() {
        *x = number(it.next()?)?;
    }
    match it.next() {
        Some(_) => None,
        None => Some(()),
    }
}

/// Records which keys of a table were given, so a key given twice is caught (the second would
/// silently win otherwise). Tables up to 64 keys.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Seen(u64);

impl Seen {
    /// Mark key number `i` of the table; `false` if it was already marked.
    pub fn first(&mut self, i: usize) -> bool {
        let bit = 1u64 << i;
        let fresh = self.0 & bit == 0;
        self.0 |= bit;
        fresh
    }
}

/// [`FileError`] about a bench file: keys are shown as `` `key` in section [section] ``.
pub const BENCH: u8 = 0;
/// [`FileError`] about a twin file: keys are shown as `section.key`.
pub const TWIN: u8 = 1;

/// Why a bench or twin file was rejected (line numbers are 1-based). `KIND` ([`BENCH`] or
/// [`TWIN`]) only chooses how a key is written in the message; the caller prefixes the file
/// name. Used as [`crate::rig::BenchFileError`] and [`crate::twin::TwinFileError`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FileError<'a, const KIND: u8> {
    /// A line is not `[section]` or `key = value`.
    Syntax {
        /// Line number.
        line: usize,
        /// What was expected.
        message: &'static str,
    },
    /// A key this format does not know.
    UnknownKey {
        /// Line number.
        line: usize,
        /// Section of the key.
        section: &'a str,
        /// The key.
        key: &'a str,
    },
    /// A key given twice.
    Duplicate {
        /// Line number of the second occurrence.
        line: usize,
        /// Section of the key.
        section: &'a str,
        /// The key.
        key: &'a str,
    },
    /// A value of the wrong type.
    Value {
        /// Line number.
        line: usize,
        /// Section of the key.
        section: &'a str,
        /// The key.
        key: &'a str,
        /// What was expected.
        expected: &'static str,
    },
    /// A required key is absent.
    Missing {
        /// The field, `section.key`.
        field: &'static str,
    },
    /// A value outside its range: field `section.key`, unit, allowed range.
    Param(ParamError),
}

impl<const KIND: u8> FileError<'_, KIND> {
    /// The error of a failed range check of the whole file: a field still NaN (the value every
    /// field starts from) was never given, any other failure is out of range.
    pub(crate) fn from_validation(e: ParamError) -> Self {
        if e.value.is_nan() {
            FileError::Missing { field: e.field }
        } else {
            FileError::Param(e)
        }
    }
}

impl<const KIND: u8> From<SyntaxError> for FileError<'_, KIND> {
    fn from(e: SyntaxError) -> Self {
        FileError::Syntax {
            line: e.line,
            message: e.message,
        }
    }
}

impl<const KIND: u8> fmt::Display for FileError<'_, KIND> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            FileError::Syntax { line, message } => write!(f, "line {line}: {message}"),
            FileError::UnknownKey { line, section, key } if KIND == TWIN => {
                write!(f, "line {line}: unknown key {section}.{key}")
            }
            FileError::UnknownKey { line, section, key } => {
                write!(f, "line {line}: unknown key `{key}` in section [{section}]")
            }
            FileError::Duplicate { line, section, key } => {
                write!(
                    f,
                    "line {line}: key `{key}` in section [{section}] given twice"
                )
            }
            FileError::Value {
                line,
                section,
                key,
                expected,
            } if KIND == TWIN => write!(f, "line {line}: {section}.{key} must be {expected}"),
            FileError::Value {
                line,
                key,
                expected,
                ..
            } => write!(f, "line {line}: `{key}` must be {expected}"),
            FileError::Missing { field } => write!(f, "missing key {field}"),
            FileError::Param(ref e) => write!(f, "{e}"),
        }
    }
}

impl<const KIND: u8> core::error::Error for FileError<'_, KIND> {}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use std::format;

    #[test]
    fn each_file_kind_keeps_its_message_texts() {
        fn unknown<const K: u8>(section: &str) -> FileError<'_, K> {
            FileError::UnknownKey {
                line: 3,
                section,
                key: "foo",
            }
        }
        fn value<const K: u8>(section: &str) -> FileError<'_, K> {
            FileError::Value {
                line: 4,
                section,
                key: "h_s",
                expected: "a number",
            }
        }
        let b: [FileError<'_, BENCH>; 2] = [unknown("timing"), value("timing")];
        let t: [FileError<'_, TWIN>; 2] = [unknown("mass"), value("numerics")];
        assert_eq!(
            format!("{}", b[0]),
            "line 3: unknown key `foo` in section [timing]"
        );
        assert_eq!(format!("{}", b[1]), "line 4: `h_s` must be a number");
        assert_eq!(format!("{}", t[0]), "line 3: unknown key mass.foo");
        assert_eq!(format!("{}", t[1]), "line 4: numerics.h_s must be a number");
        let dup: FileError<'_, BENCH> = FileError::Duplicate {
            line: 9,
            section: "drive",
            key: "gear_ratio",
        };
        assert_eq!(
            format!("{dup}"),
            "line 9: key `gear_ratio` in section [drive] given twice"
        );
    }

    #[test]
    fn entries_skip_foreign_sections_and_report_syntax() {
        let text = "a = 1 # c\n[fit]\nnot toml\n[s]\nk = [1, 2]\nbad\n";
        let got: std::vec::Vec<_> = entries(text, &["fit"]).collect();
        assert_eq!(
            got[0],
            Ok(Entry {
                line: 1,
                section: "",
                key: "a",
                value: "1"
            })
        );
        assert_eq!(got[1].unwrap().section, "s");
        let mut pair = [0.0; 2];
        assert_eq!(array(got[1].unwrap().value, &mut pair), Some(()));
        assert_eq!(pair, [1.0, 2.0]);
        assert_eq!(array("[1, 2, 3]", &mut pair), None);
        assert_eq!(
            got[2],
            Err(SyntaxError {
                line: 6,
                message: "expected `key = value`"
            })
        );
    }
}
