"""The experiment runners (of ``cclearn reproduce`` and ``cclearn demo``) and their figures,
end to end with few trials."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from numpy.testing import assert_allclose

import cclearn
from cclearn.cli._reproduce import reproduce_names
from cclearn.experiments import (
    EXPERIMENTS,
    arm,
    demo,
    rank,
    sweep_noise,
    sweep_size,
    toy,
    trajectories,
)
from cclearn.experiments._common import plot_errors, split_seed, summarise, trial_seeds
from cclearn.systems import ThreeLinkArm, make_arm

# small arm problems keep the suite fast; the bounds still fail for a broken learner
ARM_SMALL = {"n_trajectories": 10, "n_basis": 30}


def _load(folder, name):
    for suffix in (".md", ".png"):
        assert (folder / f"{name}{suffix}").stat().st_size > 0
    return json.loads((folder / f"{name}.json").read_text())


def _is_summary(entry) -> bool:
    return set(entry) == {"mean", "sd", "median", "failed"} and all(
        isinstance(v, float) for v in entry.values()
    )


def test_trial_seeds_are_independent_of_the_number_of_jobs_and_reproducible():
    assert trial_seeds(3, 4) == trial_seeds(3, 4)
    assert len(set(trial_seeds(3, 4))) == 4
    assert trial_seeds(3, 4) != trial_seeds(4, 4)
    assert len(set(split_seed(trial_seeds(0, 1)[0], 3))) == 3
    with pytest.raises(ValueError, match="at least 1"):
        trial_seeds(0, 0)


def test_summarise_uses_the_sample_standard_deviation():
    assert summarise([1.0, 3.0]) == {
        "mean": 2.0,
        "sd": pytest.approx(np.sqrt(2.0)),
        "median": 2.0,
        "failed": 0.0,
    }
    assert summarise([5.0]) == {"mean": 5.0, "sd": 0.0, "median": 5.0, "failed": 0.0}


def test_summarise_counts_trials_far_above_the_median_as_failed():
    assert summarise([1.0, 1.2, 0.9, 50.0])["failed"] == 0.25
    # rounding-level errors never count as failures
    assert summarise([1e-30, 1e-31, 1e-20, 2e-30])["failed"] == 0.0


def test_toy_layout_and_accuracy(tmp_path):
    summary = toy.run(tmp_path, trials=2, jobs=2, progress=False)
    content = _load(tmp_path, "toy")
    assert content == json.loads(json.dumps(summary))
    assert content["trials"] == 2 and content["seed"] == 0
    assert isinstance(content["seconds"], float)
    for policy in ("linear", "limit_cycle", "sinusoidal"):
        for variant in toy.VARIANTS:
            entry = content[policy][variant]
            assert all(_is_summary(entry[metric]) for metric in ("nnce", "nppe", "npoe"))
            assert len(entry["n_constraints"]) == 2
            assert all(isinstance(s, int) for s in entry["n_constraints"])
    assert content["linear"]["refined"]["nnce"]["mean"] < 1e-8
    assert content["limit_cycle"]["refined"]["nppe"]["mean"] < 1e-2
    assert content["limit_cycle"]["refined"]["n_constraints"] == [1, 1]
    # with its basis selected, the sinusoidal policy is learnt (16 RBFs cannot fit it)
    assert content["sinusoidal"]["selected"]["n_constraints"] == [1, 1]
    assert content["sinusoidal"]["selected"]["nppe"]["mean"] < 1e-2
    table = (tmp_path / "toy.md").read_text()
    # the paper's 0.08 × 10⁻² beside ours, as a raw number
    assert "0.0008 ± 0.0002" in table


def test_toy_trials_do_not_depend_on_the_number_of_jobs(tmp_path):
    one = toy.run(tmp_path, trials=2, jobs=1, policies=["limit_cycle"], progress=False)
    two = toy.run(tmp_path, trials=2, jobs=2, policies=["limit_cycle"], progress=False)
    assert one["limit_cycle"] == two["limit_cycle"]


def test_arm_layout_and_accuracy(tmp_path):
    arm.run(tmp_path, trials=2, jobs=2, **ARM_SMALL, progress=False)
    content = _load(tmp_path, "arm")
    assert content["trials"] == 2 and content["dt"] == 0.05
    for constraint in ("xz", "xtheta", "ztheta"):
        for variant in arm.VARIANTS:
            entry = content[constraint][variant]
            assert _is_summary(entry["nnce"])
            for method in ("alpha", "lambda"):
                assert _is_summary(entry[method]["nppe"]) and _is_summary(entry[method]["npoe"])
                assert len(entry["n_constraints"][method]) == 2
            per_trial = entry["per_trial"]
            assert len(per_trial["nnce"]) == len(per_trial["lambda"]["nppe"]) == 2
            assert np.mean(per_trial["lambda"]["nppe"]) == pytest.approx(
                entry["lambda"]["nppe"]["mean"]
            )
            # a broken learner fails both trials
            assert min(per_trial["lambda"]["nppe"]) < 0.5
            assert min(per_trial["nnce"]) < 0.5
        # the refinement uses u itself: learn Λ gets far better than from ũ_ns alone
        refined = content[constraint]["refined"]["lambda"]["nppe"]["median"]
        assert refined <= content[constraint]["paper"]["lambda"]["nppe"]["median"]
    assert "learn Λ" in (tmp_path / "arm.md").read_text()


def test_rank_each_objective_alone_gets_the_rank_wrong(tmp_path):
    rank.run(tmp_path, trials=2, jobs=2, progress=False)
    content = _load(tmp_path, "rank")
    assert content["true_n_constraints"] == 2
    assert content["combined"]["n_constraints"] == [2, 2]
    assert all(s > 2 for s in content["ts"]["n_constraints"])
    assert all(s < 2 for s in content["ns"]["n_constraints"])
    for objective in ("ns", "ts", "combined"):
        traces = content[objective]["traces"]
        assert len(traces) == 2
        # a trace holds S = 0 .. S found, plus the rejected vector unless S reached 3
        for trace, found in zip(traces, content[objective]["n_constraints"], strict=True):
            assert len(trace) in (found + 1, found + 2)


def test_rank_data_hides_the_rank_in_each_component():
    X, U_ns, U_ts = rank.rank_data(0)
    assert X.shape == (300, 2) and U_ns.shape == U_ts.shape == (300, 3)
    assert np.all(U_ts[:, 1] == 0)
    # apart from the noise, u_ns lies along y
    assert np.var(U_ns[:, [0, 2]]) < 0.01 * np.var(U_ns[:, 1])


def test_sweep_size_errors_fall_with_more_data(tmp_path):
    sweep_size.run(tmp_path, trials=2, jobs=2, sizes=[10, 100], progress=False)
    content = _load(tmp_path, "sweep-size")
    points = content["points"]
    assert [p["n_train"] for p in points] == [10, 100]
    assert all(_is_summary(p[m]) for p in points for m in ("nnce", "nppe", "npoe"))
    assert points[1]["nppe"]["mean"] < points[0]["nppe"]["mean"]
    assert points[1]["nppe"]["mean"] < 1e-2


def test_sweep_noise_errors_grow_with_noise(tmp_path):
    sweep_noise.run(tmp_path, trials=2, jobs=2, levels=[0.0, 0.2], progress=False)
    points = _load(tmp_path, "sweep-noise")["points"]
    assert [p["noise"] for p in points] == [0.0, 0.2]
    assert points[0]["nppe"]["mean"] < 1e-2
    assert points[1]["nnce"]["mean"] > points[0]["nnce"]["mean"]


def test_trajectories_true_rollout_reproduces_the_recorded_data():
    result = trajectories.trajectory_trial(0, **ARM_SMALL, keep_paths=True)
    assert result["recorded_error"] < 1e-10
    assert set(result["rms"]) == set(trajectories.SCENARIOS)
    for scenario, paths in result["paths"].items():
        assert np.shape(paths["true"]) == (51, 2)
        # same start state for every projection
        assert np.allclose(paths["true"][0], paths["lambda"][0])
        assert all(np.isfinite(v) for v in result["rms"][scenario].values())


def test_trajectories_layout(tmp_path):
    trajectories.run(tmp_path, trials=2, jobs=2, **ARM_SMALL, progress=False)
    content = _load(tmp_path, "trajectories")
    for scenario in ("test", "new_policy", "new_target"):
        for method in ("alpha", "lambda"):
            entry = content["rms"][scenario][method]
            assert len(entry["per_trial"]) == 2
            assert np.isfinite(entry["mean"]) and entry["mean"] >= 0
        # learn Λ keeps the arm near the true path in its better trial; learn α can drift
        # on so little data
        assert min(content["rms"][scenario]["lambda"]["per_trial"]) < 0.8
    assert content["new_target"] == [-1.0, 2.0]


def test_cli_names_match_the_experiments():
    assert reproduce_names() == [*EXPERIMENTS, "all"]


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "cclearn.cli", *args],
        capture_output=True,
        text=True,
        timeout=120,
    )


def test_cli_reproduce_rank(tmp_path):
    result = _run("reproduce", "rank", "--trials", "2", "--out", str(tmp_path / "out"))
    assert result.returncode == 0, result.stderr
    assert "Fig. 4" in result.stdout
    assert "rank" in result.stderr  # the progress bar
    assert json.loads((tmp_path / "out" / "rank.json").read_text())["trials"] == 2


@pytest.mark.parametrize(
    "args, fragment",
    [
        (["reproduce", "rank", "--trials", "0"], "--trials"),
        (["reproduce", "nothing"], "'nothing' is not one of"),
        (["reproduce", "rank", "--jobs", "many"], "--jobs"),
        (["reproduce", "rank", "--bogus"], "--bogus"),
    ],
)
def test_cli_reproduce_bad_option_is_one_line(tmp_path, args, fragment):
    result = _run(*args, "--out", str(tmp_path))
    assert result.returncode == 2
    assert "Traceback" not in result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("cclearn: error: ") and fragment in lines[0]
    assert not list(tmp_path.iterdir())


# ------------------------------------------------------------------------ demo
def test_demo_lambda_equals_a_full_selection_learner(tmp_path):
    """Reusing step 1 of the α learner must give what the Λ learner itself would."""
    from cclearn.experiments import demo

    seed, n_trajectories, n_basis = 4, 3, 10
    summary = demo.run(
        tmp_path, seed=seed, n_trajectories=n_trajectories, n_basis=n_basis,
        constraints=("xtheta",), progress=False,
    )  # fmt: skip
    record = next(r for r in summary["results"] if r["method"] == "lambda")
    arm = ThreeLinkArm()
    train = make_arm("xtheta", n_trajectories, random_state=seed)
    test_rng = np.random.default_rng(np.random.SeedSequence(seed).spawn(1)[0])
    test = make_arm("xtheta", n_trajectories, random_state=test_rng)
    learner = cclearn.ProjectionLearner(
        kind="selection", jacobian=arm.jacobian, n_basis=n_basis, random_state=seed
    ).fit(train.X, train.U)
    projection = learner.predict_projection(test.X)
    assert record["n_constraints"] == learner.n_constraints_
    assert_allclose(
        record["nppe"], cclearn.metrics.nppe(test.N, projection, test.Pi, test.U), rtol=1e-9
    )
    assert_allclose(
        record["npoe"],
        cclearn.metrics.npoe(projection, test.U_ns, test.U_ts, test.U),
        rtol=1e-9,
    )


# --------------------------------------------------------------------- figures
def test_plot_errors_writes_a_png(tmp_path):
    from test_plotting import assert_png

    rng = np.random.default_rng(0)
    errors = rng.uniform(1e-3, 1.0, size=(3, 2, 3))
    errors[0, 0, 0] = 0.0  # cannot be drawn on a log axis: left out, not an error
    errors[1, 1, 2] = np.nan
    path = tmp_path / "errors.png"
    plot_errors(errors, ["a", "b", "c"], ["m1", "m2"], ["E1", "E2", "E3"], path)
    assert_png(path)


def test_plot_errors_checks_shape(tmp_path):
    with pytest.raises(ValueError, match=r"\(3, 2, 3\)"):
        plot_errors(np.ones((3, 3, 3)), "abc", ["m1", "m2"], "xyz", tmp_path / "e.png")


def test_demo_plot_null_space_writes_a_png(tmp_path):
    from test_plotting import assert_png

    time = np.linspace(0.0, 5.0, 50)
    true = np.column_stack([np.sin(time), np.cos(time), np.exp(-time)])
    learnt = {"estimate": true + 0.01}
    path = tmp_path / "null_space.png"
    demo.plot_null_space(time, true, learnt, path, title="test")
    assert_png(path)


def test_demo_plot_null_space_checks_shapes(tmp_path):
    time = np.arange(5.0)
    with pytest.raises(ValueError, match="learnt"):
        demo.plot_null_space(time, np.ones((5, 2)), {"bad": np.ones((4, 2))}, tmp_path / "n")
