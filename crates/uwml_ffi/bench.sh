#!/usr/bin/env bash
# The ABI step's execution-time figures for BENCH.md (about 1-2 minutes; not part of `make test`):
#  - instructions per step on each branch path: callgrind counting only inside uwml_<ctrl>_step
#    (--toggle-collect), two runs of N1 and N2 steps from the same prepared state, differenced
#    so nothing outside the per-step cost remains;
#  - the mean over random valid states (the same differencing over random states);
#  - wall-clock distribution over 10^6 random valid states per controller, and the ABI vs Rust
#    step time on the paper-sim inputs (median of alternating batches in one run).
# Usage: crates/uwml_ffi/bench.sh [N_TIMING]   (default 1000000)
set -euo pipefail
cd "$(dirname "$0")/../.."
cargo build --quiet --release -p uwml_ffi --example wcet
bin=target/release/examples/wcet
n1=1000; n2=2000
icount_fn() { # function-pattern args...
  local fn=$1; shift
  valgrind --tool=callgrind --callgrind-out-file=/dev/null --toggle-collect="$fn" \
    "$bin" "$@" 2>&1 >/dev/null | awk '/Collected/ {print $4}'
}
icount() { local ctrl=$1; shift; icount_fn "uwml_${ctrl}_step" "$@"; }
echo "| controller | path | instructions per step | forced by |"
echo "|---|---|---|---|"
while IFS=$'\t' read -r ctrl path desc; do
  a=$(icount "$ctrl" count "$ctrl" "$path" $n1); b=$(icount "$ctrl" count "$ctrl" "$path" $n2)
  echo "| $ctrl | $path | $(( (b - a) / (n2 - n1) )) | $desc |"
done < <("$bin" paths)
echo
echo "| controller | mean instructions per step over random valid states (20000 states) |"
echo "|---|---|"
for ctrl in astsmc_eso smc_eso smc afsmc; do
  a=$(icount "$ctrl" random "$ctrl" 20000); b=$(icount "$ctrl" random "$ctrl" 40000)
  echo "| $ctrl | $(( (b - a) / 20000 )) |"
done
echo
a=$(icount_fn '*rust_step*' count_rust $n1); b=$(icount_fn '*rust_step*' count_rust $n2)
r=$(( (b - a) / (n2 - n1) ))
a=$(icount astsmc_eso count astsmc_eso gain_falling $n1); b=$(icount astsmc_eso count astsmc_eso gain_falling $n2)
f=$(( (b - a) / (n2 - n1) ))
echo "ASTSMC-ESO, path gain_falling: Rust step (AstSmcEso<RigidLeg>::step_into in a non-inlined fn) $r instructions, ABI step $f instructions, ratio $(python3 -c "print(f'{$f/$r:.3f}')")"
echo
"$bin" timing "${1:-1000000}"
