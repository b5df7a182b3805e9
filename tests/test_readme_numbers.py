"""Every number the README prints has a source, and agrees with it.

The README's prose (everything outside fenced code blocks, inline code spans and link
targets) is scanned for numbers. Each must be claimed by one rule below, which checks it
against its source: the JSON files that ``cclearn reproduce`` wrote to docs/results/, the
paper's LaTeX source, or the package itself. A number that no rule claims fails the test,
so a new number comes with its source. The results table is checked cell by cell against
the JSON, at the precision it shows. (The README's Python example checks its printed values
in tests/test_readme.py.)
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Callable
from pathlib import Path

import pytest

import cclearn

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
RESULTS = ROOT / "docs" / "results"
PAPERS = [parent / "shared" / "paper" for parent in ROOT.parents]
NUMBER = re.compile(r"(?<![\w.])[-+]?(?:\d+\.\d+|\d+)(?:e[-+]?\d+)?(?![\w.]*\w)")


def results(name: str) -> dict:
    return json.loads((RESULTS / f"{name}.json").read_text(encoding="utf-8"))


def paper_text() -> str:
    for folder in PAPERS:
        if folder.is_dir():
            return "\n".join(p.read_text(encoding="utf-8") for p in sorted(folder.glob("*.tex")))
    pytest.skip("the paper (shared/paper/) is not beside this checkout")


def paper_sections() -> dict[str, str]:
    """Section numbers of the paper ('4', '4.3') to their titles."""
    numbers: dict[str, str] = {}
    section = subsection = 0
    for kind, title in re.findall(r"\\(section|subsection)\{([^}]*)\}", paper_text()):
        if kind == "section":
            section, subsection = section + 1, 0
            numbers[str(section)] = title
        else:
            subsection += 1
            numbers[f"{section}.{subsection}"] = title
    return numbers


def paper_equations() -> list[str]:
    """Labels of the paper's numbered equations, in order (equation 1 first)."""
    blocks = re.findall(r"\\begin\{equation\}(.*?)\\end\{equation\}", paper_text(), re.S)
    return [(re.findall(r"\\label\{(?:equ:)?([^}]*)\}", b) or [""])[0] for b in blocks]


def agrees(shown: str, value: float) -> bool:
    """``shown`` is ``value`` rounded to the digits shown (e.g. '0.0096', '2e-07', '~1e-11')."""
    text = shown.lstrip("~")
    mantissa = text.lower().split("e")[0]
    digits = len(mantissa.replace(".", "").replace("-", "").lstrip("0")) or 1
    return math.isclose(float(text), float(f"{value:.{digits - 1}e}"), rel_tol=1e-12)


# --- prose: one rule per kind of number; each returns the values the number may take -----


def _paper_section(match: re.Match) -> bool:
    titles = {"4": "Evaluation", "4.3": "Three Link Planar Arm"}
    return paper_sections().get(match["n"]) == titles.get(match["n"], "?")


def _paper_equation(match: re.Match) -> bool:
    labels = {"12": "NPPE"}
    n = int(match["n"])
    return paper_equations()[n - 1] == labels.get(match["n"], "?")


def _paper_scale(match: re.Match) -> bool:
    # the paper's tables are given "(mean ± s.d.) × 10^{-2}"; ×10⁻² is undone by dividing by 100
    return paper_text().count(r"\times10^{-2}") >= 2 and match["n"] in ("10", "100")


def _trials(match: re.Match) -> bool:
    return int(match["n"]) == results("toy")["trials"] == results("arm")["trials"]


def _toy_points(match: re.Match) -> bool:
    return int(match["n"]) == results("toy")["n_samples"]


def _arm(key: str) -> Callable[[re.Match], bool]:
    return lambda match: float(match["n"]) == results("arm")[key]


def _year(match: re.Match) -> bool:
    return f"({match['n']})" in (cclearn.__doc__ or "")


def _licence(match: re.Match) -> bool:
    pyproject = (ROOT / "pyproject.toml").read_text(encoding="utf-8")  # no tomllib on 3.10
    return f'license = "BSD-{match["n"]}-Clause"' in pyproject


def _surfaces(*keys: str) -> Callable[[re.Match], bool]:
    """A figure of ``cclearn reproduce surfaces``, state-dependent fit with the held-out rule."""

    def check(match: re.Match) -> bool:
        entry = results("surfaces")["summary"]["state-dependent, held-out rule"]["all"]
        for key in keys:
            entry = entry[key]
        return agrees(match["n"], entry)

    return check


def _surface_recordings(match: re.Match) -> bool:
    return int(match["n"]) == results("surfaces")["n_trials"]


def _lwr(kind: str) -> Callable[[re.Match], bool]:
    """A figure of ``cclearn reproduce lwr`` for cclearn's learn Λ (``refine="rank"``)."""

    def check(match: re.Match) -> bool:
        content = results("lwr")
        entries = [content[c] for c in _LWR_CONSTRAINTS]
        met = [
            e
            for e in entries
            if e["lambda_refined"]["s_right"] >= content["goal"]["s_right"]
            and e["lambda_refined"]["nppe"]["mean"] < content["goal"]["nppe"]
        ]
        value = {
            "trials": content["trials"],
            "right": sum(
                round(e["lambda_refined"]["s_right"] * content["trials"]) for e in entries
            ),
            "fits": content["trials"] * len(entries),
            "goal_share": 100 * content["goal"]["s_right"],
            "goal_nppe": content["goal"]["nppe"],
            "worst_met": max(e["lambda_refined"]["nppe"]["mean"] for e in met),
        }[kind]
        return agrees(match["n"], value) if isinstance(value, float) else int(match["n"]) == value

    return check


_LWR_CONSTRAINTS = ("normal", "position", "wiping", "position_yaw", "position_tilt")


def _kinematics_timing(match: re.Match) -> bool:
    """The Jacobian timing, as the arms guide reports ``benchmarks/kinematics.py``."""
    guide = (ROOT / "docs" / "guides" / "arms.md").read_text(encoding="utf-8")
    found = re.search(
        r"([\d,]+) Jacobians of a 7-joint arm take ([\d.]+) s in one\s+`SerialChain.jacobian` "
        r"call against ([\d.]+) s",
        guide,
    )
    # the README says "a hundred thousand" for the guide's 100,000
    return found is not None and found[1] == "100,000" and match["n"] in {found[2], found[3]}


RULES: list[tuple[str, Callable[[re.Match], bool]]] = [
    (r"§(?P<n>\d+(?:\.\d+)?)", _paper_section),
    (r"eq\. \((?P<n>\d+)\)", _paper_equation),
    (r"×(?P<n>10)⁻²", _paper_scale),
    (r"divided by (?P<n>100)", _paper_scale),
    (r"over (?P<n>\d+) trials", _trials),
    (r"(?P<n>\d+) training and \d+ test points", _toy_points),
    (r"\d+ training and (?P<n>\d+) test points", _toy_points),
    (r"(?P<n>\d+) training and \d+ test trajectories", _arm("n_trajectories")),
    (r"\d+ training and (?P<n>\d+) test trajectories", _arm("n_trajectories")),
    (r"dt (?P<n>[\d.]+) s", _arm("dt")),
    (r"(?P<n>\d+) basis functions", _arm("n_basis")),
    (r"Formulation\", (?P<n>\d{4})\.", _year),
    (r"BSD (?P<n>\d)-Clause", _licence),
    (r"in (?P<n>\d+) of \d+ recordings", _surfaces("s_right")),
    (r"in \d+ of (?P<n>\d+) recordings", _surface_recordings),
    (r"a median\s+(?P<n>[\d.]+)° from the true ones", _surfaces("true_angle", "median")),
    (r"largest (?P<n>[\d.]+)°", _surfaces("true_angle", "max")),
    (r"In (?P<n>\d+) trials per constraint", _lwr("trials")),
    (r"S right in (?P<n>\d+) of \d+ fits", _lwr("right")),
    (r"S right in \d+ of (?P<n>\d+) fits", _lwr("fits")),
    (r"at least (?P<n>\d+) % of the\s+trials", _lwr("goal_share")),
    (r"learn-Λ NPPE below (?P<n>[\d.]+)", _lwr("goal_nppe")),
    (r"NPPE means of at\s+most (?P<n>[\d.e-]+) there", _lwr("worst_met")),
    (r"take (?P<n>[\d.]+) s in one call", _kinematics_timing),
    (r"against (?P<n>[\d.]+) s through its", _kinematics_timing),
]


def prose(text: str) -> str:
    """The README without fenced code, inline code, link targets and the results table
    (each replaced by spaces of the same length, so positions are kept)."""
    blank = lambda match: re.sub(r"[^\n]", " ", match.group())  # noqa: E731
    text = re.sub(r"```.*?```", blank, text, flags=re.S)
    text = re.sub(r"^    .*$", blank, text, flags=re.M)  # indented code (the model's formula)
    text = re.sub(r"`[^`\n]*`", blank, text)
    text = re.sub(r"\]\([^)\s]*\)", blank, text)
    return re.sub(r"^\|.*\|$", blank, text, flags=re.M)


def test_every_number_in_the_prose_has_a_checked_source():
    text = prose(README.read_text(encoding="utf-8"))
    claimed: dict[int, str] = {}
    failures = []
    for pattern, check in RULES:
        for match in re.finditer(pattern, text):
            claimed[match.start("n")] = pattern
            if not check(match):
                failures.append(f"{match.group()!r} disagrees with its source ({pattern})")
    unclaimed = [
        f"{m.group()!r} in {text[max(0, m.start() - 30) : m.end() + 30].strip()!r}"
        for m in NUMBER.finditer(text)
        if m.start() not in claimed
    ]
    assert not failures, failures
    assert not unclaimed, f"numbers with no source (add a rule or remove them): {unclaimed}"


def test_the_rules_see_numbers_and_fail_on_a_wrong_one():
    # the scanner finds the numbers a README sentence would hold, and a rule can fail
    assert [m.group() for m in NUMBER.finditer("at dt 0.05 s, 1e-05 ± 2e-05, §4.3")] == [
        "0.05",
        "1e-05",
        "2e-05",
        "4.3",
    ]
    assert not _arm("dt")(re.match(r"dt (?P<n>[\d.]+) s", "dt 0.1 s"))
    assert agrees("0.0096", 0.009552) and not agrees("0.0096", 0.0091)
    assert agrees("2e-07", 2.0e-07) and agrees("~1e-11", 1.0000000000000001e-11)


# --- the results table --------------------------------------------------------------------

ROWS = {
    "toy, linear policy": ("toy", "linear", None),
    "toy, limit-cycle policy": ("toy", "limit_cycle", None),
    "toy, sinusoidal policy": ("toy", "sinusoidal", None),
    **{
        f"arm ({name}), learn {symbol}": ("arm", constraint, method)
        for constraint, name in [("xz", "x, z"), ("xtheta", "x, θ"), ("ztheta", "z, θ")]
        for method, symbol in [("alpha", "α"), ("lambda", "Λ")]
    },
}
COLUMNS = ["cclearn", "paper's method, here", "paper"]


def table_rows() -> dict[str, list[str]]:
    lines = README.read_text(encoding="utf-8").splitlines()
    start = lines.index("| problem | " + " | ".join(COLUMNS) + " |")
    rows = {}
    for line in lines[start + 2 :]:
        if not line.startswith("|"):
            break
        cells = [cell.strip() for cell in line.strip("|").split("|")]
        rows[cells[0]] = cells[1:]
    return rows


def sources(experiment: str, problem: str, method: str | None) -> list[dict]:
    """The NPPE entries (mean, sd) behind the three columns of one row."""
    data = results(experiment)
    if experiment == "toy":
        own = data[problem]
        return [own["selected"]["nppe"], own["paper"]["nppe"], data["paper"][problem]["nppe"]]
    own = data[problem]
    return [
        own["refined"][method]["nppe"],
        own["paper"][method]["nppe"],
        data["paper"][problem][method]["nppe"],
    ]


def test_results_table_has_every_row():
    assert list(table_rows()) == list(ROWS)


@pytest.mark.parametrize("row", list(ROWS))
def test_results_table_matches_the_json(row):
    cells = table_rows()[row]
    for column, cell, entry in zip(COLUMNS, cells, sources(*ROWS[row]), strict=True):
        parts = [part.strip() for part in cell.split("±")]
        assert agrees(parts[0], entry["mean"]), f"{row}, {column}: {cell} against {entry}"
        if entry.get("sd") is None:
            assert len(parts) == 1 and parts[0].startswith("~"), (row, column, cell)
        else:
            assert len(parts) == 2 and agrees(parts[1], entry["sd"]), (row, column, cell)


def test_the_claim_under_the_table():
    # "cclearn is at or below the paper's mean in every row"
    assert "at or below the paper's mean in every\nrow;" in README.read_text(encoding="utf-8")
    above = [
        row for row, spec in ROWS.items() if sources(*spec)[0]["mean"] > sources(*spec)[2]["mean"]
    ]
    assert above == []


def test_the_toy_basis_choice_named_above_the_table():
    # in inline code, so not scanned as prose, but a number of the results all the same
    chosen = re.search(r"`n_basis=\(([\d, ]+)\)`", README.read_text(encoding="utf-8"))
    assert chosen, "the README names the toy's basis choice"
    numbers = [int(n) for n in chosen[1].split(",")]
    assert numbers == results("toy")["selected_basis"]["n_basis"]
