# `make -C crates/uwml_ffi bench`: the ABI's WCET figures (BENCH.md); `make -C crates/uwml_ffi
# check`: the FFI part of `make test` (scripts/check_ffi.sh).
.PHONY: bench check
bench:
	./bench.sh
check:
	../../scripts/check_ffi.sh
