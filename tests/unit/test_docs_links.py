"""README.md and docs/*.md: every link to a local file or a #heading resolves, and the README
stays a front door (under 400 lines). Anchors follow GitHub's rule: the heading's text in lower
case, punctuation removed, spaces to '-', a repeated heading suffixed -1, -2, ...; explicit
`<a id="...">` anchors count too."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
README_MAX_LINES = 400

_FENCE = re.compile(r"^\s*(```|~~~)")
_LINK = re.compile(r"!?\[(?:[^\[\]]|\[[^\]]*\])*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
_HEADING = re.compile(r"^ {0,3}(#{1,6})\s+(.*?)\s*#*\s*$")
_HTML_ID = re.compile(r"<a\s+(?:id|name)=\"([^\"]+)\"")


def doc_files() -> list[Path]:
    return [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def _prose_lines(text: str) -> list[tuple[int, str]]:
    """(line number, line) outside fenced code blocks."""
    out, fenced = [], False
    for n, line in enumerate(text.splitlines(), 1):
        if _FENCE.match(line):
            fenced = not fenced
            continue
        if not fenced:
            out.append((n, line))
    return out


def slug(heading: str) -> str:
    """GitHub's anchor for a heading's text."""
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", heading)  # a link renders as its text
    text = re.sub(r"<[^>]+>", "", text).strip().lower()
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def anchors(path: Path) -> set[str]:
    found: set[str] = set()
    seen: dict[str, int] = {}
    for _, line in _prose_lines(path.read_text()):
        found.update(_HTML_ID.findall(line))
        m = _HEADING.match(line)
        if m:
            s = slug(m.group(2))
            k = seen.get(s, 0)
            seen[s] = k + 1
            found.add(s if k == 0 else f"{s}-{k}")
    return found


def local_links(path: Path) -> list[tuple[int, str]]:
    """(line number, target) of every link that is not to another site."""
    out = []
    for n, line in _prose_lines(path.read_text()):
        line = re.sub(r"`[^`]*`", "", line)  # code spans are not links
        for target in _LINK.findall(line):
            if not re.match(r"[a-z][a-z0-9+.-]*:", target, re.I):  # http:, mailto:, ...
                out.append((n, target))
    return out


def broken_links(files: list[Path], root: Path = ROOT) -> list[str]:
    bad = []
    for f in files:
        for n, target in local_links(f):
            file_part, _, anchor = target.partition("#")
            dest = (f.parent / file_part).resolve() if file_part else f
            where = f"{f.relative_to(root)}:{n}: {target}"
            if not dest.exists():
                bad.append(f"{where} (no file {file_part})")
            elif anchor and dest.suffix == ".md" and anchor not in anchors(dest):
                bad.append(f"{where} (no heading #{anchor} in {file_part or f.name})")
    return bad


def test_slug_follows_githubs_rule():
    assert slug("Who is in charge: the pilot and PX4, always") == \
        "who-is-in-charge-the-pilot-and-px4-always"
    assert slug("Robustness maps and gains search: `offboard sweep`, `offboard tune` (Dask)") == \
        "robustness-maps-and-gains-search-offboard-sweep-offboard-tune-dask"
    assert slug("Section 6.4 / Table 2 in the simulator") == "section-64--table-2-in-the-simulator"


def test_a_broken_link_is_named(tmp_path):
    (tmp_path / "a.md").write_text("# Top\n\n## Sub part\n\n[ok](#sub-part) [ok](b.md#b) "
                                   "[bad](#nowhere) [bad](c.md) [bad](b.md#x)\n"
                                   "```\n[in code](#ignored)\n```\n[site](https://x.org/#y)\n")
    (tmp_path / "b.md").write_text('<a id="b"></a>text\n')
    bad = broken_links([tmp_path / "a.md"], root=tmp_path)
    assert [b.split(": ", 1)[1].split(" ")[0] for b in bad] == ["#nowhere", "c.md", "b.md#x"]


def test_every_local_link_and_anchor_in_the_docs_resolves():
    bad = broken_links(doc_files())
    assert not bad, "broken links:\n" + "\n".join(bad)


def test_readme_stays_a_front_door():
    n = len((ROOT / "README.md").read_text().splitlines())
    assert n < README_MAX_LINES, f"README.md: {n} lines, move detail to docs/"
