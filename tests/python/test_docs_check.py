"""tests/docs/check_docs.py, the documentation's checks that MkDocs does not make (tests/run.sh
runs it on the real pages after the book is built), sees what it is there to see: a link to a
missing file, an anchor that is no heading (as MkDocs and as GitHub name headings), a shell
block that fails, a `not run:` tag without a reason or without a block, a list nested by 2
spaces (which Python-Markdown renders flat). And mkdocs.yml's validation fails the book's build
on a broken link or anchor between its pages, which is why the checker leaves those to it."""
import pathlib
import re
import shutil
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tests" / "docs"))
import check_docs  # noqa: E402


def write(root, files):
    for name, text in files.items():
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")


PAGE = "# The page\n\n## Options — and limits\n\n## Options — and limits\n"


def test_a_missing_file_and_an_unknown_anchor_are_named_with_their_line(tmp_path):
    write(tmp_path, {"docs/page.md": PAGE, "src/lib.rs": "", "README.md": (
        "[ok](docs/page.md) [ok](docs/page.md#the-page) ![img](src/lib.rs) [ok](#top) "
        "[web](https://example.org/x.md)\n\n# Top\n"
        "[gone](docs/missing.md) and `[code](not/a/link.md)`\n"
        "[bad anchor](docs/page.md#no-such-heading)\n"
        "[anchor on a file](src/lib.rs#L1)\n"
        "[out](../../etc/passwd)\n"
        "[ref]: docs/also-missing.md\n")})
    assert check_docs.broken_links(tmp_path / "README.md", tmp_path) == [
        "README.md:4: link `docs/missing.md`: no such file",
        "README.md:5: link `docs/page.md#no-such-heading`: no heading with this anchor on GitHub",
        "README.md:6: link `src/lib.rs#L1`: an anchor on a file that is not a page",
        "README.md:7: link `../../etc/passwd`: outside the repository",
        "README.md:8: link `docs/also-missing.md`: no such file",
    ]


def test_an_anchor_must_be_the_headings_on_github_and_in_the_book(tmp_path):
    """'Options — and limits' is options--and-limits on GitHub (each space a '-'), options-and-limits
    in the book (MkDocs' toc collapses them); its second occurrence -1 and _1."""
    assert {"options--and-limits", "options--and-limits-1"} <= check_docs.github_ids(PAGE)
    assert {"options-and-limits", "options-and-limits_1"} <= check_docs.mkdocs_ids(PAGE)
    links = ["options--and-limits", "options-and-limits", "options--and-limits-1"]
    write(tmp_path, {"docs/page.md": PAGE, "other.md": PAGE,
                     "README.md": "\n".join(f"[x](docs/page.md#{a}) [y](other.md#{a})" for a in links)})
    assert check_docs.broken_links(tmp_path / "README.md", tmp_path) == [
        "README.md:1: link `docs/page.md#options--and-limits`: no heading with this anchor in the book (MkDocs)",
        "README.md:2: link `docs/page.md#options-and-limits`: no heading with this anchor on GitHub",
        "README.md:2: link `other.md#options-and-limits`: no heading with this anchor on GitHub",
        "README.md:3: link `docs/page.md#options--and-limits-1`: no heading with this anchor in the book (MkDocs)",
    ]


def test_the_links_and_anchors_of_the_readme_and_the_book_resolve():
    readme = ROOT / "README.md"
    assert len(list(check_docs.links(readme.read_text(encoding="utf-8")))) >= 10
    pages = [readme, *sorted((ROOT / "docs").rglob("*.md"))]
    assert [p for page in pages for p in check_docs.broken_links(page)] == []


def test_a_failing_block_is_named_and_a_tagged_one_is_not_run(tmp_path):
    (tmp_path / "out").symlink_to(tmp_path / "hev-docs-gone")  # left by a killed check
    write(tmp_path, {"docs/a.md": (
        "```sh\nmkdir -p out/x && echo ok > out/x/done\n```\n\n"
        "```bash\ntrue\nfalse\ntrue\n```\n\n"
        "<!-- not run: needs Simulink -->\n```sh\ntouch never-run\n```\n\n"
        "<!-- not run: -->\n```sh\ntrue\n```\n\n"
        "<!-- not run: no block under it -->\ntext\n\n"
        "```console\n$ echo $((6 * 7)) > answer\n42\n```\n\n"
        "```python\nraise SystemExit(1)\n```\n")})
    problems, tagged = check_docs.run_blocks([tmp_path / "docs" / "a.md"], tmp_path)
    assert tagged == ["docs/a.md:12: needs Simulink"]
    assert problems[:2] == ["docs/a.md:16: a `not run:` tag without a reason",
                            "docs/a.md:21: a `not run:` tag not just above a shell block"]
    assert len(problems) == 3 and problems[2].startswith("docs/a.md:5: the shell block fails: exit status 1")
    assert not (tmp_path / "never-run").exists()
    assert (tmp_path / "answer").read_text() == "42\n"
    # what the block wrote under out/ went to a temporary folder, removed with its link
    assert not (tmp_path / "out").exists() and not (tmp_path / "out").is_symlink()


def nesting(text):
    """The depth of the deepest <ul> Python-Markdown (as MkDocs loads it) makes of `text`."""
    depth, deepest = 0, 0
    for tag in re.findall(r"</?ul>", check_docs.render(text)):
        depth += 1 if tag == "<ul>" else -1
        deepest = max(deepest, depth)
    return deepest


def test_a_list_nested_by_2_spaces_is_flat_in_the_book_and_refused(tmp_path):
    by2 = "- parent\n  continued\n  - child\n    continued\n"
    by4 = "- parent\n  continued\n    - child\n      continued\n"
    top = "Text:\n\n  - an item indented by 2\n  - another\n\n- a new list\n"
    assert (nesting(by2), nesting(by4)) == (1, 2)
    write(tmp_path, {"by2.md": by2, "by4.md": by4, "top.md": top})
    assert check_docs.misindented_list_items(tmp_path / "by2.md", tmp_path) == [
        "by2.md:3: a list item indented by 2 spaces under its list: Python-Markdown nests one "
        "only at 4 (it renders this one flat)"]
    assert check_docs.misindented_list_items(tmp_path / "by4.md", tmp_path) == []
    assert check_docs.misindented_list_items(tmp_path / "top.md", tmp_path) == []


def test_the_books_pages_nest_their_lists_by_4():
    problems = [p for page in sorted((ROOT / "docs").rglob("*.md"))
                for p in check_docs.misindented_list_items(page)]
    assert problems == []


def test_mkdocs_strict_fails_on_a_broken_link_or_anchor_between_pages(tmp_path):
    shutil.copytree(ROOT / "docs", tmp_path / "docs")
    shutil.copy(ROOT / "mkdocs.yml", tmp_path)
    with open(tmp_path / "docs" / "sources.md", "a", encoding="utf-8") as f:
        f.write("\n[a](cli.md#no-such-anchor) [b](#nor-this-one) [c](no-such-page.md)\n")
    done = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-d", str(tmp_path / "site")],
                          cwd=tmp_path, capture_output=True, text=True)
    assert done.returncode != 0
    warnings = [line for line in done.stderr.splitlines() if line.startswith("WARNING")]
    for target in ["cli.md#no-such-anchor", "#nor-this-one", "no-such-page.md"]:
        # a warning each (an INFO line would not fail the build)
        assert any(f"contains a link '{target}'" in line for line in warnings), done.stderr
