"""Resumable experiment runs (``cclearn.experiments._checkpoint``, ``reproduce --checkpoint``)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from cclearn.experiments import _checkpoint
from cclearn.experiments._common import RunClock, run_time_text, run_trials

CALLS: list[int] = []


def counted_trial(seed: int, *, scale: float = 1.0) -> dict:
    """A trial whose every run is recorded (n_jobs=1 runs it in this process)."""
    CALLS.append(seed)
    rng = np.random.default_rng(seed)
    return {
        "value": float(rng.normal()) * scale,
        "array": rng.normal(size=(2, 3)),
        "count": np.int64(seed % 7),
        "pair": (seed, "s"),
        "missing": float("nan"),
    }


def opaque_trial(seed: int) -> dict:
    return {"object": object()}


def _same(a, b) -> bool:
    if type(a) is not type(b):
        return False
    if isinstance(a, np.ndarray):
        return a.dtype == b.dtype and a.shape == b.shape and np.array_equal(a, b, equal_nan=True)
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, float) and np.isnan(a):
        return np.isnan(b)
    if isinstance(a, np.floating) and np.isnan(a):
        return bool(np.isnan(b))
    return a == b


arrays = hnp.arrays(
    dtype=st.sampled_from([np.float64, np.float32, np.int64, np.int32, np.bool_]),
    shape=hnp.array_shapes(min_dims=0, max_dims=3, max_side=3),
)
leaves = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(2**70), 2**70),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=5),
    arrays,
    st.floats(width=32).map(np.float32),
    st.integers(-(2**31), 2**31 - 1).map(np.int64),
)
values = st.recursive(
    leaves,
    lambda inner: st.one_of(
        st.lists(inner, max_size=3),
        st.lists(inner, max_size=3).map(tuple),
        st.dictionaries(st.text(max_size=4), inner, max_size=3),
    ),
    max_leaves=12,
)


@settings(max_examples=200, deadline=None, derandomize=True)
@given(values)
def test_codec_round_trips_types_and_bits(value):
    text = json.dumps(_checkpoint.encode(value), allow_nan=False)
    assert _same(_checkpoint.decode(json.loads(text)), value)


@pytest.mark.parametrize(
    "value", [object(), {1: 2.0}, np.array(["a"]), {"__cclearn__": 1}, np.complex128(1j)]
)
def test_codec_refuses_what_json_cannot_hold(value):
    with pytest.raises(TypeError):
        _checkpoint.encode(value)


def test_run_trials_resumes_and_reruns_only_what_changed(tmp_path):
    seeds = [3, 5, 8]
    CALLS.clear()
    with _checkpoint.trial_checkpoint(tmp_path):
        first = run_trials(counted_trial, seeds, n_jobs=1, progress=False, scale=2.0)
    assert CALLS == seeds and len(list(tmp_path.glob("*.json"))) == 3
    assert _same(first, run_trials(counted_trial, seeds, n_jobs=1, progress=False, scale=2.0))

    CALLS.clear()
    with _checkpoint.trial_checkpoint(tmp_path):
        again = run_trials(counted_trial, seeds, n_jobs=1, progress=False, scale=2.0)
        assert CALLS == [] and _same(again, first)
        # a lost file and a file cut short: those two trials run again, in order
        files = sorted(tmp_path.glob("*.json"))
        keys = [_checkpoint.trial_key(counted_trial, s, {"scale": 2.0}) for s in seeds]
        (tmp_path / f"{keys[0]}.json").unlink()
        (tmp_path / f"{keys[2]}.json").write_text('{"key": "', encoding="utf-8")
        resumed = run_trials(counted_trial, seeds, n_jobs=1, progress=False, scale=2.0)
        assert CALLS == [3, 8] and _same(resumed, first)
        assert len(files) == 3
        # other arguments are other trials
        CALLS.clear()
        run_trials(counted_trial, seeds, n_jobs=1, progress=False, scale=3.0)
        assert CALLS == seeds
    # outside the block nothing is read or written
    CALLS.clear()
    run_trials(counted_trial, seeds, n_jobs=1, progress=False, scale=2.0)
    assert CALLS == seeds


def test_changed_code_runs_every_trial_again(tmp_path, monkeypatch):
    with _checkpoint.trial_checkpoint(tmp_path):
        run_trials(counted_trial, [1, 2], n_jobs=1, progress=False)
        CALLS.clear()
        monkeypatch.setattr(_checkpoint, "code_fingerprint", lambda: "edited")
        run_trials(counted_trial, [1, 2], n_jobs=1, progress=False)
    assert CALLS == [1, 2]


def test_fingerprint_covers_the_package_sources():
    fingerprint = _checkpoint.code_fingerprint()
    assert len(fingerprint) == 64 and fingerprint == _checkpoint.code_fingerprint()


def test_unstorable_results_warn_and_still_come_back(tmp_path):
    with _checkpoint.trial_checkpoint(tmp_path), pytest.warns(RuntimeWarning, match="JSON"):
        results = run_trials(opaque_trial, [1, 2], n_jobs=1, progress=False)
    assert len(results) == 2 and not list(tmp_path.glob("*.json"))


def test_checkpoint_on_a_file_is_refused(tmp_path):
    target = tmp_path / "file"
    target.write_text("x", encoding="utf-8")
    with pytest.raises(ValueError, match="is a file"):
        with _checkpoint.trial_checkpoint(target):
            pass


def cclearn(*args) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "cclearn.cli", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=300,
    )


def test_reproduce_checkpoint_resumes_with_the_same_numbers(tmp_path):
    args = ["reproduce", "rank", "--trials", "2", "--jobs", "1", "--checkpoint"]
    store = tmp_path / "trials"
    first = cclearn(*args, store, "--out", tmp_path / "a")
    assert first.returncode == 0, first.stderr
    saved = sorted(store.glob("*.json"))
    assert len(saved) == 2
    stamps = [path.stat().st_mtime_ns for path in saved]
    second = cclearn(*args, store, "--out", tmp_path / "b")
    assert second.returncode == 0, second.stderr
    assert [path.stat().st_mtime_ns for path in sorted(store.glob("*.json"))] == stamps
    a = json.loads((tmp_path / "a" / "rank.json").read_text(encoding="utf-8"))
    b = json.loads((tmp_path / "b" / "rank.json").read_text(encoding="utf-8"))
    counts = [(run.pop("trials_run"), run.pop("trials_read_back")) for run in (a, b)]
    assert counts == [(2, 0), (0, 2)]
    a.pop("seconds"), b.pop("seconds")
    assert a == b
    # the report says that the second run's time is not the trials'
    assert "trials read back" not in (tmp_path / "a" / "rank.md").read_text(encoding="utf-8")
    report = (tmp_path / "b" / "rank.md").read_text(encoding="utf-8")
    assert "(2 of 2 trials read back from the checkpoint, not run)." in report


def test_run_clock_counts_the_trials_run_and_read_back(tmp_path):
    with _checkpoint.trial_checkpoint(tmp_path):
        first = RunClock()
        run_trials(counted_trial, [1, 2, 3], n_jobs=1, progress=False)
        nested = RunClock()  # a run inside a run counts only its own trials
        run_trials(counted_trial, [1, 4], n_jobs=1, progress=False)
        inner, outer = nested.summary(), first.summary()
    assert (inner["trials_run"], inner["trials_read_back"]) == (1, 1)
    assert (outer["trials_run"], outer["trials_read_back"]) == (4, 1)
    assert outer["seconds"] >= inner["seconds"] >= 0.0
    assert "read back" in run_time_text(inner) and run_time_text(inner).startswith("Run time")
    plain = {"seconds": 12.34, "trials_run": 5, "trials_read_back": 0}
    assert run_time_text(plain) == "Run time 12.3 s"
    assert run_time_text({"seconds": 1.0}, capital=False) == "run time 1.0 s"  # older JSON
    assert run_time_text({"seconds": 0.0, "trials_run": 1, "trials_read_back": 3}) == (
        "Run time 0.0 s (3 of 4 trials read back from the checkpoint, not run)"
    )


def test_compare_results_skips_the_run_counts(tmp_path):
    tool = Path(__file__).resolve().parents[1] / "tools" / "compare_results.py"
    if not tool.is_file():
        pytest.skip("tools/compare_results.py is not in this tree")
    for name, extra in (("old", {}), ("new", {"trials_run": 0, "trials_read_back": 2})):
        (tmp_path / name).mkdir()
        content = {"seconds": 1.0, "nppe": {"mean": 0.5}, **extra}
        (tmp_path / name / "x.json").write_text(json.dumps(content), encoding="utf-8")
    same = subprocess.run(
        [sys.executable, tool, tmp_path / "old", tmp_path / "new"], capture_output=True, text=True
    )
    assert same.returncode == 0 and "same" in same.stdout, same.stdout + same.stderr
    (tmp_path / "new" / "x.json").write_text(json.dumps({"nppe": {"mean": 0.6}}), encoding="utf-8")
    differ = subprocess.run(
        [sys.executable, tool, tmp_path / "old", tmp_path / "new"], capture_output=True, text=True
    )
    assert differ.returncode == 1, differ.stdout


def test_compare_results_lists_the_summary_values_that_differ(tmp_path):
    tool = Path(__file__).resolve().parents[1] / "tools" / "compare_results.py"
    if not tool.is_file():
        pytest.skip("tools/compare_results.py is not in this tree")
    tables = {"old": (0.5, [1.0, 2.0], 3), "new": (0.6, [1.0, 2.5], 3)}
    for name, (mean, trials, rank) in tables.items():
        (tmp_path / name).mkdir()
        content = {"nppe": {"mean": mean, "trials": trials}, "rank": rank}
        (tmp_path / name / "x.json").write_text(json.dumps(content), encoding="utf-8")
    listed = subprocess.run(
        [sys.executable, tool, tmp_path / "old", tmp_path / "new", "--list"],
        capture_output=True,
        text=True,
    )
    assert listed.returncode == 1, listed.stdout + listed.stderr
    lines = [line.split() for line in listed.stdout.splitlines() if line.startswith("  ")]
    # the mean, with both sides; not the per-trial list, nor the equal rank
    assert lines == [["/nppe/mean", "0.5", "0.6", f"{0.1 / 0.6:.2g}"]], listed.stdout


def test_reproduce_checkpoint_on_a_file_exits_2(tmp_path):
    target = tmp_path / "file"
    target.write_text("x", encoding="utf-8")
    result = cclearn("reproduce", "rank", "--checkpoint", target, "--out", tmp_path / "out")
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert "Traceback" not in result.stderr and len(lines) == 1, result.stderr
    assert lines[0].startswith("cclearn: error: ") and "file" in lines[0]
