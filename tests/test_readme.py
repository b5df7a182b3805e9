"""The README's Python examples run as written."""

import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"
BLOCKS = re.findall(r"```python\n(.*?)```", README.read_text(encoding="utf-8"), re.S)


@pytest.mark.parametrize("index", range(len(BLOCKS)))
def test_readme_example_runs(index, tmp_path, monkeypatch):
    if "not run by the tests" in BLOCKS[index].splitlines()[0]:
        pytest.skip("the example says it needs what this machine has not (e.g. SLURM)")
    monkeypatch.chdir(tmp_path)  # examples save model files in the working folder
    if "import pandas" in BLOCKS[index]:
        pytest.importorskip("pandas")  # a test dependency, not a dependency of cclearn
    exec(compile(BLOCKS[index], f"README.md example {index + 1}", "exec"), {})
