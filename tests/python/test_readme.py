"""README.md's "Extending" recipes name the files a change touches: every path named there
must exist in the repository (a renamed or moved file must be renamed in the recipe too)."""
import pathlib
import re

ROOT = pathlib.Path(__file__).resolve().parents[2]


def extending_section():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    start = text.index("\n## Extending\n")
    end = text.index("\n## ", start + 1)
    return text[start:end]


def named_paths(section):
    """The code spans that are repository paths: with a '/' or a file name with an extension
    that the repository uses, without placeholders (<Name>) or spaces."""
    spans = re.findall(r"`([^`]+)`", section)
    paths = []
    for s in spans:
        if " " in s or "<" in s or "=" in s or "::" in s or s.startswith("-"):
            continue
        if "/" in s and not s.endswith("/") or s.endswith("/") and s.count("/") > 1 or re.fullmatch(r"[\w.-]+\.(toml|rs|xml|py|csv|html|md)", s):
            paths.append(s)
    return paths


def test_every_path_the_extending_recipes_name_exists():
    paths = named_paths(extending_section())
    assert len(paths) >= 30, paths
    missing = [p for p in paths if not (ROOT / p).exists()]
    assert missing == [], f"README.md's Extending section names missing paths: {missing}"


def test_the_path_filter_sees_a_missing_path():
    assert named_paths("see `fmu-src/no/such.rs` and `a b` and `<Name>.xml`") == ["fmu-src/no/such.rs"]
