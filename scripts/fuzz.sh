#!/usr/bin/env bash
# Coverage-guided fuzzing of every target in crates/uwml_fuzz with cargo-fuzz (libFuzzer), one
# target at a time in one process (no -jobs: the machine is shared), on the stable toolchain with RUSTC_BOOTSTRAP=1.
#
#   scripts/fuzz.sh             FUZZ_RUNS executions per target (default 10^6), then the corpus
#                               is minimised (-set_cover_merge=1, edges) into fuzz/corpus/TARGET; prints a table
#   scripts/fuzz.sh --smoke     a few seconds per target (FUZZ_SMOKE_S, default 1), corpus untouched;
#                               skipped with the reason when cargo-fuzz is not installed
#   FUZZ_TARGETS="socketcand eds" restricts the targets; FUZZ_TABLE=FILE also writes the table.
#
# Build flags: -O (release) -a (debug assertions and overflow checks on) -s none (no sanitizer:
# the crates forbid unsafe code, so ASan would only halve the speed). Limits: -timeout=1 (a hang
# of more than 1 s is a failure), -rss_limit_mb=512, -max_len per target (below). A crash leaves
# its input in fuzz/artifacts/TARGET/ and stops the script (exit 1).
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
export PATH="$ROOT/.tools/bin:$PATH"
export RUSTC_BOOTSTRAP=1
MODE=long
[[ "${1:-}" == "--smoke" ]] && MODE=smoke
RUNS=${FUZZ_RUNS:-1000000}
SMOKE_S=${FUZZ_SMOKE_S:-1}
if ! command -v cargo-fuzz >/dev/null 2>&1; then
    if [[ $MODE == smoke ]]; then
        echo "fuzz smoke: skipped, cargo-fuzz not installed (make fuzz-tools installs it into .tools;"
        echo "            the corpora are still replayed on stable by cargo test -p uwml_fuzz)"
        exit 0
    fi
    echo "fuzz: cargo-fuzz not installed; run make fuzz-tools (cargo install cargo-fuzz --root .tools)" >&2
    exit 1
fi
TARGETS=${FUZZ_TARGETS:-$(sed -nE 's/^    \("([a-z_0-9]+)", [a-z_0-9]+\),$/\1/p' crates/uwml_fuzz/src/lib.rs)}
FLAGS=(-O -a -s none)
max_len() {
    case $1 in
        # Up to ~50 frames: every handler path is a few frames deep, and a drive or master
        # step per frame makes longer inputs slow without adding coverage.
        drive_frames|master_frames|sdo_client) echo 160 ;;
        # One EDS section is a few hundred bytes; the whole file (25 kB) is a seed, replayed
        # by cargo test, but mutating it whole runs at a few hundred inputs per second.
        rt_config|canopen_config|gains|scenario_file|bench_file|twin_file|fault_file|eds) echo 8192 ;;
        *) echo 4096 ;;
    esac
}
echo "fuzz: building the targets (cargo fuzz build ${FLAGS[*]})"
(cd fuzz && cargo fuzz build "${FLAGS[@]}" 2>&1 | grep -vE '^\s+(Compiling|Finished)' || true)
BIN=$ROOT/fuzz/target/x86_64-unknown-linux-gnu/release
table=$(mktemp)
printf '| target | execs | exec/s | cov | ft | corpus (files / bytes) | peak RSS [MB] | crashes | time [s] |\n|---|---|---|---|---|---|---|---|---|\n' >"$table"
for t in $TARGETS; do
    corpus=fuzz/corpus/$t
    mkdir -p "$corpus" "fuzz/artifacts/$t"
    log=$(mktemp)
    args=(-timeout=1 -rss_limit_mb=512 -max_len="$(max_len "$t")" -print_final_stats=1
          -artifact_prefix="fuzz/artifacts/$t/")
    if [[ $MODE == smoke ]]; then
        # A scratch copy: the smoke run must not grow the committed corpus.
        scratch=$(mktemp -d)
        cp "$corpus"/* "$scratch"/
        start=$(date +%s.%N)
        if ! "$BIN/$t" "${args[@]}" -max_total_time="$SMOKE_S" "$scratch" >"$log" 2>&1; then
            cat "$log" >&2; echo "fuzz smoke: $t FAILED (input in fuzz/artifacts/$t/)" >&2; exit 1
        fi
        rm -rf "$scratch"
    else
        echo "fuzz: $t, $RUNS runs"
        start=$(date +%s.%N)
        set +e
        "$BIN/$t" "${args[@]}" -runs="$RUNS" "$corpus" "fuzz/seeds/$t" 2>&1 | tee "$log" \
            | grep --line-buffered -E 'pulse|DONE|INITED' >&2
        rc=${PIPESTATUS[0]}
        set -e
        # libFuzzer's own verdicts (not the word "timeout", which its dictionary of the
        # configuration keys contains).
        if [[ $rc != 0 ]] || grep -qE '^SUMMARY: libFuzzer|ALARM: working on the last Unit' "$log"; then
            cat "$log" >&2; echo "fuzz: $t FAILED (input in fuzz/artifacts/$t/)" >&2; exit 1
        fi
    fi
    secs=$(echo "$(date +%s.%N) - $start" | bc)
    line=$(grep -E '^#[0-9]+\s+DONE' "$log" | tail -1 || true)
    execs=$(sed -nE 's/^stat::number_of_executed_units: *([0-9]+)/\1/p' "$log")
    eps=$(echo "${execs:-0} / ($secs + 0.001)" | bc)
    rss=$(sed -nE 's/^stat::peak_rss_mb: *([0-9]+)/\1/p' "$log")
    cov=$(sed -nE 's/.* cov: ([0-9]+) .*/\1/p' <<<"$line")
    ft=$(sed -nE 's/.* ft: ([0-9]+) .*/\1/p' <<<"$line")
    if [[ $MODE == long ]]; then
        # Keep the smallest set of inputs that covers the same edges (-use_counters=0: hit
        # counts would keep thousands of TOML inputs; edges keep a few hundred at most).
        merged=$(mktemp -d)
        "$BIN/$t" -set_cover_merge=1 -use_counters=0 -timeout=1 -rss_limit_mb=512 -max_len="$(max_len "$t")" \
            "$merged" "$corpus" "fuzz/seeds/$t" >/dev/null 2>&1
        rm -rf "$corpus"; mkdir -p "$corpus"; cp "$merged"/* "$corpus"/; rm -rf "$merged"
    fi
    files=$(find "$corpus" -type f | wc -l)
    bytes=$(find "$corpus" -type f -exec cat {} + | wc -c)
    printf '| %s | %s | %s | %s | %s | %s / %s | %s | 0 | %.0f |\n' "$t" "$execs" "$eps" "$cov" "$ft" \
        "$files" "$bytes" "$rss" "$secs" >>"$table"
    rm -f "$log"
done
echo
cat "$table"
[[ -n "${FUZZ_TABLE:-}" ]] && cp "$table" "$FUZZ_TABLE"
rm -f "$table"
