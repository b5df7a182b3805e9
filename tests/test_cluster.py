"""Sweeps on a Dask cluster (``cclearn reproduce --backend dask``): the same results as a
local run for the same seed."""

import json

import pytest

from cclearn.experiments import rank, toy
from cclearn.experiments._common import run_trials, trial_backend, trial_seeds
from cclearn.experiments.toy import toy_trial

distributed = pytest.importorskip("dask.distributed", reason="needs dask[distributed]")


def _numbers(path):
    content = json.loads(path.read_text())
    content.pop("seconds", None)
    return content


def test_local_cluster_gives_the_local_results(tmp_path):
    local, cluster = tmp_path / "local", tmp_path / "cluster"
    toy.run(local, trials=2, jobs=2, progress=False, policies=("limit_cycle",))
    rank.run(local, trials=2, jobs=2, progress=False)
    with trial_backend("dask", n_jobs=2):
        toy.run(cluster, trials=2, jobs=2, progress=False, policies=("limit_cycle",))
        rank.run(cluster, trials=2, jobs=2, progress=False)
    for name in ("toy.json", "rank.json"):
        assert _numbers(local / name) == _numbers(cluster / name)


def test_a_running_scheduler_by_its_address():
    seeds = trial_seeds(3, 3)
    expected = run_trials(toy_trial, seeds, n_jobs=1, progress=False, policy="linear")
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        with trial_backend("dask", cluster.scheduler_address):
            results = run_trials(toy_trial, seeds, n_jobs=1, progress=False, policy="linear")
    assert results == expected


def test_bad_backend_settings_are_refused():
    with pytest.raises(ValueError, match="backend must be one of"):
        with trial_backend("spark"):
            pass
    with pytest.raises(ValueError, match="needs backend='dask'"):
        with trial_backend("local", "tcp://127.0.0.1:8786"):
            pass


def test_cli_scheduler_without_dask_is_a_usage_error(tmp_path):
    import subprocess
    import sys

    run = subprocess.run(
        [sys.executable, "-m", "cclearn.cli", "reproduce", "rank", "--scheduler", "tcp://h:1"]
        + ["--out", str(tmp_path)],
        capture_output=True,
        text=True,
    )
    assert run.returncode == 2
    assert run.stderr.strip().splitlines() == ["cclearn: error: --scheduler needs --backend dask."]
