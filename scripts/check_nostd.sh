#!/usr/bin/env bash
# Host-side proof that uwml_core is no_std and uses no alloc (bare-metal targets cannot be
# installed offline here): (1) link it into a freestanding #![no_std] #![no_main] binary with no
# libc start files and no allocator; (2) check the dependency graph with default features off
# has no std/alloc feature path.
set -euo pipefail
cd "$(dirname "$0")/.."
dir=crates/uwml_core/nostd_check
CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-target}/nostd_check" cargo rustc --quiet --release \
  --manifest-path "$dir/Cargo.toml" -- -C link-arg=-nostartfiles -C link-arg=-nostdlib
tree=$(cargo tree --manifest-path "$dir/Cargo.toml" -e features --prefix none)
if grep -Eq 'feature "(std|alloc)"' <<<"$tree"; then
  echo "uwml_core pulls in std/alloc with default features off:" >&2
  grep -E 'feature "(std|alloc)"' <<<"$tree" >&2
  exit 1
fi
if grep -rnE 'extern crate (alloc|std)|alloc::' crates/uwml_core/src | grep -vE '^[^:]+:[0-9]+:\s*//' ; then
  echo "uwml_core source mentions alloc/std outside the std feature" >&2
  exit 1
fi
echo "no_std check: uwml_core links into a freestanding no_std binary; no std/alloc features"
