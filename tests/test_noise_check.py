"""The noise contrast ρ of a fit's constraint rows, and the warnings built on it
(cclearn._noise_check; issue 8: a fit must not return a confident wrong S)."""

import warnings

import numpy as np
import pytest

import cclearn
from cclearn import ConstraintModel, IdentifiabilityWarning, ProjectionLearner
from cclearn._noise_check import (
    NOISE_CONTRAST,
    QUIET_MOTION_SHARE,
    motion_beyond,
    noise_contrast,
    rejected_row_contrast,
    row_contrasts,
    task_contrasts,
    task_span_cap,
    warn_if_no_null_space,
    warn_if_rows_beyond_task_span,
    warn_if_rows_within_noise,
    warn_if_task_variation_within_noise,
    warn_of_task_span_cap,
    within_noise,
)
from cclearn._refine import non_smooth_energy
from cclearn._step2 import task_span_rank
from cclearn.metrics import nppe
from cclearn.systems import make_point_on_surface, make_toy


def _plane_data(n, tau, sigma, seed):
    """u in R^3 under the constant row e_z: smooth null-space motion in x-y, task motion of
    standard deviation τ along z that differs per sample, and isotropic noise σ; with
    orthonormal smooth functions of x (polynomials of degree 2) and the row e_z."""
    rng = np.random.default_rng(seed)
    X = rng.uniform(-1.0, 1.0, (n, 2))
    features = np.column_stack([np.ones(n), X, X**2, X[:, 0] * X[:, 1]])
    smooth, _ = np.linalg.qr(features)
    U = np.column_stack([X[:, 0] + X[:, 1] ** 2, X[:, 0] * X[:, 1], np.zeros(n)])
    U[:, 2] += tau * rng.standard_normal(n)
    U += sigma * rng.standard_normal((n, 3))
    rows = np.broadcast_to(np.array([[0.0, 0.0, 1.0]]), (n, 1, 3))
    return U, smooth, rows


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("ratio", [0.0, 1.0, 2.0])
def test_the_contrast_is_one_plus_the_task_to_noise_ratio(seed, ratio):
    """With noise σ² in every direction and task motion τ² along the row, ρ ≈ 1 + τ²/σ²."""
    sigma = 0.1
    U, smooth, rows = _plane_data(20_000, ratio * sigma, sigma, seed)
    rho = noise_contrast(rows, U, smooth)
    assert rho == pytest.approx(1.0 + ratio**2, rel=0.05)


@pytest.mark.parametrize("seed", range(3))
def test_each_row_is_weighed_on_its_own(seed):
    """A true row (task motion along z, τ²/σ² = 4) and a row too many (along y: smooth
    null-space motion and noise only): ρ of 5 and 1, and the fit's ρ is the weaker's."""
    U, smooth, _ = _plane_data(20_000, 0.2, 0.1, seed)
    rows = np.broadcast_to(np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0]]), (20_000, 2, 3))
    contrasts = row_contrasts(rows, U, smooth)
    np.testing.assert_allclose(contrasts, [5.0, 1.0], rtol=0.05)
    assert noise_contrast(rows, U, smooth) == contrasts[1]
    assert noise_contrast(rows, U, smooth, weakest=False) == pytest.approx(np.mean(contrasts))
    # what counts is the span of rows 1 … k, not the vectors given for it
    mixed = np.stack([-2.0 * rows[:, 0], rows[:, 1] + 0.5 * rows[:, 0]], axis=1)
    np.testing.assert_allclose(row_contrasts(mixed, U, smooth), contrasts, rtol=1e-10)
    # and the order: the row too many first takes out its noise, then the true row the rest
    flipped = row_contrasts(rows[:, ::-1], U, smooth)
    np.testing.assert_allclose(flipped, [1.0, 5.0], rtol=0.05)


def test_motion_a_richer_basis_explains_is_not_taken_for_noise():
    """Null-space motion that degree-2 polynomials miss (sin 3x) leaves the free direction
    non-smooth on them, as noise would; on degree-6 polynomials it is gone. The richer
    basis is built only when the first leaves the rows within the noise."""
    rng = np.random.default_rng(0)
    n = 4_000
    X = rng.uniform(-1.0, 1.0, (n, 1))
    U = np.column_stack([np.sin(3.0 * X[:, 0]), 0.02 * rng.standard_normal(n)])
    rows = np.broadcast_to(np.array([[0.0, 1.0]]), (n, 1, 2))
    small, _ = np.linalg.qr(np.vander(X[:, 0], 3))
    rich, _ = np.linalg.qr(np.vander(X[:, 0], 9))
    assert noise_contrast(rows, U, small) < NOISE_CONTRAST  # the small basis alone
    assert within_noise(rows, U, [small, rich]) is None
    assert within_noise(rows, U, [small]) == [noise_contrast(rows, U, small)]

    def bases():
        yield rich  # settles it: the next is never asked for
        raise AssertionError("a further basis was built although the first settled it")

    assert within_noise(rows, U, bases()) is None


def test_the_contrast_of_smooth_null_space_motion_is_large():
    U, smooth, rows = _plane_data(2_000, 0.1, 0.0, 0)
    assert noise_contrast(rows, U, smooth) > 1e6
    # the energy is that of the non-smooth part, per column, over the samples
    assert non_smooth_energy(smooth, smooth @ np.ones((smooth.shape[1], 3))) < 1e-20


def test_the_contrast_is_nan_without_a_free_direction_or_a_row():
    U, smooth, rows = _plane_data(500, 0.1, 0.1, 0)
    assert np.isnan(noise_contrast(np.zeros((500, 0, 3)), U, smooth))
    assert np.isnan(noise_contrast(np.broadcast_to(np.eye(3), (500, 3, 3)), U, smooth))


def test_rows_within_the_noise_warn_with_their_reason():
    U, smooth, rows = _plane_data(5_000, 0.05, 0.1, 1)
    before = U.copy()
    with pytest.warns(IdentifiabilityWarning, match=r"S = 1 may be too high") as caught:
        reason = warn_if_rows_within_noise(rows, U, [smooth])
    assert reason == "rows within the noise"
    assert caught[0].message.reason == reason
    assert f"rows must show {NOISE_CONTRAST:g} times" in str(caught[0].message)
    np.testing.assert_array_equal(U, before)  # the caller's arrays are not modified


def test_rows_above_the_noise_do_not_warn():
    U, smooth, rows = _plane_data(5_000, 0.3, 0.1, 1)  # τ²/σ² = 9
    with warnings.catch_warnings():
        warnings.simplefilter("error", IdentifiabilityWarning)
        assert warn_if_rows_within_noise(rows, U, [smooth]) is None


def test_no_null_space_left_warns_where_step_1_found_null_space_motion():
    with pytest.warns(IdentifiabilityWarning, match=r"S = 3 .*no null space left.*60%"):
        assert warn_if_no_null_space(3, 3, 0.6) == "no null space left"
    with warnings.catch_warnings():  # step 1 found (almost) none: no contradiction
        warnings.simplefilter("error", IdentifiabilityWarning)
        assert warn_if_no_null_space(3, 3, 0.001) is None
        assert warn_if_no_null_space(2, 3, 0.6) is None  # a free direction is left


def _noisy_free_motion(n_action, seed, sigma=0.1):
    """A point moving freely in R^Q (true S = 0), noise σ · RMS(u) in every component."""
    data = make_point_on_surface(30, n_action, n_constraints=0, random_state=seed)
    rng = np.random.default_rng([seed, 1])
    scale = sigma * np.sqrt(np.mean(np.sum(data.U**2, axis=1)))
    return data.X, data.U + scale * rng.standard_normal(data.U.shape)


def test_a_rank_fit_on_noisy_free_motion_says_its_row_may_be_noise():
    """refine="rank" takes noise for task motion here (S = 1; the truth is 0) and said
    nothing before the check; nor does it now say that S may be too low."""
    X, U = _noisy_free_motion(3, 1)
    with pytest.warns(IdentifiabilityWarning, match="rows within the noise") as caught:
        model = ProjectionLearner(refine="rank", task_weight="auto", random_state=1).fit(X, U)
    assert model.n_constraints_ == 1  # the choice of S is not changed, only flagged
    assert model.constraint_.identifiability_ == "rows within the noise"
    assert [w.message.reason for w in caught] == ["rows within the noise"]
    assert caught[0].filename == __file__  # the warning points at the caller's line


def test_an_unidentifiable_rank_fit_gives_that_reason_alone():
    """Noise-free free motion is one smooth field: step 2 says S cannot be identified
    (task part fixed by the state), and the rank rule no longer adds that S = 0 may be
    too low, as it did for this seed."""
    X, U = _noisy_free_motion(2, 0, sigma=0.0)
    with pytest.warns(IdentifiabilityWarning) as caught:
        model = ProjectionLearner(refine="rank", task_weight="auto", random_state=0).fit(X, U)
    assert model.n_constraints_ == 0
    assert [w.message.reason for w in caught] == ["task part fixed by the state"]
    assert caught[0].filename == __file__


def test_every_direction_a_constraint_says_no_null_space_is_left():
    """The paper's toy with noise of 20 % of the action variance: Algorithm 1 keeps both
    directions (S = 2 = Q), though step 1 found null-space motion."""
    data = make_toy(150, "limit_cycle", noise=0.2, random_state=0)
    with pytest.warns(IdentifiabilityWarning, match=r"S = 2 may be too high") as caught:
        model = ProjectionLearner("state_independent", random_state=0).fit(data.X, data.U)
    assert model.n_constraints_ == 2
    assert model.constraint_.identifiability_ == "no null space left"
    assert caught[0].message.reason == "no null space left"
    assert caught[0].filename == __file__


def test_no_check_when_s_is_given():
    X, U = _noisy_free_motion(3, 1)
    with warnings.catch_warnings():
        warnings.simplefilter("error", IdentifiabilityWarning)
        model = ProjectionLearner(n_constraints=2, random_state=1).fit(X, U)
    assert model.constraint_.identifiability_ is None


# ----------------------------------------------------------- Algorithm 1's rows


@pytest.mark.parametrize("seed", range(3))
@pytest.mark.parametrize("ratio", [0.0, 1.0, 2.0])
def test_the_task_contrast_is_one_plus_the_task_to_noise_ratio(seed, ratio):
    """On a task variation of τ² along the row and σ² in every direction, the row's
    task contrast is about 1 + τ²/σ²; what counts is the span of the rows, in order."""
    rng = np.random.default_rng(seed)
    n, sigma = 20_000, 0.1
    variation = sigma * rng.standard_normal((n, 3))
    variation[:, 2] += ratio * sigma * rng.standard_normal(n)
    rows = np.broadcast_to(np.array([[0.0, 0.0, 1.0]]), (n, 1, 3))
    contrasts = task_contrasts(rows, variation)
    np.testing.assert_allclose(contrasts, [1.0 + ratio**2], rtol=0.05)
    both = np.broadcast_to(np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0]]), (n, 2, 3))
    mixed = np.stack([3.0 * both[:, 0], both[:, 1] - both[:, 0]], axis=1)
    np.testing.assert_allclose(task_contrasts(mixed, variation), task_contrasts(both, variation))
    np.testing.assert_allclose(task_contrasts(both, variation), [1 + ratio**2, 1], rtol=0.05)
    assert task_contrasts(np.zeros((n, 0, 3)), variation).size == 0
    assert task_contrasts(np.broadcast_to(np.eye(3), (n, 3, 3)), variation).size == 0


def test_algorithm_1_rows_within_the_noise_warn_on_the_weakest():
    """Algorithm 1's task-variation rule keeps no row that carries nothing, so one row
    within the noise beside strong ones is flagged, and named."""
    with pytest.warns(IdentifiabilityWarning, match=r"S = 2 may be too high.*1\.5 times"):
        reason = warn_if_task_variation_within_noise(np.array([1.5, 0.9]))
    assert reason == "rows within the noise"
    with pytest.warns(IdentifiabilityWarning, match=r"row 2 \(in the order kept.*0\.8 times"):
        warn_if_task_variation_within_noise(np.array([40.0, 0.8]))
    with pytest.warns(IdentifiabilityWarning, match=r"rows 1, 3 .*as little as 0\.7 times"):
        warn_if_task_variation_within_noise(np.array([1.9, 40.0, 0.7]))
    with warnings.catch_warnings():
        warnings.simplefilter("error", IdentifiabilityWarning)
        assert warn_if_task_variation_within_noise(np.array([2.0, 40.0])) is None
        assert warn_if_task_variation_within_noise(np.zeros(0)) is None
        assert warn_if_task_variation_within_noise(np.array([np.inf])) is None


def test_a_row_of_noise_beside_a_true_row_is_flagged():
    """The paper's two steps (``refine=False``) keep a strong row and noise beside it
    (S = 2). Only the weakest row is within the noise, and weighing the strongest (the
    earlier rule) would not have warned."""
    data, U = _noisy_plane(30, 4, 1, 0.1, 2)  # a plane in R^4, S = 1, noise 10 %
    with pytest.warns(IdentifiabilityWarning, match="rows within the noise") as caught:
        model = ProjectionLearner(n_basis=20, random_state=2, refine=False).fit(data.X, U)
    assert model.n_constraints_ == 2
    contrasts = model.constraint_.task_contrasts_
    assert np.max(contrasts) > NOISE_CONTRAST > np.min(contrasts)
    assert [w.message.reason for w in caught] == ["rows within the noise"]
    assert model.constraint_.identifiability_ == "rows within the noise"


def test_the_defaults_keep_the_rows_standing_out_of_the_noise(tmp_path):
    """The same data with the defaults: step 2's two rows are more than the one direction
    that stands out of the task variation, so the refinement keeps step 2's first row
    (S = 1, right), and one warning says so in place of step 2's, which was about S = 2."""
    data, U = _noisy_plane(30, 4, 1, 0.1, 2)  # a plane in R^4, S = 1, noise 10 %
    with pytest.warns(IdentifiabilityWarning, match="lowered from the 2 rows") as caught:
        model = ProjectionLearner(n_basis=20, random_state=2).fit(data.X, U)
    assert model.n_constraints_ == 1 == model.constraint_.n_constraints_
    assert model.refinement_["task_span_cap"] == [2, 1]
    assert [w.message.reason for w in caught] == ["rows within the noise"]
    assert model.constraint_.identifiability_ == "rows within the noise"
    assert task_span_rank(model.constraint_.task_span_) == 1
    # the row kept is the constraint: NPPE far below that of the two rows
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", IdentifiabilityWarning)
        paper = ProjectionLearner(n_basis=20, random_state=2, refine=False).fit(data.X, U)
    errors = [nppe(data.N, m.predict_projection(data.X), data.Pi, data.U) for m in (model, paper)]
    assert errors[0] < min(0.02, 0.25 * errors[1])  # 0.0091 against 0.074
    model.save(tmp_path / "capped.npz")
    loaded = cclearn.load(tmp_path / "capped.npz")
    assert loaded.refinement_["task_span_cap"] == [2, 1]
    assert loaded.constraint_.identifiability_ == "rows within the noise"
    np.testing.assert_array_equal(
        loaded.predict_projection(data.X), model.predict_projection(data.X)
    )


def _noisy_plane(n_trajectories, n_action, n_constraints, sigma, seed):
    """A plane of the grid of benchmarks/noise_contrast.py, with its noise."""
    data = make_point_on_surface(
        n_trajectories, n_action, n_constraints=n_constraints, random_state=seed
    )
    rng = np.random.default_rng([seed, 1])
    scale = sigma * np.sqrt(np.mean(np.sum(data.U**2, axis=1)))
    return data, data.U + scale * rng.standard_normal(data.U.shape)


@pytest.mark.parametrize(
    ("spectrum", "n_constraints", "warns"),
    [
        # noise along every direction, one direction standing out: two rows are one too many
        ([0.0464, 0.0652, 0.0852, 0.8032], 2, True),
        ([0.0464, 0.0652, 0.0852, 0.8032], 1, False),
        # two directions standing out of the noise: two rows are what it shows
        ([0.011, 0.018, 0.281, 0.69], 2, False),
        ([0.011, 0.018, 0.281, 0.69], 3, True),
        # noise-free: the weakest direction holds almost nothing, no check
        ([1e-5, 1e-4, 0.2, 0.8], 3, False),
        # the weakest just above NOISY_SPAN_SHARE (R^5, S = 3, σ = 0.05, seed 3 of the grid:
        # 0.0045) is noise, just below it (the largest noise-free weakest, 0.00026, ×5) not
        ([0.00449, 0.00709, 0.11626, 0.28799, 0.58417], 4, True),
        ([0.0013, 0.0054, 0.1162, 0.2880, 0.5891], 4, False),
        # no direction stands out (a sphere's turning row, noise-free): nothing to say
        ([0.2, 0.3, 0.5], 1, False),
    ],
)
def test_rows_beyond_the_standing_task_directions_warn_where_noise_moves_everywhere(
    spectrum, n_constraints, warns
):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", IdentifiabilityWarning)
        reason = warn_if_rows_beyond_task_span(n_constraints, np.array(spectrum))
    assert (reason == "rows within the noise") is warns
    assert len(caught) == int(warns)
    if warns:
        assert f"S = {n_constraints} may be too high" in str(caught[0].message)
    assert warn_if_rows_beyond_task_span(2, None) is None
    # ProjectionLearner's cap applies exactly where the check warns, to the standing count
    cap = task_span_cap(n_constraints, np.array(spectrum))
    assert cap == (task_span_rank(np.array(spectrum)) if warns else None)
    assert cap is None or 1 <= cap < n_constraints
    assert task_span_cap(2, None) is None


def test_a_row_of_noise_whose_task_contrast_passes_is_flagged_by_the_task_span():
    """A plane in R^4 (S = 1, 30 trajectories) with noise of 5 % of the RMS action, seed
    0: step 2 keeps a second row whose task contrast passes (2.56 > 2), but the task
    variation moves along every direction and only one stands out of it. The paper's
    steps (``refine=False``) keep both rows and say so; the defaults keep the one."""
    data, U = _noisy_plane(30, 4, 1, 0.05, 0)
    with pytest.warns(IdentifiabilityWarning, match="rows within the noise") as caught:
        model = ProjectionLearner(n_basis=20, random_state=0, refine=False).fit(data.X, U)
    assert model.n_constraints_ == 2
    assert np.min(model.constraint_.task_contrasts_) > NOISE_CONTRAST
    assert [w.message.reason for w in caught] == ["rows within the noise"]
    assert "only 1 of them" in str(caught[0].message)
    assert caught[0].filename == __file__
    assert model.constraint_.identifiability_ == "rows within the noise"
    with pytest.warns(IdentifiabilityWarning, match="lowered from the 2 rows") as caught:
        model = ProjectionLearner(n_basis=20, random_state=0).fit(data.X, U)
    assert model.n_constraints_ == 1
    assert model.refinement_["task_span_cap"] == [2, 1]
    assert [w.message.reason for w in caught] == ["rows within the noise"]
    assert caught[0].filename == __file__


@pytest.mark.parametrize(
    ("sigma", "seed", "most_nppe"),
    [
        (0.1, 0, 0.1),  # 0.061
        # the weakest direction carries 0.0045 of the task variation: noise by
        # NOISY_SPAN_SHARE, not by TASK_SPAN_SHARE (S = 4 and NPPE 0.054 under that gate)
        (0.05, 3, 0.05),
    ],
)
def test_a_row_the_refinement_adds_is_taken_back_by_the_task_span(sigma, seed, most_nppe):
    """A plane in R^5 (S = 3, 100 trajectories) with noise of 10 % of the RMS action, seed
    0 (and 5 %, seed 3): step 2's runs disagree, step 2 keeps 3 rows, silently, and the
    refinement's rule takes a fourth for its non-smooth motion; three directions stand out
    of the task variation, so S goes back to step 2's 3 (flagged: the rule and the
    spectrum differ)."""
    data, U = _noisy_plane(100, 5, 3, sigma, seed)
    with pytest.warns(IdentifiabilityWarning, match="rows within the noise") as caught:
        model = ProjectionLearner(n_basis=24, random_state=seed).fit(data.X, U)
    assert model.refinement_["step2_n_constraints"] == 3
    assert model.refinement_["rank_rule"] == 4
    assert model.refinement_["task_span_cap"] == [4, 3]
    assert model.n_constraints_ == 3 == model.constraint_.n_constraints_
    assert [w.message.reason for w in caught] == ["rows within the noise"]
    assert "S = 3, lowered from the 4 rows found" in str(caught[0].message)
    assert caught[0].filename == __file__
    assert nppe(data.N, model.predict_projection(data.X), data.Pi, data.U) < most_nppe


@pytest.mark.parametrize("n_action, seed", [(2, 0), (3, 1), (3, 2)])
def test_the_defaults_on_noisy_free_motion_say_their_rows_may_be_noise(n_action, seed):
    """Algorithm 1 (the default) takes noise for task motion here (S = 1 or 2; the truth
    is 0) and said nothing before; the choice of S is not changed, only flagged."""
    X, U = _noisy_free_motion(n_action, seed)
    with pytest.warns(IdentifiabilityWarning, match="rows within the noise") as caught:
        model = ProjectionLearner(n_basis=16, random_state=seed).fit(X, U)
    assert model.n_constraints_ >= 1
    assert model.constraint_.identifiability_ == "rows within the noise"
    assert [w.message.reason for w in caught] == ["rows within the noise"]
    assert caught[0].filename == __file__  # raised in step 2, pointing at the caller
    contrasts = model.constraint_.task_contrasts_
    assert contrasts.shape == (model.n_constraints_,)
    assert np.max(contrasts) < NOISE_CONTRAST


def test_where_the_refinement_keeps_step_2s_s_the_model_is_step_2s_refined():
    """Noisy free motion in R^3, seed 1: step 2's runs found 2 rows (eq. (7)) and 1 (eq.
    (9), kept), so the refinement chose S, and chose step 2's 1. The fit is then that of
    refining step 2's own model, bit for bit, with step 2's warning alone."""
    X, U = _noisy_free_motion(3, 1)
    with pytest.warns(IdentifiabilityWarning) as caught:
        model = ProjectionLearner(n_basis=16, random_state=1).fit(X, U)
    assert model.refinement_["row_counts"] == {"ns": 2, "combined": 1}
    assert model.n_constraints_ == model.refinement_["step2_n_constraints"] == 1
    assert [w.message.reason for w in caught] == ["rows within the noise"]
    with pytest.warns(IdentifiabilityWarning):
        plain = ProjectionLearner(n_basis=16, random_state=1, refine=False).fit(X, U)
    plain.refine_fit(X, U)
    np.testing.assert_array_equal(model.predict_projection(X), plain.predict_projection(X))
    np.testing.assert_array_equal(model.predict_null_space(X), plain.predict_null_space(X))


def test_algorithm_1_rows_of_task_motion_do_not_warn():
    """Planes in R^3 (S = 1), noise-free and with noise of 1 % of the RMS action: the row
    carries hundreds of times the variation left per free direction."""
    for sigma in (0.0, 0.01):
        data = make_point_on_surface(30, 3, n_constraints=1, random_state=1)
        rng = np.random.default_rng([1, 1])
        U = data.U + sigma * np.sqrt(np.mean(np.sum(data.U**2, axis=1))) * (
            rng.standard_normal(data.U.shape)
        )
        with warnings.catch_warnings():
            warnings.simplefilter("error", IdentifiabilityWarning)
            model = ProjectionLearner(n_basis=16, random_state=1).fit(data.X, U)
        assert model.n_constraints_ == 1
        assert model.constraint_.identifiability_ is None
        assert model.constraint_.task_contrasts_[0] > 100


def test_task_contrasts_are_none_where_algorithm_1_did_not_choose_s():
    data = make_toy(150, "limit_cycle", random_state=0)
    model = ProjectionLearner("state_independent", n_constraints=1, random_state=0)
    assert model.fit(data.X, data.U).constraint_.task_contrasts_ is None
    step2 = ConstraintModel("state_independent", random_state=0).fit(data.X, data.U_ns)
    assert step2.task_contrasts_ is None  # no task part given: the one-term rule


def test_task_contrasts_survive_saving(tmp_path):
    data = make_toy(150, "limit_cycle", random_state=0)
    model = ProjectionLearner("state_independent", random_state=0).fit(data.X, data.U)
    model.save(tmp_path / "m.npz")
    again = cclearn.load(tmp_path / "m.npz")
    np.testing.assert_array_equal(
        again.constraint_.task_contrasts_, model.constraint_.task_contrasts_
    )


def test_the_rejected_row_is_weighed_from_the_rules_trace():
    # E(0) = 1, one row took out 0.5 and left 0.5 over one free direction: as noise does
    assert rejected_row_contrast([1.0, 0.5], 0, 2) == pytest.approx(1.0)
    # a row that took out 0.9 and left 0.1 over 4 free directions: 36 times
    assert rejected_row_contrast([1.0, 0.1], 0, 5) == pytest.approx(36.0)
    assert rejected_row_contrast([1.0, 0.4, 0.2], 1, 4) == pytest.approx(2.0)
    assert np.isnan(rejected_row_contrast([1.0, 0.4], 1, 3))  # no row was rejected
    assert rejected_row_contrast([1.0, 0.4, 0.0], 1, 3) == np.inf
    assert rejected_row_contrast([1.0, 0.4], 0, 1) == np.inf  # no free direction left


@pytest.mark.parametrize("seed", range(3))
def test_a_rank_fit_on_noisy_free_motion_in_the_plane_is_silent_and_right(seed):
    """refine="rank" gets S = 0 right here. It used to say that S may be too low (the
    rejected row took out half the non-smooth motion, as noise in one of two directions
    does), and step 2's own check of its S = 1 is dropped: the refinement chose S."""
    X, U = _noisy_free_motion(2, seed)
    with warnings.catch_warnings():
        warnings.simplefilter("error", IdentifiabilityWarning)
        model = ProjectionLearner(refine="rank", task_weight="auto", random_state=seed)
        model.fit(X, U)
    assert model.n_constraints_ == 0
    assert model.constraint_.identifiability_ is None
    assert model.constraint_.task_contrasts_ is None  # the refinement chose S


@pytest.mark.parametrize("n_action", [2, 3])
def test_the_closed_form_on_noisy_free_motion_says_its_rows_may_be_noise(n_action):
    """Its rule keeps Q − 1 rows of noise here (the truth is S = 0)."""
    X, U = _noisy_free_motion(n_action, 0)
    model = ProjectionLearner(n_basis=16, method="closed_form", random_state=0)
    with pytest.warns(IdentifiabilityWarning, match="rows within the noise"):
        model.fit(X, U)
    assert model.n_constraints_ == n_action - 1
    assert model.constraint_.identifiability_ == "rows within the noise"
    assert np.max(model.constraint_.task_contrasts_) < NOISE_CONTRAST
    data = make_point_on_surface(30, 3, n_constraints=1, random_state=2)
    with warnings.catch_warnings():
        warnings.simplefilter("error", IdentifiabilityWarning)
        model.fit(data.X, data.U)
    assert np.max(model.constraint_.task_contrasts_) > 100  # a plane's row (S = 1)


def test_the_command_line_prints_each_rows_contrast_and_the_warning(tmp_path):
    from click.testing import CliRunner

    from cclearn.cli import cli

    X, U = _noisy_free_motion(3, 1)
    path = tmp_path / "free.csv"
    header = "x0,x1,x2,u0,u1,u2"
    np.savetxt(path, np.hstack([X, U]), delimiter=",", header=header, comments="")
    try:  # click 8.1 needs mix_stderr=False; 8.2 always keeps them apart
        runner = CliRunner(mix_stderr=False)
    except TypeError:
        runner = CliRunner()
    args = ["fit", str(path), "--states", "x0,x1,x2", "--actions", "u0,u1,u2", "--out",
            str(tmp_path / "m.npz")]  # fmt: skip
    result = runner.invoke(cli, args)
    assert result.exit_code == 0, result.output
    line = next(x for x in result.stdout.splitlines() if x.startswith("rows against the noise"))
    model = cclearn.load(tmp_path / "m.npz")
    assert line.endswith(", ".join(f"{v:.3g}" for v in model.constraint_.task_contrasts_))
    warning = result.stderr.strip().splitlines()
    assert len(warning) == 1 and warning[0].startswith("cclearn: warning: S = 1 may be too high")


#: step 2's spectrum of the plane in R^5 with S = 2, noise-free, 100 trajectories, seed 3
#: (the grid of benchmarks/noise_contrast.py): a third row found, of step 1's error
_QUIET_SPECTRUM = np.array([2e-05, 0.00027, 0.00163, 0.29065, 0.70743])


@pytest.mark.parametrize(
    ("motion", "cap"),
    [
        (None, None),  # no measure of the motion: no cap without noise
        (0.21, 2),  # the actions move along the third row: motion the task does not vary
        (QUIET_MOTION_SHARE * 0.9, None),  # nothing moves along it, as along b = 0: kept
    ],
)
def test_the_cap_without_noise_drops_only_rows_the_actions_move_along(motion, cap):
    asked = []

    def measure(k):
        asked.append(k)
        return motion

    assert task_span_cap(3, _QUIET_SPECTRUM, None if motion is None else measure) == cap
    assert asked == ([] if motion is None else [2])  # the rows beyond the 2 standing
    # S at the standing count, or noise along every direction: the motion is not asked
    noisy = np.array([0.0464, 0.0652, 0.0852, 0.8032])
    assert task_span_cap(2, _QUIET_SPECTRUM, measure) is None
    assert task_span_cap(2, noisy, lambda k: 0.0) == 1
    # and the end-of-fit check, which has no such measure, stays silent without noise
    assert warn_if_rows_beyond_task_span(3, _QUIET_SPECTRUM) is None


def test_the_cap_without_noise_warns_that_the_task_part_may_be_fixed_by_the_state():
    with pytest.warns(IdentifiabilityWarning, match="task part fixed by the state") as caught:
        reason = warn_of_task_span_cap(3, 2, _QUIET_SPECTRUM, motion=0.28)
    assert reason == "task part fixed by the state" == caught[0].message.reason
    assert "S = 2, lowered from the 3 rows found" in str(caught[0].message)
    assert "0.28 of their energy per row" in str(caught[0].message)


def _motion_beyond_per_sample(rows, U, kept):
    """motion_beyond by a loop over samples, with least squares: the reference."""
    total = 0.0
    for a, u in zip(rows, U, strict=True):
        if kept:
            first = a[:kept].T
            beyond = a[kept:].T - first @ np.linalg.lstsq(first, a[kept:].T, rcond=None)[0]
        else:
            beyond = a[kept:].T
        along = beyond @ np.linalg.lstsq(beyond, u, rcond=None)[0]
        total += float(along @ along)
    return total / float(np.sum(U**2)) / (rows.shape[1] - kept)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_motion_beyond_matches_a_loop_over_samples(seed):
    rng = np.random.default_rng(seed)
    n_action = int(rng.integers(3, 8))
    n_rows = int(rng.integers(2, n_action))
    rows = rng.standard_normal((40, n_rows, n_action))
    U = rng.standard_normal((40, n_action))
    rows_before, U_before = rows.copy(), U.copy()
    for kept in range(n_rows):
        got = motion_beyond(rows, U, kept)
        assert got == pytest.approx(_motion_beyond_per_sample(rows, U, kept), rel=1e-10)
        # the rows' lengths and signs do not matter, the span does
        scaled = rows * rng.uniform(-3.0, 3.0, size=(40, n_rows, 1))
        assert motion_beyond(scaled, U, kept) == pytest.approx(got, rel=1e-9)
    np.testing.assert_array_equal(rows, rows_before)
    np.testing.assert_array_equal(U, U_before)
    with pytest.raises(ValueError, match="kept must be from 0 to"):
        motion_beyond(rows, U, n_rows)


def test_motion_beyond_is_zero_along_a_row_nothing_moves_along():
    """u never moves along e_3 (b = 0 there): the third row carries none of it."""
    rng = np.random.default_rng(4)
    U = rng.standard_normal((30, 4))
    U[:, 2] = 0.0
    rows = np.broadcast_to(np.eye(4)[:3], (30, 3, 4)).copy()
    assert motion_beyond(rows, U, 2) == pytest.approx(0.0, abs=1e-15)
    assert motion_beyond(rows, U, 1) == pytest.approx(np.sum(U[:, 1] ** 2) / np.sum(U**2) / 2)


def test_a_noise_free_row_of_step_1_error_is_dropped_where_the_actions_move_along_it():
    """The plane in R^5 with S = 2 from 100 trajectories, noise-free, seed 3: step 2 keeps
    a third row, a direction of step 1's error with 0.16 % of the task variation, along
    which the actions carry about 21 % of their energy. The defaults keep the two rows the
    task variation shows, and say why."""
    data = make_point_on_surface(100, 5, n_constraints=2, random_state=3)
    with pytest.warns(IdentifiabilityWarning, match="task part fixed by the state") as caught:
        model = ProjectionLearner(n_basis=24, random_state=3).fit(data.X, data.U)
    assert model.n_constraints_ == 2 == model.constraint_.n_constraints_
    assert model.refinement_["task_span_cap"] == [3, 2]
    assert [w.message.reason for w in caught] == ["task part fixed by the state"]
    assert caught[0].filename == __file__
    assert model.constraint_.identifiability_ == "task part fixed by the state"
    assert nppe(data.N, model.predict_projection(data.X), data.Pi, data.U) < 0.05


@pytest.mark.parametrize("seed", [1, 2])
def test_the_refinement_may_choose_no_row_where_step_2s_runs_disagree(seed):
    """Free motion in R^5 (S = 0, 30 trajectories) with noise of 1 % of the RMS action,
    seeds 1 and 2: step 2's runs keep 1 and 2 rows, and the refinement's rule, choosing
    between them, keeps none. The fit returns S = 0, Ñ = I, with the choice recorded (it
    raised AttributeError until the rule's S = 0 had a refinement of its own), and without
    step 2's warning that its rows are within the noise: no row is returned (it said
    "S = 2 may be too high" of the S = 0 model)."""
    data, U = _noisy_plane(30, 5, 0, 0.01, seed)
    with warnings.catch_warnings():
        warnings.simplefilter("error", IdentifiabilityWarning)
        model = ProjectionLearner(n_basis=24, random_state=seed).fit(data.X, U)
    assert model.n_constraints_ == 0 == model.constraint_.n_constraints_
    assert model.constraint_.identifiability_ is None
    assert model.refinement_["row_counts"] == {"ns": 1, "combined": 2}
    assert model.refinement_["rank_rule"] == 0
    assert model.refinement_["reason"] == "no_constraint"
    np.testing.assert_allclose(
        model.predict_projection(data.X[:3]), np.broadcast_to(np.eye(5), (3, 5, 5))
    )
