#!/usr/bin/env bash
# Build the Pinocchio C++ baseline header-only against the headers PyPI's `pin` (and
# `cmeel-eigen`, `cmeel-boost`) ship in the project's .venv. -O3 only, like our release profile
# (no -march=native on either side); -DNDEBUG so Eigen's asserts are off as Rust's debug
# assertions are in release. The BOOST_* defines are the ones Pinocchio's CMake config exports.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/.." && pwd)"
py="${PYTHON:-$root/.venv/bin/python}"
site="$("$py" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')"
prefix="$site/cmeel.prefix"
if [ ! -d "$prefix/include/eigen3" ]; then
  echo "build_pinocchio.sh: $prefix/include/eigen3 missing: pip install -r bench/requirements.txt" >&2
  exit 1
fi
out="${1:-$root/target/bench/pinocchio_leg}"
mkdir -p "$(dirname "$out")"
CXX="${CXX:-g++}"
set -x
"$CXX" -std=c++17 -O3 -DNDEBUG \
  -DBOOST_MPL_LIMIT_LIST_SIZE=30 -DBOOST_MPL_LIMIT_VECTOR_SIZE=30 \
  -DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS -DBOOST_FUSION_INVOKE_MAX_ARITY=12 \
  -I"$prefix/include" -I"$prefix/include/eigen3" \
  "$here/cpp/pinocchio_leg.cpp" -o "$out"
