#!/usr/bin/env bash
# The simulation and tuning API builds on every OS; the Linux real-time parts only on Linux.
#
# Other targets' standard libraries are not installed here, so this proves it three ways:
#  1. for macOS and Windows targets, the extension's dependency graph (cargo tree resolves it for
#     any target without building) holds none of the Linux-only crates: the deployment programs
#     (uwml_vcan, uwml_rt, uwml_firmware_sim, uwml_can), socketcan, signal-hook;
#  2. the host builds the extension with the `programs` feature off (what other OSes get);
#  3. in the crates the extension links everywhere (uwml_core, uwml_sim, uwml_py), no libc call,
#     no `std::os::{unix,linux}`, no `extern "C"` block, and every use of a program crate in
#     uwml_py sits under `cfg(all(feature = "programs", target_os = "linux"))`.
set -euo pipefail
cd "$(dirname "$0")/.."
CARGO=${CARGO:-cargo}
fail=0

linux_only='^(uwml_vcan|uwml_rt|uwml_firmware_sim|uwml_can|socketcan|signal-hook) v'
for target in x86_64-apple-darwin aarch64-apple-darwin x86_64-pc-windows-msvc; do
    tree=$("$CARGO" tree -p uwml_py --target "$target" -e normal,build --prefix none --format '{p}' 2>&1)
    if grep -Eq "$linux_only" <<<"$tree"; then
        echo "check_portable: on $target the extension still depends on:"
        grep -E "$linux_only" <<<"$tree" | sort -u | sed 's/^/  /'
        fail=1
    fi
    # The host (Linux) graph must still have them: the check above would pass vacuously if
    # cargo tree failed to resolve.
done
if ! "$CARGO" tree -p uwml_py -e normal --prefix none --format '{p}' | grep -q '^uwml_rt v'; then
    echo "check_portable: on Linux the extension lacks uwml_rt (is the programs feature on?)"
    fail=1
fi
echo "check_portable: dependency graphs of macOS and Windows targets: no Linux-only crate"

echo "check_portable: cargo check -p uwml_py --no-default-features (the extension without the programs)"
"$CARGO" check -p uwml_py --no-default-features --quiet

for dir in crates/uwml_core/src crates/uwml_sim/src crates/uwml_py/src; do
    if grep -rnE 'libc::|std::os::(unix|linux)|extern "C"' "$dir"; then
        echo "check_portable: OS-specific calls in $dir (above)"
        fail=1
    fi
done
# In uwml_py, a program crate may be named only inside an item whose attribute line just above
# is the Linux-and-feature cfg (the function bodies are short; their closing brace is at column 0).
awk -v gate='#[cfg(all(feature = "programs", target_os = "linux"))]' '
    FNR == 1 { inside = 0; armed = 0 }
    index($0, gate) == 1 { armed = 1; next }
    armed && /^[a-z]/ { armed = 0; if ($0 ~ /[{] *$/) inside = 1; else oneline = 1 }
    /uwml_(vcan|rt|firmware_sim|can)::/ && !inside && !oneline && $0 !~ /^ *[/][/]/ {
        printf "check_portable: %s:%d: a program crate outside the Linux cfg: %s\n", FILENAME, FNR, $0
        bad = 1
    }
    inside && /^}/ { inside = 0 }
    { oneline = 0 }
    END { exit bad }
' crates/uwml_py/src/*.rs || fail=1

if [[ $fail != 0 ]]; then exit 1; fi
echo "check_portable: the simulation API carries no Linux-only code or dependency"
