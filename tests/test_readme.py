"""The Python examples of the README and of the guides in docs/ run as written, and each
value they print with a number in the comment after it prints that number.

A block whose first line says "not run by the tests" (it needs SLURM, say) is skipped.
A commented value is compared with what the ``print`` on that line printed: the k-th
``print(`` line of a block with the k-th call of ``print``, to 5 % (the examples' numbers
are rounded to two or three digits; a value that moved more than that is out of date).
"""

import re
import textwrap
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
# the README, the getting-started page and the guides (docs/results/ is written by
# `cclearn reproduce` and holds no examples; docs/_build is the built site)
SOURCES = [ROOT / "README.md", *sorted(DOCS.glob("*.md")), *sorted(DOCS.glob("guides/*.md"))]
NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
PRINT_COMMENT = re.compile(rf"^\s*print\(.*#\s*(?P<value>{NUMBER})(?![\w.])")


def python_blocks(path: Path) -> list[str]:
    """The ```python blocks of a file, dedented (a block inside a list item is indented)."""
    blocks = re.findall(r"```python\n(.*?)```", path.read_text(encoding="utf-8"), re.S)
    return [textwrap.dedent(block) for block in blocks]


BLOCKS = [
    (path, index, block) for path in SOURCES for index, block in enumerate(python_blocks(path))
]


def commented_values(block: str) -> list[float | None]:
    """The number commented after each ``print(`` line, None where there is none."""
    values = []
    for line in block.splitlines():
        if line.lstrip().startswith("print("):
            match = PRINT_COMMENT.match(line)
            values.append(float(match["value"]) if match else None)
    return values


def test_sources_found():
    assert len(SOURCES) >= 10 and len(BLOCKS) >= 6, (SOURCES, len(BLOCKS))


def test_commented_values_are_read():
    block = "x = 1\nprint(x)   # 1\nprint(y)  # 1.3e-07 (paper: 2)\nprint(z)  # [1 2]\n"
    assert commented_values(block) == [1.0, 1.3e-07, None]


@pytest.mark.parametrize(
    ("path", "index", "block"),
    BLOCKS,
    ids=[f"{path.relative_to(ROOT)}-{index + 1}" for path, index, _ in BLOCKS],
)
def test_example_runs(path, index, block, tmp_path, monkeypatch):
    name = f"{path.relative_to(ROOT)} example {index + 1}"
    code = compile(block, name, "exec")  # even a block that is not run must be valid Python
    if "not run by the tests" in block.splitlines()[0]:
        pytest.skip("the example says it is not run by the tests (needs SLURM, or your data)")
    monkeypatch.chdir(tmp_path)  # examples save model files in the working folder
    if "import pandas" in block:
        pytest.importorskip("pandas")  # a test dependency, not a dependency of cclearn
    printed: list[tuple] = []
    namespace = {"print": lambda *args, **kwargs: printed.append(args)}
    exec(code, namespace)
    expected = commented_values(block)
    if not any(value is not None for value in expected):
        return
    assert len(printed) == len(expected), f"{name}: a print ran other than once per line"
    for value, args in zip(expected, printed, strict=True):
        if value is not None:
            got = float(np.asarray(args[0], dtype=float).item())
            assert got == pytest.approx(value, rel=0.05), f"{name}: printed {got}, says {value}"
