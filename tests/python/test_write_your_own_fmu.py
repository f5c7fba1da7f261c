"""docs/write-your-own-fmu.md cannot go stale: every repository path it names exists, the code
it shows is the example's code, and the line counts it states are the ones measured now."""
import re

from test_export_any_crate import ROOT, code_lines
from test_readme import named_paths

PAGE = ROOT / "docs" / "write-your-own-fmu.md"
EXAMPLES = ROOT / "examples"


def page():
    return PAGE.read_text(encoding="utf-8")


def fenced(text):
    """The fenced code blocks: (language, body)."""
    return re.findall(r"^```(\w*)\n(.*?)^```$", text, re.M | re.S)


def prose(text):
    return re.sub(r"^```\w*\n.*?^```$", "", text, flags=re.M | re.S)


def measured(example):
    crate = EXAMPLES / example
    return sum(len(code_lines(crate / f)) for f in ("Cargo.toml", "src/lib.rs"))


def test_every_path_the_page_names_exists():
    # target/… are what build-fmu writes, not sources.
    paths = [p for p in named_paths(prose(page())) if not p.startswith("target/")]
    assert len(paths) >= 8, paths
    missing = [p for p in paths if not (ROOT / p).exists()]
    assert missing == [], f"docs/write-your-own-fmu.md names missing paths: {missing}"


def test_the_code_shown_is_the_examples_code():
    blocks = dict((lang, body) for lang, body in reversed(fenced(page())))
    crate = EXAMPLES / "thermal-mass"
    assert blocks["toml"] == (crate / "Cargo.toml").read_text()
    assert blocks["rust"] == (crate / "src" / "lib.rs").read_text()


def test_the_thermal_mass_line_count_is_the_measured_one():
    stated = re.search(r"The thermal mass is \*\*(\d+) lines\*\*", page())
    assert stated, "the page no longer states the thermal mass's line count"
    assert int(stated.group(1)) == measured("thermal-mass")
    assert measured("thermal-mass") <= 40


def test_the_examples_table_states_the_measured_counts():
    rows = dict(re.findall(r"^\| `examples/([\w-]+)` \| (\d+) \|", page(), re.M))
    assert set(rows) == {p.name for p in EXAMPLES.iterdir() if (p / "Cargo.toml").is_file()}
    assert {name: int(n) for name, n in rows.items()} == {name: measured(name) for name in rows}


def test_the_packaging_command_is_the_readmes():
    command = "cargo run --release -p build-fmu -- --manifest-path"
    assert command in page()
    assert command in (ROOT / "README.md").read_text(encoding="utf-8")


def test_the_readmes_state_the_measured_thermal_mass_count():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    crate_readme = (ROOT / "fmu-src" / "fmi-glue" / "README.md").read_text(encoding="utf-8")
    stated = re.findall(r"the (\d+)-line thermal mass", readme) + re.findall(r"a complete FMU in (\d+) lines", crate_readme)
    assert len(stated) == 2, stated
    assert [int(n) for n in stated] == [measured("thermal-mass")] * 2


def test_the_crate_guides_example_is_the_thermal_mass():
    """fmi-glue's crate documentation runs the thermal mass as a doc test: the same code as
    examples/thermal-mass (its first line, the file's own doc comment, aside)."""
    lib = (ROOT / "fmu-src" / "fmi-glue" / "src" / "lib.rs").read_text(encoding="utf-8")
    doc = "\n".join(l[4:] if l.startswith("//! ") else l[3:] for l in lib.splitlines() if l.startswith("//!"))
    example = (EXAMPLES / "thermal-mass" / "src" / "lib.rs").read_text().split("\n", 1)[1]
    assert example in doc
