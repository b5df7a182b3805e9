"""The step-2 comparison runner: layout, shared step 1 and what each method achieves."""

from __future__ import annotations

import json

import pytest

from cclearn.experiments import compare


@pytest.fixture(scope="module")
def content(tmp_path_factory):
    folder = tmp_path_factory.mktemp("compare")
    summary = compare.run(
        folder,
        trials=2,
        jobs=2,
        policies=("linear", "limit_cycle"),
        constraints=("xz",),
        n_trajectories=8,
        arm_basis=15,
        progress=False,
    )
    for suffix in (".md", ".png"):
        assert (folder / f"compare{suffix}").stat().st_size > 0
    on_disk = json.loads((folder / "compare.json").read_text())
    assert on_disk == json.loads(json.dumps(summary))
    return on_disk, (folder / "compare.md").read_text()


def _entries(content):
    for policy, entry in content["toy"].items():
        for source, by_method in entry["constant"].items():
            for method, value in by_method.items():
                yield ("toy", policy, "constant", source, method), value
    for constraint, entry in content["arm"].items():
        for model in compare.ARM_MODELS:
            for source, by_method in entry[model].items():
                for method, value in by_method.items():
                    yield ("arm", constraint, model, source, method), value


def test_layout(content):
    content, _ = content
    assert content["trials"] == 2 and content["seed"] == 0
    assert set(content["toy"]) == {"linear", "limit_cycle"} and set(content["arm"]) == {"xz"}
    keys = [key for key, _ in _entries(content)]
    assert len(keys) == 2 * 2 * 2 + 2 * 2 * 2  # (problems × models) × sources × methods
    for _, value in _entries(content):
        for metric in ("nppe", "npoe", "seconds"):
            assert set(value[metric]) == {"mean", "sd", "median", "failed"}
            assert value[metric]["mean"] >= 0
        assert len(value["n_constraints"]) == 2
        assert 0.0 <= value["s_correct"] <= 1.0


def test_true_components_are_fitted_exactly_by_both_methods(content):
    content, _ = content
    for key, value in _entries(content):
        if key[3] != "true":
            continue
        assert value["s_correct"] == 1.0, key
        if key[2] in ("constant", "lambda"):  # representable exactly: machine precision
            assert value["nppe"]["mean"] < 1e-20, key
        else:
            assert value["nppe"]["mean"] < 0.1, key


def test_both_methods_share_step_one(content):
    """On the toy, both methods find the same constant row from the same learnt ũ_ns."""
    content, _ = content
    for policy in ("linear", "limit_cycle"):
        learnt = content["toy"][policy]["constant"]["learnt"]
        iterative, closed = learnt["iterative"]["per_trial"], learnt["closed_form"]["per_trial"]
        for a, b in zip(iterative["nppe"], closed["nppe"], strict=True):
            assert b == pytest.approx(a, rel=1e-3, abs=1e-12)


def test_markdown_has_every_row(content):
    content, text = content
    lines = [line for line in text.splitlines() if line.startswith("| ")]
    assert len(lines) == 1 + len(list(_entries(content)))
    assert "closed form" in text and "iterative (LM)" in text and "learn Λ" in text


def test_trials_are_reproducible():
    first = compare.toy_compare_trial(5, "limit_cycle", n_train=60, n_test=30)
    again = compare.toy_compare_trial(5, "limit_cycle", n_train=60, n_test=30)
    for source in compare.SOURCES:
        for method in compare.METHODS:
            assert (
                first["constant"][source][method]["nppe"]
                == again["constant"][source][method]["nppe"]
            )
