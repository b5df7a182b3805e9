"""The documentation's sources: links resolve, the API reference lists every public name,
the notation page and the code cite the paper's equations by their right numbers, and the
gallery's examples are what the gallery expects. (The site itself is built in .ci/run.)"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

import cclearn

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
GUIDES = [ROOT / "README.md", *sorted(DOCS.glob("*.md")), *sorted(DOCS.glob("guides/*.md"))]
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")
PAPERS = [parent / "shared" / "paper" for parent in ROOT.parents]


def relative_links(path: Path) -> list[str]:
    text = re.sub(r"```.*?```", "", path.read_text(encoding="utf-8"), flags=re.S)
    return [
        target
        for target in LINK.findall(text)
        if not re.match(r"[a-z]+:", target) and not target.startswith("#")
    ]


@pytest.mark.parametrize("path", GUIDES, ids=[str(p.relative_to(ROOT)) for p in GUIDES])
def test_relative_links_point_at_files(path):
    missing = [
        target
        for target in relative_links(path)
        if not (path.parent / target.split("#")[0]).exists()
    ]
    assert not missing, f"{path.relative_to(ROOT)} links to missing files: {missing}"


def test_links_are_found():
    assert len(relative_links(ROOT / "README.md")) >= 10


def test_readme_links_every_guide():
    links = {(ROOT / target).resolve() for target in relative_links(ROOT / "README.md")}
    guides = {p.resolve() for p in DOCS.glob("guides/*.md")} | {DOCS / "notation.md"}
    assert guides <= links, sorted(p.name for p in guides - links)


def test_every_guide_is_in_the_sites_table_of_contents():
    index = (DOCS / "index.md").read_text(encoding="utf-8")
    pages = [p.relative_to(DOCS).with_suffix("").as_posix() for p in GUIDES[1:]]
    missing = [page for page in pages if page != "index" and f"\n{page}\n" not in index]
    assert not missing, missing


def test_api_reference_lists_the_public_names():
    api = (DOCS / "api.rst").read_text(encoding="utf-8")
    listed = set(re.findall(r"^   (?:cclearn\.)?(\w+)$", api, re.M))
    listed |= set(re.findall(r"autodata:: cclearn\.(\w+)", api))
    public = {name for name in cclearn.__all__ if name != "__version__"}
    assert public - listed == set()
    assert {"metrics", "systems", "recordings", "experiments"} <= listed


def paper_equations() -> list[str]:
    for folder in PAPERS:
        if folder.is_dir():
            tex = "\n".join(p.read_text(encoding="utf-8") for p in sorted(folder.glob("*.tex")))
            blocks = re.findall(r"\\begin\{equation\}(.*?)\\end\{equation\}", tex, re.S)
            return [(re.findall(r"\\label\{(?:equ:)?([^}]*)\}", b) or [""])[0] for b in blocks]
    pytest.skip("the paper (shared/paper/) is not beside this checkout")


def test_notation_page_numbers_the_papers_equations():
    labels = paper_equations()
    rows = re.findall(
        r"^\| \((\d+)\) \| (?:`([^`]+)`|\(unlabelled\)) \|",
        (DOCS / "notation.md").read_text(encoding="utf-8"),
        re.M,
    )
    assert [int(n) for n, _ in rows] == list(range(1, len(labels) + 1))
    assert [label for _, label in rows] == labels


def test_code_cites_equations_by_the_right_number():
    # "eq. (9) ``learn-n-with-tasks``" (or with single back-quotes, or none in messages)
    labels = paper_equations()
    cited = re.compile(r"eqs?\. \((\d+)\)[\s`]*([A-Za-z][\w:=-]*)")
    wrong = []
    for path in [*sorted((ROOT / "src").rglob("*.py")), *GUIDES]:
        for number, label in cited.findall(path.read_text(encoding="utf-8")):
            if label in labels and labels[int(number) - 1] != label:
                wrong.append(f"{path.relative_to(ROOT)}: eq. ({number}) {label}")
    assert not wrong, wrong


EXAMPLES = sorted((ROOT / "examples").glob("plot_*.py"))


def test_gallery_has_examples():
    assert len(EXAMPLES) >= 3 and (ROOT / "examples" / "README.rst").is_file()


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.name for p in EXAMPLES])
def test_example_opens_with_a_titled_docstring(path):
    docstring = ast.get_docstring(ast.parse(path.read_text(encoding="utf-8")))
    assert docstring, path.name
    title, underline = docstring.splitlines()[:2]
    assert title and set(underline) == {"="} and len(underline) >= len(title), path.name


def test_the_results_guide_quotes_the_rows_the_tables_tool_prints_from_the_results():
    """docs/guides/results.md's Tables 1 and 2 (dt 0.05 s and 0.1 s) are the rows that
    tools/results_tables.py prints from docs/results/: a regenerated result that the guide
    does not quote fails here."""
    import importlib.util

    spec = importlib.util.spec_from_file_location(
        "results_tables", ROOT / "tools" / "results_tables.py"
    )
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    guide = (DOCS / "guides" / "results.md").read_text(encoding="utf-8")
    tables = tool.tables(DOCS / "results")
    assert [len(rows) for rows in tables.values()] == [6, 9, 9]
    for name, rows in tables.items():
        missing = [row for row in rows if row not in guide]
        assert not missing, f"{name}: the guide does not quote {missing}"
