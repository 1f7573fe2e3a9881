"""The documentation stands on its own: every relative link of README.md and docs/ reaches a
file of the repository (and, into a Markdown page, one of its headings), and no tracked
file cites the development environment's specs (MODEL.md, ENGINE.md, STUDY.md), which are
not in the repository: docs/model.md and its neighbours are.

Needs only Python and git (no pyarrow or DuckDB).
"""

import os
import re
import subprocess
import unicodedata

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")
OUTSIDE_SPECS = re.compile(r"\b(MODEL|ENGINE|STUDY)\.md\b")


def _pages():
    pages = [os.path.join(ROOT, "README.md")]
    for base, _dirs, files in os.walk(os.path.join(ROOT, "docs")):
        pages += [os.path.join(base, f) for f in files if f.endswith(".md")]
    return sorted(pages)


def _slug(heading):
    """GitHub's anchor of a heading: lower case, punctuation dropped, spaces to hyphens."""
    text = re.sub(r"`|\*\*?|__", "", heading.strip()).lower()
    kept = "".join(c for c in text if c in " -_" or unicodedata.category(c)[0] in "LN")
    return kept.replace(" ", "-")


def _prose(path):
    """(line number, line) of a page outside its fenced code blocks."""
    fence = False
    with open(path, encoding="utf-8") as f:
        for no, line in enumerate(f, 1):
            if line.startswith("```"):
                fence = not fence
            elif not fence:
                yield no, line


def _anchors(path):
    anchors, seen = set(), {}
    for _no, line in _prose(path):
        m = re.match(r"#{1,6}\s+(.*?)\s*#*\s*$", line)
        if m:
            s = _slug(m.group(1))
            n = seen.get(s, 0)
            seen[s] = n + 1
            anchors.add(s if n == 0 else f"{s}-{n}")
    return anchors


def _links(path):
    for no, line in _prose(path):
        for m in LINK.finditer(line):
            yield no, m.group(1)


def test_every_relative_link_reaches_a_file_and_a_heading():
    bad = []
    for page in _pages():
        for no, target in _links(page):
            if re.match(r"[a-z]+:", target):  # https:, mailto:
                continue
            file_part, _, anchor = target.partition("#")
            dest = os.path.normpath(os.path.join(os.path.dirname(page), file_part)) if file_part else page
            where = f"{os.path.relpath(page, ROOT)}:{no}: {target}"
            if not dest.startswith(ROOT + os.sep) and dest != ROOT:
                bad.append(f"{where} (outside the repository)")
            elif not os.path.exists(dest):
                bad.append(f"{where} (no such file)")
            elif anchor and dest.endswith(".md") and anchor not in _anchors(dest):
                bad.append(f"{where} (no such heading)")
    assert not bad, "broken links:\n" + "\n".join(bad)


def _tracked_files():
    """The files git tracks; outside a git checkout (an exported tree), every file but the
    build's and the results' folders."""
    try:
        out = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, text=True, check=True)
        return [f for f in out.stdout.split("\0") if f]
    except (OSError, subprocess.CalledProcessError):
        files = []
        for base, dirs, names in os.walk(ROOT):
            dirs[:] = [d for d in dirs if d not in (".git", "target", "results")]
            files += [os.path.relpath(os.path.join(base, n), ROOT) for n in names]
        return files


def test_no_tracked_file_cites_the_specs_outside_the_repository():
    files = _tracked_files()
    this = os.path.relpath(os.path.abspath(__file__), ROOT)
    bad = []
    for rel in files:
        if rel == this:
            continue
        try:
            with open(os.path.join(ROOT, rel), encoding="utf-8") as f:
                text = f.read()
        except (UnicodeDecodeError, FileNotFoundError, IsADirectoryError):
            continue
        for no, line in enumerate(text.splitlines(), 1):
            if OUTSIDE_SPECS.search(line) or "../shared/MODEL" in line or "../shared/ENGINE" in line:
                bad.append(f"{rel}:{no}: {line.strip()[:100]}")
    assert not bad, "files citing documents outside the repository:\n" + "\n".join(bad)
