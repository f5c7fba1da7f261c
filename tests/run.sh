#!/usr/bin/env bash
# The whole test suite, as CI runs it (and as README.md tells a new user to run it):
#   1. every FMU built in release mode and packaged by build-fmu (into target/fmu),
#   2. Rust: lints (clippy; the deny-level lints forbid panics in library code) and tests (the
#      master's importer tests load the FMUs built in 1),
#   3. the Python venv (.venv) from the pinned tests/requirements.txt, with fmpy, and the Dask
#      sweep package python/hev_sweep with its pinned requirements,
#   4. the C ABI check compiled against the standard's fmi2Functions.h, on every FMU,
#   5. the fmpy-driven test suite (pytest).
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)

echo "== 1. build-fmu: all FMUs in release mode, and the hev master"
cargo run --release --quiet -p build-fmu
cargo build --release --quiet -p hev-master

echo "== 2. Rust: clippy and tests"
cargo clippy --workspace --all-targets --quiet
cargo test --workspace --quiet

echo "== 3. Python venv with fmpy (.venv)"
if [ ! -x .venv/bin/python ]; then
    python3 -m venv .venv
fi
.venv/bin/python -m pip install --quiet --disable-pip-version-check -r tests/requirements.txt
# the Dask sweep package (python/hev_sweep) with its pinned requirements
.venv/bin/python -m pip install --quiet --disable-pip-version-check -r python/hev_sweep/requirements.txt ./python/hev_sweep

echo "== 4. C ABI check against fmi2Functions.h"
FMI2_HEADERS=$(.venv/bin/python -c "import fmpy, os; print(os.path.join(os.path.dirname(fmpy.__file__), 'c-code'))")
mkdir -p target/c
gcc -std=c99 -D_XOPEN_SOURCE=700 -Wall -Wextra -Werror -I "$FMI2_HEADERS" \
    tests/c/fmi2_lifecycle.c -ldl -lm -o target/c/fmi2_lifecycle
for fmu in target/fmu/*.fmu; do
    name=$(basename "$fmu" .fmu)
    dir="$ROOT/target/c/unzipped/$name"
    rm -rf "$dir" && mkdir -p "$dir"
    .venv/bin/python -c "import zipfile, sys; zipfile.ZipFile(sys.argv[1]).extractall(sys.argv[2])" "$fmu" "$dir"
    guid=$(.venv/bin/python -c "from fmpy import read_model_description as r; import sys; print(r(sys.argv[1]).guid)" "$fmu")
    echo "-- $name"
    target/c/fmi2_lifecycle "$dir" "$name" "$guid" > "target/c/$name.log" || { cat "target/c/$name.log"; exit 1; }
    tail -n 1 "target/c/$name.log"
done

echo "== 5. fmpy test suite"
.venv/bin/python -m pytest tests/python -q -p no:cacheprovider
