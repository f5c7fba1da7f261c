#!/usr/bin/env bash
# The whole test suite, as CI runs it (and as README.md tells a new user to run it):
#   1. every FMU built in release mode and packaged by build-fmu, FMI 2.0 and 3.0 (into
#      target/fmu and target/fmu3),
#   2. Rust: lints (clippy; the deny-level lints forbid panics in library code), the API docs
#      (cargo doc, a warning an error: a broken intra-doc link, an unclosed tag) and tests (the
#      master's importer tests load the FMUs built in 1),
#   3. the Python venv (.venv) from the pinned tests/requirements.txt, with fmpy, and the Dask
#      sweep package python/hev_sweep with its pinned requirements,
#   4. the book (docs/, mkdocs.yml) built by MkDocs into target/book, a warning an error (a
#      broken link between pages or to an anchor fails it), then tests/docs/check_docs.py:
#      the links and anchors of README.md and docs/ as GitHub names headings, every shell
#      block of README.md and docs/ run unless tagged `<!-- not run: REASON -->` (the quick
#      start's uses the FMUs of 1), the book's nested lists indented by 4,
#   5. the C ABI check compiled against the standard's fmi2Functions.h, on every FMU, under
#      valgrind (tests/c/check.sh),
#   6. the fmpy-driven test suite (pytest).
set -euo pipefail
cd "$(dirname "$0")/.."

echo "== 1. build-fmu: all FMUs in release mode, and the hev master"
cargo run --release --quiet -p build-fmu -- --fmi both
cargo build --release --quiet -p hev-master

echo "== 2. Rust: clippy and tests"
cargo clippy --workspace --all-targets --quiet
RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps --quiet
cargo test --workspace --quiet

echo "== 3. Python venv with fmpy (.venv)"
if [ ! -x .venv/bin/python ]; then
    python3 -m venv .venv
fi
.venv/bin/python -m pip install --quiet --disable-pip-version-check -r tests/requirements.txt
# the Dask sweep package (python/hev_sweep) with its pinned requirements
.venv/bin/python -m pip install --quiet --disable-pip-version-check -r python/hev_sweep/requirements.txt ./python/hev_sweep

echo "== 4. The book: mkdocs build --strict (into target/book), its links and shell blocks"
.venv/bin/python -m mkdocs build --strict --quiet
.venv/bin/python tests/docs/check_docs.py

echo "== 5. C ABI check against fmi2Functions.h, under valgrind"
bash tests/c/check.sh

echo "== 6. fmpy test suite"
.venv/bin/python -m pytest tests/python -q -p no:cacheprovider
