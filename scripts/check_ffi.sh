#!/usr/bin/env bash
# Everything the C ABI (crates/uwml_ffi) needs in `make test`:
#  1. the checked-in header is what cbindgen (pinned) generates now;
#  2. the header compiles as C99 and C++11 with warnings as errors;
#  3. C harnesses: the paper-sim closed loop through the ABI, the bit-for-bit replay of recorded
#     Rust runs (10^5 steps per case), the FB_UwmlAstSmcEso behaviour model, a short 1 kHz
#     cyclic task, the C++11 program, and a link against the shared library;
#  4. the freestanding build (default features off, panic = "abort"): its undefined symbols
#     (nm) and a link of it into an image without libc, start files or libm;
#  5. the IEC 61131-3 sources parse (blark, a TwinCAT Structured Text parser from PyPI).
# Long measurements (WCET, ABI-vs-Rust timing) are `make -C crates/uwml_ffi bench`, not here.
set -euo pipefail
cd "$(dirname "$0")/.."
ffi=crates/uwml_ffi
out=target/ffi
mkdir -p "$out"
CBINDGEN_VERSION=0.29.4
BLARK_VERSION=0.8.3
CFLAGS=(-std=c99 -Wall -Wextra -Werror -pedantic -O2 -I"$ffi/include")
CXXFLAGS=(-std=c++11 -Wall -Wextra -Werror -O2 -I"$ffi/include")
LIBS=(-lm -lpthread -ldl)

# 1. header staleness
cbindgen=$(command -v cbindgen || echo "${CARGO_HOME:-$HOME/.cargo}/bin/cbindgen")
if ! "$cbindgen" --version 2>/dev/null | grep -qx "cbindgen $CBINDGEN_VERSION"; then
  echo "check_ffi: installing cbindgen $CBINDGEN_VERSION"
  # --debug: a tool run once per check needs no optimised build, and compiles in far less time.
  cargo install --quiet --locked --debug cbindgen --version "$CBINDGEN_VERSION"
  cbindgen="${CARGO_HOME:-$HOME/.cargo}/bin/cbindgen"
fi
(cd "$ffi" && "$cbindgen" --quiet --config cbindgen.toml --crate uwml_ffi --output "../../$out/uwml.h.fresh")
if ! diff -u "$ffi/include/uwml.h" "$out/uwml.h.fresh"; then
  echo "check_ffi: $ffi/include/uwml.h is stale: regenerate it with" >&2
  echo "  (cd $ffi && cbindgen --config cbindgen.toml --crate uwml_ffi --output include/uwml.h)" >&2
  exit 1
fi
# Every identifier the header declares (macros, struct tags, typedef names, functions) carries
# a uwml prefix; comments are stripped first.
bad=$(python3 - "$ffi/include/uwml.h" <<'PY'
import re, sys
src = re.sub(r"/\*.*?\*/|//[^\n]*", "", open(sys.argv[1]).read(), flags=re.S)
names = set(re.findall(r"#define\s+(\w+)", src)) | set(re.findall(r"\bstruct\s+(\w+)", src))
names |= set(re.findall(r"}\s*(\w+)\s*;", src)) | set(re.findall(r"\b(\w+)\s*\(", src))
ok = ("uwml_", "Uwml", "UWML_")
print(" ".join(sorted(n for n in names if not n.startswith(ok) and n not in ("UWML_H",))))
PY
)
if [ -n "$bad" ]; then echo "check_ffi: header identifiers without the uwml prefix: $bad" >&2; exit 1; fi
# ASCII only: MSVC (TwinCAT C++ modules) warns on non-ASCII source under non-UTF-8 code pages.
if LC_ALL=C grep -nP '[^\x00-\x7F]' "$ffi/include/uwml.h" | head -3 | grep .; then
  echo "check_ffi: non-ASCII characters in the header (from the Rust doc comments)" >&2; exit 1
fi
echo "check_ffi: header current (cbindgen $CBINDGEN_VERSION), every exported identifier prefixed"

# 2.-3. build, compile, run
cargo build --quiet --release -p uwml_ffi
lib=target/release/libuwml_ffi.a
printf '#include "uwml.h"\nint main(void) { return uwml_abi_version() == UWML_ABI_VERSION ? 0 : 1; }\n' > "$out/header_only.c"
cc "${CFLAGS[@]}" "$out/header_only.c" "$lib" "${LIBS[@]}" -o "$out/header_only"
"$out/header_only"
for prog in paper_sim replay fb_test cyclic_task; do
  cc "${CFLAGS[@]}" "$ffi/c/$prog.c" "$lib" "${LIBS[@]}" -o "$out/$prog"
done
c++ "${CXXFLAGS[@]}" "$ffi/c/header_check.cpp" "$lib" "${LIBS[@]}" -o "$out/header_check"
c++ "${CXXFLAGS[@]}" "$ffi/c/header_check.cpp" -Ltarget/release -luwml_ffi "${LIBS[@]}" -o "$out/header_check_so"
echo "check_ffi: uwml.h compiles with cc ${CFLAGS[*]:0:5} and c++ ${CXXFLAGS[*]:0:4}"
"$out/header_check"
LD_LIBRARY_PATH=target/release "$out/header_check_so" | sed 's/^/(shared library) /'
"$out/paper_sim"
"$out/fb_test"
"$out/cyclic_task" 200
cargo run --quiet --release -p uwml_ffi --example record -- "$out/replay_data" 100000 >/dev/null
"$out/replay" "$out"/replay_data/*.bin

# Short WCET check (the full table is crates/uwml_ffi/bench.sh): instructions of one ASTSMC-ESO
# step on its worst enumerated path, callgrind differencing 100 and 200 steps. Reported only.
if command -v valgrind >/dev/null; then
  cargo build --quiet --release -p uwml_ffi --example wcet
  ic() { valgrind --tool=callgrind --callgrind-out-file=/dev/null --toggle-collect=uwml_astsmc_eso_step \
    target/release/examples/wcet count astsmc_eso limit_inactive "$1" 2>&1 >/dev/null | awk '/Collected/ {print $4}'; }
  a=$(ic 100); b=$(ic 200)
  echo "check_ffi: ASTSMC-ESO step, path limit_inactive: $(( (b - a) / 100 )) instructions (callgrind)"
else
  echo "check_ffi: valgrind not installed: instruction count skipped"
fi

# 4. freestanding
CARGO_TARGET_DIR=target/ffi_freestanding cargo build --quiet --release -p uwml_ffi \
  --no-default-features --config 'profile.release.panic="abort"'
fs=target/ffi_freestanding/release
needed=$(nm -D --undefined-only "$fs/libuwml_ffi.so" | awk '$1 == "U" {print $2}' | sort -u | tr '\n' ' ')
echo "check_ffi: freestanding build (no std, panic=abort): external symbols needed: ${needed:-none}"
for s in $needed; do
  case "$s" in memcpy|memset|memmove|memcmp|bcmp) ;; *) echo "check_ffi: unexpected external symbol $s" >&2; exit 1 ;; esac
done
cc "${CFLAGS[@]}" -ffreestanding -fno-builtin -nostdlib -static "$ffi/c/freestanding_start.c" \
  "$fs/libuwml_ffi.a" -Wl,--gc-sections -o "$out/freestanding"
calls=$(objdump -d --no-show-raw-insn "$out/freestanding" | grep -cE '(call|jmp)[^<]*<_?[A-Za-z0-9_]*core[0-9a-z_]*panicking' || true)
echo "check_ffi: freestanding image links with -nostdlib given only memcpy/memset ($(size "$out/freestanding" | awk 'NR==2 {print $1" B text"}')); calls into core::panicking: $calls"

# 5. IEC 61131-3
py=.venv/bin/python
[ -x "$py" ] || python3 -m venv .venv
if ! "$py" -c "import blark, sys; sys.exit(blark.__version__ != '$BLARK_VERSION')" 2>/dev/null; then
  "$py" -m pip install -q --disable-pip-version-check "blark==$BLARK_VERSION"
fi
for f in "$ffi"/st/*.st; do
  if ! "$py" -m blark parse "$f" >"$out/blark.log" 2>&1; then cat "$out/blark.log" >&2; exit 1; fi
done
echo "check_ffi: $(ls "$ffi"/st/*.st | wc -l) Structured Text files parse (blark $BLARK_VERSION)"
python3 "$ffi/st/check_mirror.py" "$ffi/include/uwml.h" "$ffi/st/UwmlTypes.st"
echo "check_ffi: all green"
