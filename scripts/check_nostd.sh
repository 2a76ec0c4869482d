#!/usr/bin/env bash
# Host-side proof that uwml_core and uwml_canopen (with uwml_can_core under it) are no_std and
# use no alloc (bare-metal targets cannot be installed offline here): for each, (1) link it into
# a freestanding #![no_std] #![no_main] binary with no libc start files and no allocator; (2)
# check the dependency graph with default features off has no std/alloc feature path; (3) check
# the sources outside unit tests do not name alloc (a `std::` path would not build without std).
set -euo pipefail
cd "$(dirname "$0")/.."

# check CRATE DIR SRC_DIRS...: DIR holds the freestanding binary's manifest.
check() {
  local crate=$1 dir=$2
  shift 2
  CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-target}/nostd_check" cargo rustc --quiet --release \
    --manifest-path "$dir/Cargo.toml" -- -C link-arg=-nostartfiles -C link-arg=-nostdlib
  local tree
  tree=$(cargo tree --manifest-path "$dir/Cargo.toml" -e features --prefix none)
  if grep -Eq 'feature "(std|alloc)"' <<<"$tree"; then
    echo "$crate pulls in std/alloc with default features off:" >&2
    grep -E 'feature "(std|alloc)"' <<<"$tree" >&2
    exit 1
  fi
  # Built without std, a `std::` path would not compile; `alloc` could (with `extern crate`),
  # so the sources must not name it (or pull std in by hand) outside comments. Unit-test
  # modules (from a file's `#[cfg(test)]` on) run on the host with std and are not checked.
  local hits
  hits=$(find "$@" -name '*.rs' -print0 | xargs -0 awk '
    FNR == 1 { skip = 0 }
    /^#\[cfg\(test\)\]/ { skip = 1 }
    !skip { print FILENAME ":" FNR ":" $0 }' \
    | grep -E 'extern crate (alloc|std)|alloc::' | grep -vE '^[^:]+:[0-9]+:\s*//' || true)
  if [ -n "$hits" ]; then
    echo "$hits" >&2
    echo "$crate source mentions alloc/std outside the std feature" >&2
    exit 1
  fi
  echo "no_std check: $crate links into a freestanding no_std binary; no std/alloc features"
}

check uwml_core crates/uwml_core/nostd_check crates/uwml_core/src
check uwml_canopen crates/uwml_canopen/nostd_check crates/uwml_canopen/src crates/uwml_can_core/src
