#!/usr/bin/env bash
# The library crates package on their own (`cargo package --workspace --exclude uwml_py`; the
# fuzz harness uwml_fuzz is publish = false and excluded too):
# metadata complete, versions on the path dependencies, every file a crate compiles in inside
# the crate. Fast by default: `cargo package --no-verify` (metadata and file lists) plus a check
# that no include_str!/include_bytes! reaches outside its crate, which is what breaks the
# packaged build. VERIFY=1 also builds every packaged crate from its .crate file (minutes).
set -euo pipefail
cd "$(dirname "$0")/.."
CARGO=${CARGO:-cargo}
fail=0
# include_str!("…") paths resolve against the file that holds them; they must stay in the crate.
while IFS= read -r hit; do
    file=${hit%%:*}
    rel=$(sed -E 's/.*include_(str|bytes)!\("([^"]+)"\).*/\2/' <<<"${hit#*:}")
    crate=$(d=$(dirname "$file"); while [[ ! -f "$d/Cargo.toml" ]]; do d=$(dirname "$d"); done; echo "$d")
    target=$(realpath -m "$(dirname "$file")/$rel")
    case "$target" in
        "$(realpath "$crate")"/*) ;;
        *) echo "check_crates_package: $file compiles in $rel, outside its crate $crate"; fail=1 ;;
    esac
done < <(grep -rnoE 'include_(str|bytes)!\("[^"]+"\)' crates/*/src firmware_sim/src \
    | grep -vE '^[^:]*/tests(\.rs|/)' | sed -E 's/^([^:]+):[0-9]+:/\1:/')
# (Unit-test files, `src/**/tests.rs`, are skipped: the packaged build does not compile them.)
[[ $fail == 0 ]] || exit 1
if [[ "${VERIFY:-0}" == 1 ]]; then
    "$CARGO" package --workspace --exclude uwml_py --exclude uwml_fuzz --allow-dirty --quiet
else
    "$CARGO" package --workspace --exclude uwml_py --exclude uwml_fuzz --allow-dirty --no-verify --quiet
fi
echo "check_crates_package: the library crates package (files inside the crates, metadata complete)"
