//! What the programs' argument parsers share: `--opt=value` as well as `--opt value`.

/// The arguments with every `--name=value` split into `--name` and `value` (at the first `=`),
/// so the programs' parsers, which read a flag and then its value, accept both spellings.
/// Anything else — short options, values that contain `=`, a lone `--` — is kept as it is.
pub fn split_equals(args: &[String]) -> Vec<String> {
    let mut out = Vec::with_capacity(args.len());
    for a in args {
        match a.split_once('=') {
            Some((name, value)) if name.starts_with("--") && name.len() > 2 => {
                out.push(name.to_string());
                out.push(value.to_string());
            }
            _ => out.push(a.clone()),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::split_equals;

    fn v(s: &[&str]) -> Vec<String> {
        s.iter().map(|x| x.to_string()).collect()
    }

    #[test]
    fn long_options_split_at_the_first_equals_sign() {
        assert_eq!(
            split_equals(&v(&[
                "--port=29536",
                "--bus",
                "socketcand://h:1/vcan0",
                "--x=a=b"
            ])),
            v(&[
                "--port",
                "29536",
                "--bus",
                "socketcand://h:1/vcan0",
                "--x",
                "a=b"
            ])
        );
        assert_eq!(
            split_equals(&v(&["-p=1", "--", "a=b", "--=x"])),
            v(&["-p=1", "--", "a=b", "--=x"])
        );
    }
}
