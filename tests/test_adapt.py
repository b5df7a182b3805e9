"""The adaptation experiment, end to end with few trials and a small arm problem."""

import json

import numpy as np

from cclearn.experiments import adapt


def _finite(entry):
    return entry["mean"] is not None and np.isfinite(entry["mean"])


def test_adapt_outputs_and_sanity(tmp_path):
    summary = adapt.run(
        tmp_path,
        trials=2,
        seed=0,
        jobs=1,
        progress=False,
        toy_policies=("limit_cycle",),
        n_trajectories=10,
        n_basis=30,
    )
    for suffix in (".json", ".md", ".png"):
        assert (tmp_path / f"adapt{suffix}").stat().st_size > 0
    content = json.loads((tmp_path / "adapt.json").read_text())
    assert content == json.loads(json.dumps(summary))
    assert content["trials"] == 2
    assert set(content["toy"]) == {"limit_cycle"}
    for policy in content["toy"]:
        toy = content["toy"][policy]
        # ground truth rollouts reproduce the recorded actions
        assert toy["recorded_error"] < 1e-12
        for variant in adapt.TOY_VARIANTS:
            for model in adapt.MODELS:
                assert all(_finite(v) for v in toy[variant][model].values())
        for model in adapt.MODELS:
            single, pooled = toy["single"][model], toy["pooled"][model]
            # identifiability: pooling constraints fixes π; one constraint only fixes N π
            assert pooled["nupe"]["mean"] < 0.1 < single["nupe"]["mean"]
            assert single["ncpe"]["mean"] < 0.05
            assert pooled["rms_new_constraint"]["mean"] < single["rms_new_constraint"]["mean"]
        # on data like its training data, the learnt pieces reproduce the motion closely
        assert toy["pooled"]["rbf"]["rms_reproduce"]["mean"] < 0.2
    arm = content["arm"]
    assert arm["recorded_error"] < 1e-12
    for variant in adapt.ARM_VARIANTS:
        for model in adapt.MODELS:
            assert all(_finite(v) for v in arm[variant][model].values())
    assert arm["oracle"]["rbf"]["ncpe"]["mean"] < 0.01
    assert set(content["first_trial"]) == {"toy", "arm"}
