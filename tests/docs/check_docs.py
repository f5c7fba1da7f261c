"""The documentation's checks that MkDocs does not make, run by tests/run.sh after the book is
built (`.venv/bin/python tests/docs/check_docs.py`); each problem is printed as `page:line: what`
and the exit status is 1 if there is any.

1. Links of README.md (outside the book, read on GitHub) and of the book's pages: every relative
   link or image names a file or folder of the repository, and every `#anchor` a heading of the
   target page as GitHub names it (README.md is read there, and so are the pages it links) and,
   for a page of the book, as MkDocs does (Python-Markdown with MkDocs' extensions and options).
   MkDocs checks the book's links too, in the book: mkdocs.yml's `validation:` makes a link to a
   missing page or anchor a warning, and `--strict` a warning an error.
2. Shell blocks (```sh, bash, shell, console) of README.md and docs/: each is run, in the
   repository, unless the line just above it says why not: `<!-- not run: REASON -->`. A block
   fails when it exits non-zero or runs longer than RUN_TIMEOUT_S. What the blocks write under
   out/ goes to a temporary folder when there is no out/ yet (out is then a link to it while they
   run); the same block on several pages runs once.
3. Nested lists in docs/: Python-Markdown nests a list item only when it is indented by 4 spaces
   (2 renders it flat, as a sibling of its parent), so a list item nested by other than a
   multiple of 4 spaces is an error.
"""
import functools
import html.parser
import os
import pathlib
import re
import subprocess
import sys
import tempfile

import markdown
from mkdocs.config import load_config

ROOT = pathlib.Path(__file__).resolve().parents[2]
SHELL_LANGUAGES = {"sh", "bash", "shell", "console"}
NOT_RUN = re.compile(r"^<!--\s*not run:(.*)-->\s*$")
FENCE = re.compile(r"^(\s*)(```+|~~~+)\s*([\w+-]*)")
LIST_ITEM = re.compile(r"^( *)(?:[-*+]|\d+[.)])\s")
LINK = re.compile(r"!?\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
REFERENCE = re.compile(r"^\s{0,3}\[[^\]]+\]:\s*<?([^\s>]+)>?")
HEADING = re.compile(r"^#{1,6}\s+(.*?)\s*#*\s*$")
RUN_TIMEOUT_S = 300


def prose_lines(text):
    """(line number, line) of the lines outside fenced code blocks."""
    fence = None
    for number, line in enumerate(text.splitlines(), 1):
        m = FENCE.match(line)
        if m and (fence is None or m.group(2).startswith(fence)):
            fence = m.group(2)[:3] if fence is None else None
            continue
        if fence is None:
            yield number, line


def links(text):
    """(line number, target) of every link, image and link reference definition."""
    for number, line in prose_lines(text):
        line = re.sub(r"(`+).*?\1", "", line)  # a code span's text is not a link
        for target in LINK.findall(line) + REFERENCE.findall(line):
            yield number, target


class _Ids(html.parser.HTMLParser):
    def __init__(self):
        super().__init__()
        self.ids = set()

    def handle_starttag(self, tag, attrs):
        self.ids.update(v for k, v in attrs if k == "id" and v)


@functools.cache
def mkdocs_markdown():
    """The Markdown extensions and their options MkDocs renders the book with: its own (toc,
    tables, fenced_code) and mkdocs.yml's `markdown_extensions`, as MkDocs reads them."""
    config = load_config(str(ROOT / "mkdocs.yml"))
    return {"extensions": config.markdown_extensions, "extension_configs": config.mdx_configs}


def render(text):
    """A page's HTML as MkDocs' Markdown makes it."""
    return markdown.markdown(text, **mkdocs_markdown())


def mkdocs_ids(text):
    """The ids MkDocs gives a page's headings (and any id of its raw HTML)."""
    parser = _Ids()
    parser.feed(render(text))
    return parser.ids


def github_ids(text):
    """The anchors GitHub gives a page's headings: the heading's text lower-cased, punctuation
    but `-` and `_` dropped, each space a `-`, a repeated one suffixed -1, -2, … (github-slugger)."""
    ids, seen = set(), {}
    for _, line in prose_lines(text):
        m = HEADING.match(line)
        if not m:
            continue
        heading = re.sub(r"!?\[([^\]]*)\]\([^)]*\)", r"\1", m.group(1))
        slug = re.sub(r"[^\w\- ]", "", heading.lower()).replace(" ", "-")
        n = seen.get(slug, 0)
        seen[slug] = n + 1
        ids.add(slug if n == 0 else f"{slug}-{n}")
    return ids


def broken_links(page, root=ROOT):
    """`page:line: why` for each relative link of `page` (a file under `root`) that does not
    resolve: a missing file, or an anchor that is not a heading of its page."""
    text = page.read_text(encoding="utf-8")
    name = page.relative_to(root)
    problems = []
    for number, target in links(text):
        if re.match(r"[a-z][a-z0-9+.-]*:", target):  # https:, mailto: …
            continue
        path, _, anchor = target.partition("#")
        dest = (page.parent / path).resolve() if path else page
        where = f"{name}:{number}: link `{target}`"
        if root.resolve() not in [dest, *dest.parents]:
            problems.append(f"{where}: outside the repository")
        elif not dest.exists():
            problems.append(f"{where}: no such file")
        elif anchor and dest.suffix != ".md":
            problems.append(f"{where}: an anchor on a file that is not a page")
        elif anchor:
            target_text = dest.read_text(encoding="utf-8")
            in_book = (root / "docs").resolve() in dest.parents
            if anchor not in github_ids(target_text):
                problems.append(f"{where}: no heading with this anchor on GitHub")
            elif in_book and anchor not in mkdocs_ids(target_text):
                problems.append(f"{where}: no heading with this anchor in the book (MkDocs)")
    return problems


def shell_blocks(page, root=ROOT):
    """(line number, language, text, reason) of each shell block of `page`: reason is None for
    a block to run, the tag's reason for a tagged one; a tag with no reason or no shell block
    under it is returned as a problem instead: (line number, None, None, problem)."""
    lines = page.read_text(encoding="utf-8").splitlines()
    blocks, i = [], 0
    while i < len(lines):
        m = FENCE.match(lines[i])
        if not m:
            tag = NOT_RUN.match(lines[i].strip())
            if tag:
                following = FENCE.match(lines[i + 1]) if i + 1 < len(lines) else None
                if not tag.group(1).strip():
                    blocks.append((i + 1, None, None, "a `not run:` tag without a reason"))
                elif not following or following.group(3) not in SHELL_LANGUAGES:
                    blocks.append((i + 1, None, None, "a `not run:` tag not just above a shell block"))
            i += 1
            continue
        start, fence, language = i, m.group(2), m.group(3)
        i += 1
        body = []
        while i < len(lines) and not lines[i].strip().startswith(fence):
            body.append(lines[i][len(m.group(1)):])
            i += 1
        i += 1
        if language in SHELL_LANGUAGES:
            above = NOT_RUN.match(lines[start - 1].strip()) if start > 0 else None
            reason = (above.group(1).strip() or None) if above else None  # no reason: run it
            blocks.append((start + 1, language, "\n".join(body), reason))
    return blocks


def commands(language, text):
    """The shell text of a block: a console block's `$ ` lines, every line of the others."""
    if language != "console":
        return text
    return "\n".join(line[2:] for line in text.splitlines() if line.startswith("$ "))


def run_block(script, cwd):
    """None if `script` exits 0 within RUN_TIMEOUT_S in `cwd`, else why not (with its output's
    last lines)."""
    try:
        done = subprocess.run(["bash", "-e", "-o", "pipefail", "-c", script], cwd=cwd,
                              stdin=subprocess.DEVNULL, capture_output=True, text=True,
                              timeout=RUN_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        return f"still running after {RUN_TIMEOUT_S} s (tag it `<!-- not run: longer than 60 s -->`?)"
    if done.returncode == 0:
        return None
    tail = "\n".join((done.stdout + done.stderr).splitlines()[-15:])
    return f"exit status {done.returncode}:\n{tail}"


def run_blocks(pages, root=ROOT):
    """Runs each untagged shell block of `pages` once (in `root`); returns the problems and the
    tagged blocks (`page:line: reason`)."""
    problems, tagged, to_run = [], [], {}
    for page in pages:
        name = page.relative_to(root)
        for number, language, text, reason in shell_blocks(page, root):
            if language is None:
                problems.append(f"{name}:{number}: {reason}")
            elif reason is not None:
                tagged.append(f"{name}:{number}: {reason}")
            else:
                to_run.setdefault(commands(language, text), []).append(f"{name}:{number}")
    out = root / "out"
    if out.is_symlink() and not out.exists() and pathlib.Path(os.readlink(out)).name.startswith("hev-docs-"):
        out.unlink()  # the link of a check that was killed, to its removed folder
    with tempfile.TemporaryDirectory(prefix="hev-docs-") as tmp:
        linked = not out.exists() and not out.is_symlink()
        if linked:
            out.symlink_to(tmp, target_is_directory=True)
        try:
            for script, where in to_run.items():
                print(f"running the shell block of {', '.join(where)}", flush=True)
                why = run_block(script, root)
                if why:
                    problems.append(f"{where[0]}: the shell block fails: {why}")
        finally:
            if linked:
                out.unlink()
    return problems, tagged


def misindented_list_items(page, root=ROOT):
    """`page:line: why` for each list item nested by other than a multiple of 4 spaces under
    the first item of its list (a list ends at a heading or at a paragraph after a blank line)."""
    name = page.relative_to(root)
    problems, first, blank = [], None, False
    for number, line in prose_lines(page.read_text(encoding="utf-8")):
        indent = len(line) - len(line.lstrip(" "))
        m = LIST_ITEM.match(line)
        if m and (first is None or indent < first):
            first = indent
        elif m and (indent - first) % 4:
            problems.append(f"{name}:{number}: a list item indented by {indent - first} spaces "
                            "under its list: Python-Markdown nests one only at 4 (it renders "
                            "this one flat)")
        elif line.strip() and indent == 0 and (blank or HEADING.match(line)):
            first = None
        blank = not line.strip()
    return problems


def main(run=True):
    book = sorted((ROOT / "docs").rglob("*.md"))
    problems = []
    for page in [ROOT / "README.md", *book]:
        problems += broken_links(page)
    for page in book:
        problems += misindented_list_items(page)
    tagged = []
    if run:
        ran, tagged = run_blocks([ROOT / "README.md", *book])
        problems += ran
    for line in tagged:
        print(f"not run: {line}")
    for line in problems:
        print(line)
    print(f"check_docs: {len(problems)} problem(s)")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main(run="--no-run" not in sys.argv[1:]))
