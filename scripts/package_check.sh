#!/usr/bin/env bash
# make package-check: the package stands on its own. Builds the wheel and the sdist, installs
# each into a fresh virtual environment outside the repository, and from another directory runs
# what a new user would: `uwml demo --lockstep` (default configuration from the package),
# `uwml reproduce` and `uwml compare` (short durations), `uwml config example`, and the
# README's Python snippet. The wheel is first tried without extras (numpy only: the commands
# must say that figures need `uwml[plot]` and still write everything else).
#
# Environment: PYTHON (default python3) creates the venvs; MATURIN (default .venv/bin/maturin)
# builds; PACKAGE_CHECK_KEEP=1 keeps the scratch directory. The sdist's Rust build uses its own
# target directory under target/ so that a rerun compiles only what changed.
set -euo pipefail

ROOT=$(cd "$(dirname "$0")/.." && pwd)
PY=${PYTHON:-python3}
MATURIN=${MATURIN:-$ROOT/.venv/bin/maturin}
WORK=$(mktemp -d "${TMPDIR:-/tmp}/uwml-package-check.XXXXXX")
if [[ "${PACKAGE_CHECK_KEEP:-0}" != 1 ]]; then trap 'rm -rf "$WORK"' EXIT; fi
DIST=$WORK/dist
PIP=(--quiet --disable-pip-version-check --no-input)
t0=$SECONDS

step() { echo "package-check: $*"; }
elapsed() { echo "package-check: $1 took $((SECONDS - $2)) s"; }

cd "$ROOT"
t=$SECONDS
step "maturin build --release (wheel) and maturin sdist -> $DIST"
"$MATURIN" build --release --quiet --out "$DIST" >/dev/null
"$MATURIN" sdist --out "$DIST" >/dev/null 2>&1 || { "$MATURIN" sdist --out "$DIST"; exit 1; }
WHEEL=$(ls "$DIST"/uwml-*.whl)
SDIST=$(ls "$DIST"/uwml-*.tar.gz)
for f in "$WHEEL" "$SDIST"; do
    echo "  $(basename "$f"): $(( $(stat -c %s "$f") / 1024 )) KiB"
done
elapsed "building" "$t"

# What the wheel must carry besides the code.
"$PY" - "$WHEEL" <<'EOF'
import sys, zipfile
names = set(zipfile.ZipFile(sys.argv[1]).namelist())
need = ["uwml/data/demo.toml", "uwml/py.typed", "uwml/_uwml.pyi"]
missing = [n for n in need if n not in names]
lic = [n for n in names if n.endswith(("LICENSE-MIT", "LICENSE-APACHE"))]
if missing or len(lic) != 2:
    sys.exit(f"package-check: the wheel lacks {missing or ''} {'' if len(lic) == 2 else 'licence files'}")
EOF

# A snippet's code block from a Markdown file (the README's "Use from Python").
snippet() {
    "$PY" - "$1" <<'EOF'
import re, sys
text = open(sys.argv[1], encoding="utf-8").read()
m = re.search(r"## Use from Python\n\n```python\n(.*?)```", text, re.S)
sys.exit("no Python snippet in " + sys.argv[1]) if not m else print(m.group(1))
EOF
}
snippet "$ROOT/README.md" > "$WORK/readme_snippet.py"

# smoke VENV LABEL: the user's commands, run from a directory outside the repository.
smoke() {
    local venv=$1 label=$2 run=$WORK/run-$2 t=$SECONDS
    mkdir -p "$run"
    (
        cd "$run"
        export PATH="$venv/bin:$PATH"
        unset VIRTUAL_ENV PYTHONPATH
        step "[$label] uwml --version: $(uwml --version)"
        uwml config example > my.toml
        head -1 my.toml | grep -q '^# A starter configuration'
        step "[$label] uwml demo --lockstep (default configuration from the package)"
        uwml -q demo --lockstep --out demo
        "$venv/bin/python" - <<'EOF'
import json
r = json.load(open("demo/report.json"))
assert r["outcome"] == "completed" and r["faults"] == [], (r["outcome"], r["faults"])
assert r["config"].endswith("uwml/data/demo.toml"), r["config"]
assert r["period_error_us"] is None and r["schema_version"] >= 2
print(f"package-check:   demo: {r['gait_cycles_compared']} gait cycles, true foot error max "
      f"{max(r['foot_error_mm']['max']):.3g} mm")
EOF
        step "[$label] uwml demo --lockstep --config my.toml (uwml config example's output)"
        uwml -q demo --lockstep --duration 1 --config my.toml --out demo-mine
        step "[$label] uwml reproduce --duration 10"
        uwml -q reproduce --duration 10 --out repro
        test -s repro/report.md
        step "[$label] uwml compare --duration 12 --seeds 1"
        uwml -q compare --duration 12 --seeds 1 --out compare
        "$venv/bin/python" - <<'EOF'
import json
d = json.load(open("compare/compare.json"))
assert d["bench_file"]["derived"], "bench_file.derived is null: the compiled-in bench was not read"
assert d["bench_file"]["derived"]["joint_torque_limit_nm"] > 0
assert len(d["figures"]) == 3, d["figures"]
print("package-check:   compare: SMC-ESO at limit",
      [round(x, 3) for x in d["torque_diagnostics"]["SMC-ESO"]["saturated_fraction"]])
EOF
        step "[$label] the README's Python snippet"
        python "$WORK/readme_snippet.py" > snippet.out
        test -s snippet.out
    )
    elapsed "[$label] smoke run" "$t"
}

# 1. The wheel, numpy only: works, and says the figures need the [plot] extra.
t=$SECONDS
step "[wheel] $PY -m venv + pip install $(basename "$WHEEL") (no extras)"
"$PY" -m venv "$WORK/venv-wheel"
"$WORK/venv-wheel/bin/python" -m pip install "${PIP[@]}" "$WHEEL"
(
    cd "$WORK" && mkdir -p bare && cd bare
    "$WORK/venv-wheel/bin/uwml" reproduce --duration 2.5 --no-progress --out repro 2> err.txt
    grep -q 'uwml\[plot\]' err.txt || { cat err.txt; echo "package-check: no hint at uwml[plot]"; exit 1; }
    test -s repro/report.md
)
step "[wheel] pip install uwml[plot]"
"$WORK/venv-wheel/bin/python" -m pip install "${PIP[@]}" "$WHEEL[plot]"
elapsed "[wheel] installing" "$t"
smoke "$WORK/venv-wheel" wheel

# 2. The sdist: pip builds it from source (maturin from the package index, the Rust crates
# from crates.io's cache) in a fresh venv.
t=$SECONDS
step "[sdist] $PY -m venv + pip install $(basename "$SDIST")[plot] (builds the extension)"
"$PY" -m venv "$WORK/venv-sdist"
CARGO_TARGET_DIR="$ROOT/target/package-check" \
    "$WORK/venv-sdist/bin/python" -m pip install "${PIP[@]}" "$SDIST[plot]"
elapsed "[sdist] building and installing" "$t"
smoke "$WORK/venv-sdist" sdist

echo "package-check: wheel and sdist install and run outside the repository ($((SECONDS - t0)) s)"
