# uwml — the two commands: `make demo` (the main job) and `make test`. Both set up everything on a
# fresh machine: the Rust build and a .venv at the repo root with uwml installed by maturin.
SHELL := /bin/bash
.SHELLFLAGS := -eu -o pipefail -c
VENV := .venv
PY := $(VENV)/bin/python
export VIRTUAL_ENV := $(abspath $(VENV))
export PATH := $(abspath $(VENV))/bin:$(PATH)
CARGO ?= cargo
# Every Python test gets a hard time limit, so a hung subprocess fails the run instead of stalling CI.
PYTEST_ARGS ?= --timeout=600

.PHONY: all venv dev test rust-test lint lint-rust lint-py py-test stubtest nostd portable crates-package ffi ffi-bench twin-eval twin-check calibrate twin-compare api-docs package-check tune-full ray-bench demo bench fmt clean demo-study fuzz fuzz-smoke fuzz-tools soak

all: test

# The Python environment: created once, refreshed when the requirements change.
$(VENV)/.deps: requirements-dev.txt
	@test -x $(PY) || python3 -m venv $(VENV)
	$(PY) -m pip install -q --disable-pip-version-check -r requirements-dev.txt
	@touch $@

venv: $(VENV)/.deps

# Build the extension (release) into the venv, and the Rust programs. flock serialises parallel builds.
dev: venv
	flock $(VENV)/.build.lock maturin develop --release --quiet

rust-test:
	$(CARGO) test --workspace --quiet --no-fail-fast

# Python sources checked by ruff and mypy: the package, the tests, the benchmark scripts.
PY_SRC := python tests bench

# rustfmt and clippy (warnings are errors; the workspace's lint table in Cargo.toml says which
# lints are allowed and why), rustdoc with warnings as errors (broken intra-doc links, units
# in brackets read as links), and the Python side: ruff (lint + format) and mypy (strict on the
# package, every body type-checked in tests and bench; pyproject.toml says how). Skipped with a
# note where the toolchain lacks the components.
lint: venv lint-rust lint-py

lint-rust:
	@if $(CARGO) fmt --version >/dev/null 2>&1; then echo "cargo fmt --all --check"; $(CARGO) fmt --all --check; \
	 else echo "make lint: rustfmt not installed, format check skipped"; fi
	@if $(CARGO) clippy --version >/dev/null 2>&1; then echo "cargo clippy --workspace --all-targets -- -D warnings"; \
	 $(CARGO) clippy --workspace --all-targets --quiet -- -D warnings; \
	 else echo "make lint: clippy not installed, lint skipped"; fi
	@echo 'RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps'
	RUSTDOCFLAGS="-D warnings" $(CARGO) doc --workspace --no-deps --quiet

lint-py: venv
	@echo "ruff check $(PY_SRC)"
	@$(VENV)/bin/ruff check --quiet $(PY_SRC)
	@echo "ruff format --check $(PY_SRC)"
	@$(VENV)/bin/ruff format --check --quiet $(PY_SRC)
	@echo "mypy python/uwml; mypy tests; mypy bench"
	@$(VENV)/bin/mypy python/uwml
	@$(VENV)/bin/mypy tests
	@$(VENV)/bin/mypy bench

nostd:
	./scripts/check_nostd.sh

# The simulation API carries no Linux-only code or dependency (the real-time parts are behind
# uwml_py's `programs` feature and cfg(target_os = "linux")): scripts/check_portable.sh.
portable:
	./scripts/check_portable.sh

# The library crates package on their own (cargo package --workspace --exclude uwml_py, without
# building each .crate: VERIFY=1 ./scripts/check_crates_package.sh does that, in minutes).
crates-package:
	./scripts/check_crates_package.sh

# The C ABI (crates/uwml_ffi): header staleness against the pinned cbindgen, C99/C++11 compiles,
# the C harnesses and the bit-exact replay, the freestanding build's symbols, the ST parse (blark).
ffi: venv
	./scripts/check_ffi.sh

# Per-path instruction counts, 10^6 random states and ABI-vs-Rust timing (~1 min); writes
# crates/uwml_ffi/BENCH.md. Not part of `make test` (check_ffi.sh runs a short version).
ffi-bench:
	$(MAKE) -C crates/uwml_ffi bench

stubtest: dev
	$(PY) -m mypy.stubtest uwml._uwml --allowlist tests/stubtest-allowlist.txt

py-test: dev
	$(PY) -m pytest -q $(PYTEST_ARGS) tests

test: venv rust-test lint nostd portable crates-package ffi dev twin-check stubtest py-test api-docs package-check fuzz-smoke
	@echo "make test: all green"

# The digital twin (docs/twin.md). Its rollouts run in the Rust program twin_eval; the Python
# commands drive it and run as scripts, without the extension module.
twin-eval:
	$(CARGO) build --release -p uwml_sim --example twin_eval

# The twin's unit tests, its allocation test, the Python side and a one-seed comparison on the
# prior without the ablation (~7 s once built; ~2 min from a cold uwml_sim test build). Part of
# `make test`.
twin-check: venv twin-eval
	$(CARGO) test -p uwml_sim --lib twin
	$(CARGO) test -p uwml_sim --test twin_alloc
	$(PY) -m pytest -q $(PYTEST_ARGS) tests/test_twin.py
	$(PY) python/uwml/commands/twin_compare.py --scenario scenarios/twin.prior.toml --seeds 1 --no-ablation --out out/twin-check

# Fit the twin to Table 7's SMC row; writes scenarios/twin.toml. Needs scipy (installed here, not
# in requirements-dev.txt). Today it exits with status 3: Table 6's SMC is unstable everywhere on
# the prior's ranges, so the stability check stops before the fit, writes its evidence to
# build/twin/calibrate.json and writes no scenarios/twin.toml. Not part of `make test`.
calibrate: venv twin-eval
	$(PY) -m pip install -q --disable-pip-version-check "scipy>=1.10"
	$(PY) python/uwml/commands/calibrate.py --jobs 2

# The three controllers on the calibrated twin beside Table 7, with the ablation. Needs
# scenarios/twin.toml from `make calibrate` (absent while calibrate exits 3). Not part of `make test`.
twin-compare: venv twin-eval
	$(PY) python/uwml/commands/twin_compare.py --scenario scenarios/twin.toml --jobs 2

# The API reference, rendered from the extension's type stubs and docstrings (pdoc, offline):
# out/api/index.html.
api-docs: dev
	$(VENV)/bin/pdoc -o out/api uwml uwml._uwml uwml.fit uwml.report uwml.cli uwml.data

# The package stands on its own: wheel and sdist built, each installed into a fresh venv outside
# the repository, and uwml demo --lockstep, reproduce, compare and the README's snippet run from
# another directory (scripts/package_check.sh says how).
package-check: dev
	MATURIN=$(abspath $(VENV))/bin/maturin ./scripts/package_check.sh

# The repository's configs/demo.toml (the installed package runs its shipped copy by default).
demo: dev
	uwml demo --config configs/demo.toml --out out/demo

# The demo's success rate (docs/deployment.md, section 6): RUNS real-time runs per variant
# (before = TCP, no probe; after = the defaults) on the host as it is and RUNS under one busy loop
# per CPU, alternating the variants; ~17 s per run (RUNS=10: ~12 min). Writes out/demo-study
# (study.md, study.json, one directory per run). Not part of `make test`.
RUNS ?= 10
demo-study: dev
	$(PY) bench/demo_success.py --runs $(RUNS) --config configs/demo.toml --out out/demo-study

# The full tuning study (docs/tuning.md): 200 trials x 16 perturbed runs on the uncertain rig
# scenario, about 7 min on two free cores; writes out/tune-full (best.toml, certificate, plots,
# the study database; the same command resumes an interrupted study). Not part of `make test`,
# which runs a 20 x 4 study in tests/test_tune.py.
tune-full: dev
	$(PY) -m pip install -q --disable-pip-version-check "optuna>=3.4"
	$(PY) -m uwml tune --controller astsmc-eso --scenario scenarios/paper-experiment-uncertain.toml \
	  --trials 200 --perturbations 16 --duration 16 --objective p95 --seed 0 --out out/tune-full

# Scale-out of `uwml tune --ray`: one trial's batch (16 perturbed 16-s rollouts) on the local pool
# (1 and 2 threads) and on local Ray clusters of 1 and 2 one-CPU nodes, medians of 5 batches, the
# ratios and Ray's overhead (~3 min); writes out/ray-scaling. Not part of `make test`, which runs
# the two-node cluster's same-best-trial test.
ray-bench: dev
	$(PY) bench/ray_scaling.py --out out/ray-scaling

# The fault soak (docs/soak.md): a seeded random schedule of lock-step runs of hub + plant +
# runtime, every fault kind >= 20 times, >= 10^6 control cycles in all (~15-30 min on this
# 2-core machine); writes out/soak and docs/data/soak.json + soak.md. Not part of `make test`,
# which runs tests/test_soak.py (each kind once, < 90 s).
SOAK_CYCLES ?= 1000000
SOAK_SEED ?= 1
soak: venv
	$(PY) bench/soak.py --cycles $(SOAK_CYCLES) --seed $(SOAK_SEED) --out out/soak \
	  --json docs/data/soak.json --md docs/data/soak.md

# Benchmarks beside their baselines in one run (~15 min); writes BENCHMARKS.md. Not part of `make test`.
bench: dev
	$(PY) -m pip install -q --disable-pip-version-check -r bench/requirements.txt
	$(PY) bench/run_all.py

# Coverage-guided fuzzing (docs/fuzzing.md). cargo-fuzz is installed once into .tools (about
# 2 min of compile; cached there). `make fuzz`: FUZZ_RUNS (default 10^6) executions per target,
# one target at a time, the corpora minimised into fuzz/corpus, a table at the end; not part of
# `make test`. `make fuzz-smoke` (in `make test`, so CI installs cargo-fuzz into .tools first:
# ~2 min, then ~4 min to build the 15 targets): 1 s of libFuzzer per target on a scratch copy of
# the corpus; scripts/fuzz.sh --smoke run by hand skips with the reason when cargo-fuzz is absent.
# The corpora themselves are replayed on stable by `cargo test -p uwml_fuzz` in rust-test.
CARGO_FUZZ_VERSION := 0.13.2
fuzz-tools: .tools/bin/cargo-fuzz
.tools/bin/cargo-fuzz:
	$(CARGO) install cargo-fuzz --locked --version $(CARGO_FUZZ_VERSION) --root .tools

fuzz: fuzz-tools
	./scripts/fuzz.sh

fuzz-smoke: fuzz-tools
	./scripts/fuzz.sh --smoke

fmt:
	$(CARGO) fmt --all

clean:
	$(CARGO) clean
	rm -rf $(VENV) out
