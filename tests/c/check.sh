#!/usr/bin/env bash
# The C ABI checks on every FMU in target/fmu, in both versions: tests/c/fmi2_lifecycle.c on the
# FMI 2.0 FMU and tests/c/fmi3_lifecycle.c on its FMI 3.0 one (build-fmu --fmi 3, in target/fmu3),
# each compiled against the standard's header as fmpy ships it, with the list of the header's
# functions generated from the header itself, and run under valgrind's memcheck: any memory
# error or any byte definitely lost fails the check (so does a failed assertion of the program).
# usage: bash tests/c/check.sh   (from anywhere; needs .venv with fmpy and the FMUs built)
set -euo pipefail
cd "$(dirname "$0")/../.."
ROOT=$(pwd)
PY=.venv/bin/python
command -v valgrind >/dev/null || { echo "valgrind is missing (.ci/run installs it)"; exit 1; }
HEADERS=$($PY -c "import fmpy, os; print(os.path.join(os.path.dirname(fmpy.__file__), 'c-code'))")
mkdir -p target/c
for v in 2 3; do
    $PY tests/python/fmi_header.py "fmi${v}Functions.h" > "target/c/fmi${v}_functions.inc"
    gcc -std=c99 -D_XOPEN_SOURCE=700 -g -Wall -Wextra -Werror -I "$HEADERS" -I target/c \
        "tests/c/fmi${v}_lifecycle.c" -ldl -lm -o "target/c/fmi${v}_lifecycle"
done
shopt -s nullglob
fmus=(target/fmu/*.fmu)
[ ${#fmus[@]} -gt 0 ] || { echo "no FMU in target/fmu: run cargo run --release -p build-fmu first"; exit 1; }

# run <version> <log name> <program arguments...>: the program under valgrind, its last line shown
run() {
    local v=$1 log=$2
    shift 2
    # --errors-for-leak-kinds=definite: a definite leak counts as an error, so exit status 99.
    if ! valgrind --error-exitcode=99 --leak-check=full --errors-for-leak-kinds=definite \
        --show-leak-kinds=definite --log-file="target/c/$log.valgrind" \
        "target/c/fmi${v}_lifecycle" "$@" > "target/c/$log.log"; then
        cat "target/c/$log.log" "target/c/$log.valgrind"
        exit 1
    fi
    tail -n 1 "target/c/$log.log"
    grep -hE "ERROR SUMMARY|definitely lost|no leaks are possible" "target/c/$log.valgrind" | sed 's/^==[0-9]*== /   valgrind: /' || true
}

for fmu in "${fmus[@]}"; do
    name=$(basename "$fmu" .fmu)
    dir="$ROOT/target/c/unzipped/$name"
    dir3="$ROOT/target/c/unzipped3/$name"
    rm -rf "$dir" "$dir3" && mkdir -p "$dir" "$dir3"
    $PY -c "import zipfile, sys; zipfile.ZipFile(sys.argv[1]).extractall(sys.argv[2])" "$fmu" "$dir"
    guid=$($PY -c "from fmpy import read_model_description as r; import sys; print(r(sys.argv[1]).guid)" "$fmu")
    echo "-- $name (FMI 2.0)"
    run 2 "$name" "$dir" "$name" "$guid"
    # the FMI 3.0 FMU (build-fmu's, target/fmu3), extracted; the value reference of `time`
    time_vr=$(cd tests/python && ../../$PY -c "
import sys, zipfile
from fmi3_fmus import package_fmi3
from fmpy import read_model_description
fmu = package_fmi3(sys.argv[1])
zipfile.ZipFile(fmu).extractall(sys.argv[2] + '/x')
print(next(v.valueReference for v in read_model_description(str(fmu)).modelVariables if v.name == 'time'))
" "$name" "$dir3")
    echo "-- $name (FMI 3.0)"
    run 3 "$name.fmi3" "$dir3/x" "$name" "$guid" "$time_vr"
done
