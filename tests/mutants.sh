#!/usr/bin/env bash
# Mutation testing of the library crates, with cargo-mutants: each mutant (a changed operator, a
# function body replaced by a default value, ...) is built and the Rust tests that can see it
# are run against it; a mutant the tests do not fail is "missed". A benchmark-like job, not CI:
# the whole set is about 9,200 mutants (hev-physics 3,480, hev-optimize 2,720, hev-master 2,060,
# cosim 510, fmi-glue 410), so the script samples a stated number of mutants per file.
#
#   tests/mutants.sh                          10 mutants per file of every crate below
#   tests/mutants.sh --per-file 20 --offset 1 another 20 per file (a different spread)
#   tests/mutants.sh --per-file all           everything (days on this machine)
#   tests/mutants.sh --crates fmi-glue --file fmu-src/fmi-glue/src/state.rs --per-file all
#   tests/mutants.sh --in-diff main           every mutant in the lines changed since main
#   tests/mutants.sh --report                 only rebuild the report from what has run
#   tests/mutants.sh --remap COMMIT           move the recorded names from COMMIT's line numbers to
#                                             the working tree's (after edits; then --retry-missed)
#   tests/mutants.sh --retry-missed           run exactly the mutants missed or timed out again
#                                             (after a test was added for them); one whose line
#                                             has changed since is recorded as gone
#
# The sample is taken in rounds: round r tests the r-th sampled mutant of every file, so a run
# stopped early has measured every file about equally. Outcomes accumulate in
# target/mutants-run/outcomes.tsv (a mutant already decided is not run again; delete the file
# to start over) and the score per file is written to target/mutants-run/report.md.
#
# What makes a mutant cheap (the test is not weakened):
# - Only the packages that link the mutated crate run their tests (a package that does not
#   depend on it cannot see the mutant; the FMUs the master's tests load are prebuilt in
#   target/fmu and not rebuilt per mutant, so a physics mutant is seen by the Rust tests only,
#   not by the fmpy suite; likewise a mutant of hev-master is seen by its Rust tests, not by
#   tests/python/test_cli.py). This is what --test-workspace=true ran, less the unrelated crates.
# - The tests are built with the `mutants` profile (Cargo.toml: opt-level 1, dependencies at 3,
#   no debug info): in a debug build the Clarabel cross-check of hev-optimize alone takes two
#   minutes, so the mutants of four crates spent most of their time there.
# - cargo-nextest runs the tests (one process per test, both cores).
# - The mutants are applied in place in a copy of the tree (target/mutants-run/tree) whose
#   target directory is kept between rounds, so each mutant is an incremental build (one mutant
#   at a time: cargo-mutants' --in-place takes no --jobs).
#
# MUTANT_TIMEOUT (s, default 120): the test timeout per mutant; a shared machine needs room.
# Needs cargo-mutants (`cargo install cargo-mutants --locked`), cargo-nextest, and the FMUs built
# (`cargo run --release -p build-fmu`). Run it niced: `nice -n 19 tests/mutants.sh`.
#
# Score per file: (caught + timeout) / (caught + missed + timeout), a timeout counting as detected
# as in PIT (the tests do not pass: the mutant hangs them, e.g. a loop index that stops moving;
# each is looked at, the report lists them); unviable mutants (that do not build) are not
# counted. Every survivor is either killed by a new test with an independent reference or
# listed in tests/mutants-equivalent.txt with why it is equivalent (`file:line:column: mutation:
# why`, one a line, the mutation as cargo-mutants names it, e.g. `replace * with /`: one mutant,
# not every mutant of the line); the report marks those and does not count them as missed, and
# lists an entry that no recorded mutant matches any more (a line moved) as stale. A mutant the
# Rust tests miss but the fmpy/CLI suite catches (the FMUs and the hev binary here are prebuilt,
# so pytest cannot see the mutants; each such mutant was applied by hand, the binary or FMUs
# rebuilt and the named pytest test seen failing) is listed in tests/mutants-caught-by-pytest.txt
# (`file:line:column: mutation: tests/python/…::test`) and counted as caught.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)

CRATES="hev-physics fmi-glue hev-optimize cosim hev-master"
PER_FILE=10
OFFSET=0
FILES=()
IN_DIFF=""
REPORT_ONLY=""
RETRY=""
REMAP=""
while [ $# -gt 0 ]; do
    case "$1" in
        --crates) CRATES="$2"; shift 2 ;;
        --per-file) PER_FILE="$2"; shift 2 ;;
        --offset) OFFSET="$2"; shift 2 ;;
        --file) FILES+=("$2"); shift 2 ;;
        --in-diff) IN_DIFF="$2"; shift 2 ;;
        --report) REPORT_ONLY=1; shift ;;
        --retry-missed) RETRY=1; shift ;;
        --remap) REMAP="$2"; shift 2 ;;
        *) echo "unknown option $1 (see the header of $0)" >&2; exit 2 ;;
    esac
done
case "$PER_FILE" in
    all) ;;
    ''|*[!0-9]*) echo "--per-file takes a positive number or 'all', not '$PER_FILE'" >&2; exit 2 ;;
    0) echo "--per-file 0 would run nothing" >&2; exit 2 ;;
esac

# The packages whose tests can see a mutant of each crate (those that depend on it).
test_packages() {
    case "$1" in
        hev-physics) echo "hev-physics battery-fmu electric-machine-fmu driveline-fmu engine-fmu controller-fmu hev-optimize hev-master" ;;
        fmi-glue) echo "fmi-glue battery-fmu electric-machine-fmu driveline-fmu engine-fmu controller-fmu bench-integrator" ;;
        hev-optimize) echo "hev-optimize controller-fmu hev-master" ;;
        cosim) echo "cosim hev-master bench-integrator" ;;
        hev-master) echo "hev-master" ;;
        *) echo "no test packages known for crate $1 (add them to $0)" >&2; return 1 ;;
    esac
}

OUT=target/mutants-run
TREE="$OUT/tree"
mkdir -p "$OUT"
touch "$OUT/outcomes.tsv"
if [ -n "$RETRY" ]; then
    # forget the missed and timed-out mutants of the crates run now (their files' lists)
    cp "$OUT/outcomes.tsv" "$OUT/outcomes.before-retry.tsv"
    python3 - "$OUT" $CRATES <<'RETRY'
import pathlib, sys

out, crates = pathlib.Path(sys.argv[1]), sys.argv[2:]
files = set()
for crate in crates:
    f = out / f"list-{crate}.txt"
    if not f.is_file():
        sys.exit(f"--retry-missed: no list of {crate}'s mutants yet (run the crate once first)")
    files |= {name.split(":")[0] for name in f.read_text().splitlines()}
# the survivors already accounted for (equivalent, or caught by pytest) are not run again
listed = set()
for lst in ("tests/mutants-equivalent.txt", "tests/mutants-caught-by-pytest.txt"):
    f = pathlib.Path(lst)
    for line in f.read_text().splitlines() if f.is_file() else []:
        if line.strip() and not line.startswith("#"):
            where, _, rest = line.partition(": ")
            listed.add((where.strip(), rest.partition(": ")[0].strip()))


def key(name):
    where, _, rest = name.partition(": ")
    return where, rest.rsplit(" in ", 1)[0]


keep, again = [], []
for line in (out / "outcomes.before-retry.tsv").read_text().splitlines():
    outcome, _, name = line.partition("\t")
    if outcome in ("missed", "timeout") and name.split(":")[0] in files and key(name) not in listed:
        again.append(name)
    else:
        keep.append(line)
# a later outcome of the same mutant wins: one caught since is not run again
decided = {line.partition("\t")[2]: line.partition("\t")[0] for line in keep}
again = [n for n in dict.fromkeys(again) if n not in decided]
(out / "outcomes.tsv").write_text("".join(line + "\n" for line in keep))
(out / "retry.txt").write_text("".join(n + "\n" for n in again))
RETRY
fi

report() {
    python3 - "$OUT" <<'EOF'
"""The score per file from the accumulated outcomes (target/mutants-run/outcomes.tsv)."""
import collections, pathlib, sys

out = pathlib.Path(sys.argv[1])
def read_list(name):
    """{(file:line:column, mutation): the rest} of a list file (`file:line:column: mutation: …`)."""
    entries = {}
    f = pathlib.Path(name)
    for line in f.read_text().splitlines() if f.is_file() else []:
        if line.strip() and not line.startswith("#"):
            where, _, rest = line.partition(": ")
            mutation, _, why = rest.partition(": ")
            entries[(where.strip(), mutation.strip())] = why.strip()
    return entries


equivalent = read_list("tests/mutants-equivalent.txt")
# mutants the Rust tests miss and the fmpy/CLI suite catches (each seen failing a named pytest
# test with the mutant applied and the binary or FMUs rebuilt): `file:line:column: mutation: test`
elsewhere = read_list("tests/mutants-caught-by-pytest.txt")
listed = {}
for f in out.glob("list-*.txt"):
    for name in f.read_text().splitlines():
        listed.setdefault(name.split(":")[0], set()).add(name)
outcomes = {}
for line in (out / "outcomes.tsv").read_text().splitlines():
    outcome, _, name = line.partition("\t")
    outcomes[name] = outcome  # a later run of the same mutant wins


def key(name):
    """(file:line:column, the mutation without its function) of a mutant's name."""
    where, _, rest = name.partition(": ")
    return where, rest.rsplit(" in ", 1)[0]


counts = collections.defaultdict(collections.Counter)
survivors = []
gone = []
matched = set()
for name, outcome in outcomes.items():
    path, lineno = name.split(":")[:2]
    if outcome == "gone":
        gone.append(name)
        continue
    k = outcome
    if outcome == "missed" and key(name) in equivalent:
        k = "equivalent"
        matched.add(key(name))
    elif outcome == "missed" and key(name) in elsewhere:
        k = "caught"  # by the pytest suite
        matched.add(key(name))
    counts[path][k] += 1
    if outcome in ("missed", "timeout") and key(name) not in elsewhere:
        survivors.append((path, int(lineno), key(name)[0], outcome, name.split(": ", 1)[1], equivalent.get(key(name), "")))
lines = ["| file | mutants | sampled | caught | missed | timeout | equivalent | unviable | score |",
         "|---|---|---|---|---|---|---|---|---|"]
total = collections.Counter()
for path in sorted(set(counts) | set(listed)):
    c = counts[path]
    total.update(c)
    total["mutants"] += len(listed.get(path, ()))
    n = c["caught"] + c["missed"] + c["timeout"]
    score = f"{100 * (c['caught'] + c['timeout']) / n:.0f} %" if n else "-"
    lines.append(f"| {path} | {len(listed.get(path, ())) or '?'} | {sum(c.values())} | {c['caught']} | {c['missed']} | "
                 f"{c['timeout']} | {c['equivalent']} | {c['unviable']} | {score} |")
n = total["caught"] + total["missed"] + total["timeout"]
lines.append(f"| **all** | {total['mutants']} | {sum(v for k, v in total.items() if k != 'mutants')} | {total['caught']} | "
             f"{total['missed']} | {total['timeout']} | {total['equivalent']} | {total['unviable']} | "
             + (f"{100 * (total['caught'] + total['timeout']) / n:.1f} % |" if n else "- |"))
lines += ["", "Survivors:", ""]
lines += [f"- `{at}` ({o}): {w}" + (f" — equivalent: {e}" if e else "") for _, _, at, o, w, e in sorted(survivors)] or ["none"]
caught_py = sorted((w, m, t) for (w, m), t in elsewhere.items() if (w, m) in matched)
if caught_py:
    lines += ["", "Missed by the Rust tests, caught by the pytest suite (counted as caught):", ""]
    lines += [f"- `{w}`: {m} — {t}" for w, m, t in caught_py]
if gone:
    lines += ["", "Survivors whose code has changed since (not counted; the line was rewritten or moved, e.g. into a tested helper):", ""]
    lines += [f"- `{n.split(': ')[0]}`: {n.split(': ', 1)[1]}" for n in sorted(gone)]
stale = sorted(set(equivalent) - matched) + sorted(set(elsewhere) - matched)
if stale:
    lines += ["", "Stale entries of tests/mutants-equivalent.txt or tests/mutants-caught-by-pytest.txt (no recorded survivor matches them):", ""]
    lines += [f"- `{w}: {m}`" for w, m in stale]
(out / "report.md").write_text("\n".join(lines) + "\n")
print("\n".join(lines))
EOF
}
if [ -n "$REMAP" ]; then
    # The outcomes and the two lists name mutants by file:line:column; after edits those drift.
    # Each name is moved from the line it had in commit REMAP to the line that holds the same
    # text in the working tree now (by a diff of the two); a line that was rewritten keeps its
    # old number (its survivors then show as gone or stale).
    python3 - "$OUT" "$REMAP" <<'REMAPPY'
import difflib, pathlib, re, subprocess, sys

out, commit = pathlib.Path(sys.argv[1]), sys.argv[2]
maps = {}


def line_map(path):
    if path not in maps:
        old = subprocess.run(["git", "show", f"{commit}:{path}"], capture_output=True, text=True)
        new = pathlib.Path(path)
        m = {}
        if old.returncode == 0 and new.is_file():
            a, b = old.stdout.splitlines(), new.read_text().splitlines()
            for i, j, n in difflib.SequenceMatcher(None, a, b, autojunk=False).get_matching_blocks():
                m.update({i + k + 1: j + k + 1 for k in range(n)})
        maps[path] = m
    return maps[path]


name_re = re.compile(r"^(fmu-src/[^:\s]+):(\d+):(\d+):")


def remap(text):
    def one(mo):
        path, line = mo.group(1), int(mo.group(2))
        return f"{path}:{line_map(path).get(line, line)}:{mo.group(3)}:"
    return "".join(name_re.sub(one, l) if l else l for l in text.splitlines(keepends=True))


def remap_tsv(text):
    rows = []
    for l in text.splitlines():
        outcome, _, name = l.partition("\t")
        rows.append(f"{outcome}\t{remap(name)}")
    return "".join(r + "\n" for r in rows)


f = out / "outcomes.tsv"
if f.is_file():
    (out / "outcomes.before-remap.tsv").write_text(f.read_text())
    f.write_text(remap_tsv(f.read_text()))
for name in ["tests/mutants-equivalent.txt", "tests/mutants-caught-by-pytest.txt"]:
    p = pathlib.Path(name)
    if p.is_file():
        p.write_text(remap(p.read_text()))
print(f"remapped from {commit}: {sum(1 for m in maps.values() for k, v in m.items() if k != v)} moved lines in {len(maps)} files")
REMAPPY
    exit 0
fi
if [ -n "$REPORT_ONLY" ]; then
    report
    exit 0
fi

if ! cargo mutants --version >/dev/null 2>&1; then
    echo "cargo-mutants is missing: cargo install cargo-mutants --locked" >&2
    exit 2
fi
if ! cargo nextest --version >/dev/null 2>&1; then
    echo "cargo-nextest is missing: cargo install cargo-nextest --locked" >&2
    exit 2
fi
export HEV_FMU_DIR="${HEV_FMU_DIR:-$ROOT/target/fmu}"
if ! [ -f "$HEV_FMU_DIR/Controller.fmu" ]; then
    echo "no FMUs in $HEV_FMU_DIR: cargo run --release -p build-fmu" >&2
    exit 2
fi

# The copy the mutants are applied to, refreshed from the working tree (its target/ is kept).
mkdir -p "$TREE"
# Only the files whose content differs are written (with the time of the copy, so that cargo
# sees them changed: a copy keeping the working tree's times can be older than the last build).
python3 - "$TREE" <<'SYNC'
import os, pathlib, shutil, sys

tree = pathlib.Path(sys.argv[1])
skip = {".git", ".venv", "__pycache__"}
wanted = set()
for d, dirs, files in os.walk("."):
    dirs[:] = [x for x in dirs if x not in skip and not (d == "." and x == "target")]
    for f in files:
        src = pathlib.Path(d, f)
        if src.is_symlink():
            continue
        rel = src.relative_to(".")
        wanted.add(rel)
        dst = tree / rel
        if not dst.is_file() or dst.read_bytes() != src.read_bytes():
            dst.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(src, dst)
            os.chmod(dst, os.stat(src).st_mode)
for d, dirs, files in os.walk(tree):
    dirs[:] = [x for x in dirs if not (pathlib.Path(d) == tree and x == "target")]
    for f in files:
        p = pathlib.Path(d, f)
        if p.relative_to(tree) not in wanted:
            p.unlink()
SYNC
export CARGO_TARGET_DIR="$ROOT/$TREE/target"
# the FMUs the tests load, a snapshot for the run (the master's sweep tests read them from the
# tree's target/fmu; a rebuild in the working tree meanwhile does not change the run)
mkdir -p "$TREE/target/fmu"
cp "$HEV_FMU_DIR"/*.fmu "$TREE/target/fmu/"
export HEV_FMU_DIR="$ROOT/$TREE/target/fmu"

# The baseline: the unmutated tree's tests, with the profile and tool the mutants use, must pass
# (each round skips cargo-mutants' own baseline).
all_packages=()
for crate in $CRATES; do
    for p in $(test_packages "$crate"); do all_packages+=(-p "$p"); done
done
echo "== baseline ($(date -u +%H:%M))"
(cd "$TREE" && nice -n 19 cargo nextest run --cargo-profile mutants --no-fail-fast "${all_packages[@]}") > "$OUT/baseline.log" 2>&1 || {
    echo "the unmutated tree's tests fail: see $OUT/baseline.log" >&2
    exit 1
}
grep -E "Summary" "$OUT/baseline.log" || true

DIFF_ARGS=()
if [ -n "$IN_DIFF" ]; then
    git diff "$(git merge-base "$IN_DIFF" HEAD)" > "$OUT/changes.diff"
    DIFF_ARGS=(--in-diff "$ROOT/$OUT/changes.diff")
fi
FILE_ARGS=()
for f in "${FILES[@]}"; do FILE_ARGS+=(--file "$f"); done

# The sample: per file, PER_FILE mutants spread evenly over the file's list (deterministic;
# --offset moves the spread), written as rounds of one mutant per file.
for crate in $CRATES; do
    (cd "$TREE" && cargo mutants --package "$crate" --list "${DIFF_ARGS[@]}" "${FILE_ARGS[@]}") > "$OUT/list-$crate.txt"
done
python3 - "$OUT" "$PER_FILE" "$OFFSET" "${RETRY:-0}" $CRATES <<'EOF'
import collections, pathlib, sys

out, per_file, offset, retry, crates = pathlib.Path(sys.argv[1]), sys.argv[2], int(sys.argv[3]), sys.argv[4] == "1", sys.argv[5:]
done = {line.partition("\t")[2] for line in (out / "outcomes.tsv").read_text().splitlines()}
again = (out / "retry.txt").read_text().splitlines() if retry else []
for crate in crates:
    by_file = collections.defaultdict(list)
    for name in (out / f"list-{crate}.txt").read_text().splitlines():
        by_file[name.split(":")[0]].append(name)
    if retry:
        # exactly the survivors again, in one round; one no longer in the code (its line
        # rewritten or moved since) is recorded as gone, not counted
        listed = {n for names in by_file.values() for n in names}
        mine = [n for n in again if n.split(":")[0] in by_file]
        with open(out / "outcomes.tsv", "a") as f:
            f.writelines(f"gone\t{n}\n" for n in mine if n not in listed)
        todo = [n for n in mine if n in listed]
        for f in list(out.glob(f"round-{crate}-*.txt")) + list(out.glob(f"round-{crate}-*.exclude")):
            f.unlink()
        if todo:
            wanted = {n.split(":")[0] for n in todo}
            with_fields = [p for p, names in by_file.items() if any(": delete field " in n for n in names) and p not in wanted]
            (out / f"round-{crate}-0000.txt").write_text("".join(n + "\n" for n in todo))
            (out / f"round-{crate}-0000.exclude").write_text("".join(p + "\n" for p in with_fields))
        continue
    # cargo-mutants 27.1 applies neither -F nor -E to its struct-field deletions ("delete
    # field x from struct S expression"): it tests them whenever their file is examined. So a
    # file with any is examined in the first round only (all its sampled mutants there, its
    # field deletions with them) and excluded from the later rounds, and from all once done.
    rounds = collections.defaultdict(list)
    excluded = collections.defaultdict(list)
    for path, names in by_file.items():
        fields = [n for n in names if ": delete field " in n]
        names = [n for n in names if ": delete field " not in n] or names
        k = len(names) if per_file == "all" else min(len(names), int(per_file))
        # the i-th of k evenly spaced positions, shifted by offset (mod the file's length)
        picked = [names[(int((i + 0.5) * len(names) / k) + offset) % len(names)] for i in range(k)]
        todo = [n for n in picked if n not in done]
        if fields:
            excluded["later"].append(path)
            if todo or any(n not in done for n in fields):
                rounds[0] += todo
            else:
                excluded[0].append(path)
        else:
            for r, name in enumerate(todo):
                rounds[r].append(name)
    for f in list(out.glob(f"round-{crate}-*.txt")) + list(out.glob(f"round-{crate}-*.exclude")):
        f.unlink()
    for r, names in rounds.items():
        (out / f"round-{crate}-{r:04d}.txt").write_text("".join(n + "\n" for n in names))
        ex = excluded[0] if r == 0 else excluded["later"]
        (out / f"round-{crate}-{r:04d}.exclude").write_text("".join(p + "\n" for p in ex))
EOF

regex_of() {
    # the exact names, as one alternation (cargo-mutants matches -F against the listed names)
    python3 -c 'import re, sys; print("^(" + "|".join(re.escape(l) for l in open(sys.argv[1]).read().splitlines()) + ")$")' "$1"
}

rounds=$(cd "$OUT" && ls round-*.txt 2>/dev/null | sed -E 's/.*-([0-9]{4})\.txt/\1/' | sort -u)
for r in $rounds; do
    for crate in $CRATES; do
        list="$OUT/round-$crate-$r.txt"
        [ -f "$list" ] || continue
        echo "== $crate, round $((10#$r + 1)): $(wc -l < "$list") sampled mutants ($(date -u +%H:%M))"
        tp=()
        for p in $(test_packages "$crate"); do tp+=(--test-package "$p"); done
        while read -r f; do [ -n "$f" ] && tp+=(--exclude "$f"); done < "$OUT/round-$crate-$r.exclude"
        # exit codes: 0 all caught, 2 some missed, 3 some timed out; 1 and 4 are failures of the run
        set +e
        (cd "$TREE" && nice -n 19 cargo mutants --package "$crate" "${tp[@]}" --in-place --baseline skip \
            --test-tool nextest --profile mutants \
            --timeout "${MUTANT_TIMEOUT:-120}" --build-timeout 900 \
            --output "$ROOT/$OUT/$crate" --no-shuffle -F "$(regex_of "$ROOT/$list")")
        rc=$?
        set -e
        if [ "$rc" = 1 ] || [ "$rc" = 4 ]; then
            echo "cargo mutants failed on $crate (exit $rc)" >&2
            exit "$rc"
        fi
        for outcome in caught missed timeout unviable; do
            f="$OUT/$crate/mutants.out/$outcome.txt"
            [ -f "$f" ] && sed "s/^/$outcome\t/" "$f" >> "$OUT/outcomes.tsv"
        done
    done
    report > /dev/null
done
report
