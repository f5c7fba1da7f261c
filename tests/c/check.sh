#!/usr/bin/env bash
# The C ABI check (tests/c/fmi2_lifecycle.c) on every FMU in target/fmu: compiled against the
# standard's fmi2Functions.h as fmpy ships it, with the list of the header's functions generated
# from the header itself, and run under valgrind's memcheck: any memory error or any byte
# definitely lost fails the check (so does a failed assertion of the program).
# usage: bash tests/c/check.sh   (from anywhere; needs .venv with fmpy and the FMUs built)
set -euo pipefail
cd "$(dirname "$0")/../.."
ROOT=$(pwd)
PY=.venv/bin/python
command -v valgrind >/dev/null || { echo "valgrind is missing (.ci/run installs it)"; exit 1; }
FMI2_HEADERS=$($PY -c "import fmpy, os; print(os.path.join(os.path.dirname(fmpy.__file__), 'c-code'))")
mkdir -p target/c
$PY tests/python/fmi_header.py fmi2Functions.h > target/c/fmi2_functions.inc
gcc -std=c99 -D_XOPEN_SOURCE=700 -g -Wall -Wextra -Werror -I "$FMI2_HEADERS" -I target/c \
    tests/c/fmi2_lifecycle.c -ldl -lm -o target/c/fmi2_lifecycle
shopt -s nullglob
fmus=(target/fmu/*.fmu)
[ ${#fmus[@]} -gt 0 ] || { echo "no FMU in target/fmu: run cargo run --release -p build-fmu first"; exit 1; }
for fmu in "${fmus[@]}"; do
    name=$(basename "$fmu" .fmu)
    dir="$ROOT/target/c/unzipped/$name"
    rm -rf "$dir" && mkdir -p "$dir"
    $PY -c "import zipfile, sys; zipfile.ZipFile(sys.argv[1]).extractall(sys.argv[2])" "$fmu" "$dir"
    guid=$($PY -c "from fmpy import read_model_description as r; import sys; print(r(sys.argv[1]).guid)" "$fmu")
    echo "-- $name"
    # --errors-for-leak-kinds=definite: a definite leak counts as an error, so exit status 99.
    if ! valgrind --error-exitcode=99 --leak-check=full --errors-for-leak-kinds=definite \
        --show-leak-kinds=definite --log-file="target/c/$name.valgrind" \
        target/c/fmi2_lifecycle "$dir" "$name" "$guid" > "target/c/$name.log"; then
        cat "target/c/$name.log" "target/c/$name.valgrind"
        exit 1
    fi
    tail -n 1 "target/c/$name.log"
    grep -hE "ERROR SUMMARY|definitely lost|no leaks are possible" "target/c/$name.valgrind" | sed 's/^==[0-9]*== /   valgrind: /' || true
done
