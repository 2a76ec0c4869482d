//! The one reader of the small TOML subset shared by the bench file
//! (`scenarios/paper-experiment.bench.toml`) and the twin files (`scenarios/twin*.toml`):
//! `[section]` headers, `key = value` lines, `#` comments, and number, bool and `[n, n, ...]`
//! values — parsed without allocation. Each file keeps its own key table and error enum; the
//! tokenizer and the value readers live here so both formats split lines the same way.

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
