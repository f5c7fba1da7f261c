"""Checks that splitting a README into README.md and the book lost nothing: every non-blank line
of the old README (from git, e.g. `python3 tests/docs/no_loss.py e217a9f`) must appear in
README.md or docs/*.md, modulo line wrapping, heading levels and link targets. A line of an
option synopsis (two or more `--options` besides `--help`, and no sentence: no "; " or ". ")
counts as found when every option it names is in the generated command reference,
docs/cli-reference.md, which lists each with its values and default.
Prints the lines not found and exits 1 if there are any."""
import pathlib
import re
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[2]


def normalize(text):
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", text)  # a link's text, not its target
    return re.sub(r"\s+", " ", text).strip()


def options_documented(line, reference):
    options = [o for o in re.findall(r"--[a-z][\w-]*", line) if o != "--help"]
    sentence = "; " in line or ". " in line
    return len(options) >= 2 and not sentence and all(f"`{o}" in reference for o in options)


def missing_lines(old, new, reference=""):
    haystack = normalize(new)
    missing = []
    for line in old.splitlines():
        needle = normalize(re.sub(r"^\s*#+ ", "", line))
        if needle and needle not in haystack and not options_documented(line, reference):
            missing.append(line)
    return missing


def main(rev):
    old = subprocess.run(["git", "show", f"{rev}:README.md"], cwd=ROOT, check=True,
                         capture_output=True, text=True).stdout
    new = "\n".join(p.read_text(encoding="utf-8")
                    for p in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))])
    reference = (ROOT / "docs" / "cli-reference.md").read_text(encoding="utf-8")
    missing = missing_lines(old, new, reference)
    for line in missing:
        print(f"not found: {line}")
    print(f"{len(old.splitlines())} lines of {rev}:README.md, "
          f"{sum(1 for l in old.splitlines() if l.strip())} non-blank, {len(missing)} not found")
    return 1 if missing else 0


if __name__ == "__main__":
    assert missing_lines("a\n## b c\nzz", "a [b](x.md)\nc") == ["zz"]
    assert missing_lines("x [--a N] [--b] (--help\ny --a\nz [--a] [--c]\nw --a; --b", "", "- `--a <N>`\n- `--b`") == [
        "y --a", "z [--a] [--c]", "w --a; --b"]
    sys.exit(main(sys.argv[1] if len(sys.argv) > 1 else "HEAD"))
