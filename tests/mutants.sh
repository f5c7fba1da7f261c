#!/usr/bin/env bash
# Mutation testing of the library crates, with cargo-mutants: each mutant (a changed
# operator, a function body replaced by a default value, ...) is built and the workspace's Rust
# tests run against it; a mutant the tests do not fail is "missed". A benchmark-like job, not CI:
# at about 11 s per mutant here the whole of hev-physics alone (about 2,800 mutants) is 9 hours
# on one core, so the script samples (cargo-mutants' shards: --shard k/N runs every N-th mutant).
#
#   tests/mutants.sh                       1-in-20 sample of every crate below (shard 0/20)
#   tests/mutants.sh --sample 1            everything (hours)
#   tests/mutants.sh --shard 3 --sample 20 another 1-in-20 sample
#   tests/mutants.sh --file fmu-src/physics/src/battery.rs --sample 1   one file, every mutant
#   tests/mutants.sh --in-diff main        only the mutants in lines changed since the branch left main
#   tests/mutants.sh --crates "hev-physics" --jobs 2
#
# MUTANT_TIMEOUT (s, default 150): the test timeout per mutant; a shared machine needs room.
# Needs cargo-mutants (`cargo install cargo-mutants --locked`) and the FMUs built
# (`cargo run --release -p build-fmu`: the master's tests load them; they are not rebuilt per
# mutant, so a mutant of the physics is seen by the Rust tests only, not by the fmpy suite).
# Output: target/mutants/<crate>/mutants.out/ (cargo-mutants' own) and target/mutants/report.md,
# the score per file: caught / (caught + missed + timeout); unviable mutants (that do not
# build) are not counted. Keep every file at 95 % or more: a survivor is either killed by a new
# test with an independent reference or listed in tests/mutants-equivalent.txt with why it is
# equivalent (one `file:line: why` per line); the report marks those.
set -euo pipefail
cd "$(dirname "$0")/.."

CRATES="hev-physics hev-fmi2 hev-optimize cosim"
SHARD=0
SAMPLE=20
JOBS=1
FILES=()
IN_DIFF=""
while [ $# -gt 0 ]; do
    case "$1" in
        --crates) CRATES="$2"; shift 2 ;;
        --shard) SHARD="$2"; shift 2 ;;
        --sample) SAMPLE="$2"; shift 2 ;;
        --jobs) JOBS="$2"; shift 2 ;;
        --file) FILES+=("--file" "$2"); shift 2 ;;
        --in-diff) IN_DIFF="$2"; shift 2 ;;
        *) echo "unknown option $1 (see the header of $0)" >&2; exit 2 ;;
    esac
done

if ! cargo mutants --version >/dev/null 2>&1; then
    echo "cargo-mutants is missing: cargo install cargo-mutants --locked" >&2
    exit 2
fi

# cargo-mutants builds a copy of the tree without target/: the master's tests find the FMUs here
export HEV_FMU_DIR="${HEV_FMU_DIR:-$(pwd)/target/fmu}"
OUT=target/mutants
mkdir -p "$OUT"
DIFF_ARGS=()
if [ -n "$IN_DIFF" ]; then
    git diff "$(git merge-base "$IN_DIFF" HEAD)" > "$OUT/changes.diff"
    DIFF_ARGS=(--in-diff "$OUT/changes.diff")
fi
SHARD_ARGS=()
if [ "$SAMPLE" != 1 ]; then
    SHARD_ARGS=(--shard "$SHARD/$SAMPLE")
fi

for crate in $CRATES; do
    echo "== $crate (shard ${SHARD}/${SAMPLE}${IN_DIFF:+, in the diff from $IN_DIFF})"
    # exit codes: 0 all caught, 2 some missed, 3 some timed out; 1 and 4 are failures of the run
    set +e
    nice -n 10 cargo mutants --package "$crate" --test-workspace=true --jobs "$JOBS" \
        --timeout "${MUTANT_TIMEOUT:-150}" --output "$OUT/$crate" "${SHARD_ARGS[@]}" "${DIFF_ARGS[@]}" "${FILES[@]}" \
        --no-shuffle
    rc=$?
    set -e
    if [ "$rc" = 1 ] || [ "$rc" = 4 ]; then
        echo "cargo mutants failed on $crate (exit $rc)" >&2
        exit "$rc"
    fi
done

python3 - "$OUT" $CRATES <<'EOF'
"""Score per file from cargo-mutants' caught/missed/timeout/unviable lists."""
import collections, pathlib, re, sys

out, crates = pathlib.Path(sys.argv[1]), sys.argv[2:]
equivalent = {}
eq_file = pathlib.Path("tests/mutants-equivalent.txt")
if eq_file.is_file():
    for line in eq_file.read_text().splitlines():
        if line.strip() and not line.startswith("#"):
            where, _, why = line.partition(": ")
            equivalent[where.strip()] = why.strip()
counts = collections.defaultdict(collections.Counter)
survivors = []
for crate in crates:
    d = out / crate / "mutants.out"
    for outcome in ("caught", "missed", "timeout", "unviable"):
        f = d / f"{outcome}.txt"
        if not f.is_file():
            continue
        for line in f.read_text().splitlines():
            m = re.match(r"([^:]+):(\d+):\d+: (.*)", line)
            if not m:
                continue
            path, lineno, what = m.groups()
            key = outcome
            if outcome == "missed" and f"{path}:{lineno}" in equivalent:
                key = "equivalent"
            counts[path][key] += 1
            if outcome in ("missed", "timeout"):
                survivors.append((path, int(lineno), outcome, what, equivalent.get(f"{path}:{lineno}", "")))
lines = ["# Mutation score (tests/mutants.sh)", "",
         "caught / (caught + missed + timeout), missed mutants listed as equivalent not counted; unviable "
         "mutants (that do not build) left out.", "",
         "| file | caught | missed | timeout | equivalent | unviable | score |", "|---|---|---|---|---|---|---|"]
total = collections.Counter()
for path in sorted(counts):
    c = counts[path]
    total.update(c)
    n = c["caught"] + c["missed"] + c["timeout"]
    score = f"{100 * c['caught'] / n:.1f} %" if n else "-"
    lines.append(f"| {path} | {c['caught']} | {c['missed']} | {c['timeout']} | {c['equivalent']} | {c['unviable']} | {score} |")
n = total["caught"] + total["missed"] + total["timeout"]
lines.append(f"| **all** | {total['caught']} | {total['missed']} | {total['timeout']} | {total['equivalent']} | "
             f"{total['unviable']} | {100 * total['caught'] / n:.1f} % |" if n else "| **all** | - | - | - | - | - | - |")
lines += ["", "## Survivors", ""]
lines += [f"- `{p}:{l}` ({o}): {w}" + (f" — equivalent: {e}" if e else "") for p, l, o, w, e in sorted(survivors)] or ["none"]
(out / "report.md").write_text("\n".join(lines) + "\n")
print("\n".join(lines))
EOF
