"""Check that the Structured Text mirror (UwmlTypes.st) matches the C header (uwml.h): every
constant the ST declares has the header's value, the state's word count is the header's, and the
STRUCTs have the header's fields in the header's order with the same element counts and sizes.
Run by scripts/check_ffi.sh: python3 check_mirror.py uwml.h UwmlTypes.st"""
import re
import sys

header, st = (open(p).read() for p in sys.argv[1:3])
c = re.sub(r"/\*.*?\*/|//[^\n]*", "", header, flags=re.S)
s = re.sub(r"\(\*.*?\*\)", "", st, flags=re.S)
defines = {m[0]: m[1] for m in re.findall(r"#define\s+(\w+)\s+(\S+)", c)}
errors = []

for name, value in re.findall(r"(UWML_\w+)\s*:\s*\w+\s*:=\s*(\d+)\s*;", s):
    if name not in defines:
        errors.append(f"{name} is not in the header")
    elif defines[name] != value:
        errors.append(f"{name} = {value} in ST, {defines[name]} in the header")

C_SIZE = {"double": 8, "uint8_t": 1, "uint32_t": 4, "int32_t": 4, "uint64_t": 8}
ST_SIZE = {"LREAL": 8, "USINT": 1, "BYTE": 1, "UDINT": 4, "DINT": 4, "ULINT": 8}


def c_fields(name):
    body = re.search(r"typedef struct %s \{(.*?)\} %s;" % (name, name), c, re.S).group(1)
    out = []
    for typ, field, dims in re.findall(r"(\w+)\s+(\w+)((?:\[\w+\])*);", body):
        n = 1
        for d in re.findall(r"\[(\w+)\]", dims):
            n *= int(defines.get(d, d))
        out.append((field, C_SIZE[typ], n))
    return out


def st_fields(name):
    body = re.search(r"TYPE %s :\s*STRUCT(.*?)END_STRUCT" % name, s, re.S).group(1)
    out = []
    for field, typ in re.findall(r"(\w+)\s*:\s*([^;]+);", body):
        n = 1
        for lo, hi in re.findall(r"(\d+)\.\.(\d+)", typ):
            n *= int(hi) - int(lo) + 1
        out.append((field, ST_SIZE[typ.split()[-1]], n))
    return out


for struct in ("UwmlAstSmcEsoParams", "UwmlDiagnostics", "UwmlAstSmcEso"):
    if not c_fields(struct) or c_fields(struct) != st_fields(struct):
        errors.append(f"{struct}: header {c_fields(struct)} != ST {st_fields(struct)}")

if errors:
    print("\n".join("check_mirror: " + e for e in errors), file=sys.stderr)
    sys.exit(1)
print("check_mirror: UwmlTypes.st matches uwml.h (constants, state size, struct layouts)")
