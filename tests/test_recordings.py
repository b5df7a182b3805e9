"""Loading, cleaning and differentiating position recordings; learning a surface from them."""

from __future__ import annotations

import csv
import tracemalloc
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from cclearn import ClosedFormConstraint, recordings
from cclearn._constraints import ConstraintModel
from cclearn._tabular import read_csv_table

REAL = Path(__file__).resolve().parents[2] / "shared" / "data" / "planar_surface_circles.csv"
NORMAL = np.array([0.3, -0.2, 0.9]) / np.linalg.norm([0.3, -0.2, 0.9])
CENTRE = np.array([0.1, -0.4, 0.1])
HEADER = ["rosbagTimestamp", "x", "y", "z", "x", "y", "z", "w"]


def plane_basis(normal):
    return np.linalg.svd(normal.reshape(1, 3))[2][1:]


def surface_recording(n=1500, noise=5e-4, seed=0, jitter=5e-4, rate=50.0):
    """Circles drifting on the plane through CENTRE with normal NORMAL."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / rate + rng.uniform(-jitter, jitter, n)
    e1, e2 = plane_basis(NORMAL)
    w = 2 * np.pi * 0.8
    a = 0.08 * np.cos(w * t) + 0.05 * np.sin(0.2 * t)
    b = 0.06 * np.sin(w * t) + 0.04 * np.cos(0.13 * t)
    P = CENTRE + a[:, None] * e1 + b[:, None] * e2 + noise * rng.standard_normal((n, 3))
    return t, P


def write_recording(path, t, P, *, ns=True, header=HEADER, extra=None):
    stamps = (1_498_556_243_989_474_259 + np.round(t * 1e9).astype(np.int64)) if ns else t
    with open(path, "w", newline="") as stream:
        writer = csv.writer(stream)
        writer.writerow(header)
        for k in range(len(t)):
            stamp = int(stamps[k]) if ns else repr(float(stamps[k]))
            quaternion = [0.1, 0.0, 0.1, 0.99]
            row = [stamp, *(repr(float(v)) for v in P[k]), *quaternion]
            if extra is not None:
                row.append(extra[k])
            writer.writerow(row)


def circle(n=600, rate=50.0, radius=0.1, freq=0.5, jitter=0.0, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(n) / rate + rng.uniform(-jitter, jitter, n)
    w = 2 * np.pi * freq
    P = np.column_stack([radius * np.cos(w * t), radius * np.sin(w * t), np.zeros(n)])
    V = np.column_stack([-radius * w * np.sin(w * t), radius * w * np.cos(w * t), np.zeros(n)])
    return t, P + CENTRE, V


# ---------------------------------------------------------------- differentiation
@pytest.mark.parametrize("jitter", [0.0, 2e-3])
def test_velocity_of_a_circle_is_accurate(jitter):
    t, P, V = circle(jitter=jitter)
    before = P.copy()
    estimate = recordings.estimate_velocity(t, P)
    assert_allclose(P, before)  # the caller's array is left alone
    speed = 0.1 * 2 * np.pi * 0.5
    error = np.abs(estimate.velocities - V)[10:-10]  # interior: edges are extrapolated
    assert error.max() < 1e-3 * speed
    assert estimate.window == 11 and estimate.dt == pytest.approx(0.02, rel=0.05)


def test_velocity_noise_estimate_follows_the_noise():
    t, P, _ = circle(n=3000, freq=0.3)
    rng = np.random.default_rng(1)
    sigma = 1e-3
    estimate = recordings.estimate_velocity(t, P + sigma * rng.standard_normal(P.shape))
    assert estimate.position_noise == pytest.approx(sigma, rel=0.1)
    # raw differences carry noise of about sqrt(2) sigma / dt per coordinate
    assert estimate.difference_noise == pytest.approx(np.sqrt(2) * sigma / 0.02, rel=0.15)


def test_estimate_velocity_validates():
    t, P, _ = circle(n=50)
    with pytest.raises(ValueError, match="strictly increasing"):
        recordings.estimate_velocity(t[::-1], P)
    with pytest.raises(ValueError, match="one entry per row"):
        recordings.estimate_velocity(t[:-1], P)
    with pytest.raises(ValueError, match="too few"):
        recordings.estimate_velocity(t[:3], P[:3])


# ------------------------------------------------------------------------- time
def test_time_unit_is_detected():
    ns = 1_498_556_243_989_474_259 + np.arange(5) * 20_000_000
    seconds, unit = recordings.to_seconds(ns)
    assert unit == "ns"
    assert_allclose(seconds, np.arange(5) * 0.02, atol=1e-6)
    assert recordings.to_seconds(np.arange(5) * 0.02)[1] == "s"
    assert recordings.to_seconds(1.5e9 + np.arange(5) * 0.02)[1] == "s"  # epoch seconds
    assert recordings.to_seconds(np.arange(5) * 2e7)[1] == "ns"  # relative ns
    assert_allclose(recordings.to_seconds(np.arange(5) * 20.0, "ms")[0], np.arange(5) * 0.02)
    with pytest.raises(ValueError, match="time_unit"):
        recordings.to_seconds(np.arange(3), "minutes")


def test_ns_and_s_files_give_the_same_recording(tmp_path):
    t, P = surface_recording(n=400)
    write_recording(tmp_path / "ns.csv", t, P, ns=True)
    write_recording(tmp_path / "s.csv", t - t[0], P, ns=False)
    a = recordings.load_recording(tmp_path / "ns.csv", "x,y,z", "rosbagTimestamp")
    b = recordings.load_recording(tmp_path / "s.csv", "x,y,z", "rosbagTimestamp")
    assert (a.report.time_unit, b.report.time_unit) == ("ns", "s")
    assert_allclose(a.times, b.times, atol=1e-6)
    # ns epochs carry float64 rounding of ~0.1 µs: equal to well within the noise
    assert_allclose(a.U, b.U, rtol=0, atol=1e-3 * np.abs(a.U).max())


# -------------------------------------------------------------------- columns
def test_duplicate_header_names(tmp_path):
    path = tmp_path / "dup.csv"
    path.write_text("t,x,y,z,x,y,z,w\n0,1,2,3,4,5,6,7\n1,8,9,10,11,12,13,14\n")
    assert_allclose(read_csv_table(path, ["x", "y", "z"]), [[1, 2, 3], [8, 9, 10]])
    assert_allclose(
        read_csv_table(path, ["x.1", "#6", "z.1", "w"]), [[4, 5, 6, 7], [11, 12, 13, 14]]
    )
    with pytest.raises(ValueError, match="occurrence 3 of 'x'"):
        read_csv_table(path, ["x.2"])
    with pytest.raises(ValueError, match="#9"):
        read_csv_table(path, ["#9"])
    with pytest.raises(ValueError, match=r"no column\(s\) 'q'.*x\.1 or by position"):
        read_csv_table(path, ["q"])


def test_loader_reads_the_second_triple_by_name(tmp_path):
    t, P = surface_recording(n=300)
    path = tmp_path / "rec.csv"
    header = ["stamp", "x", "y", "z", "x", "y", "z"]
    with open(path, "w", newline="") as stream:
        writer = csv.writer(stream)
        writer.writerow(header)
        for k in range(len(t)):
            writer.writerow([repr(float(t[k])), 0.0, 0.0, 0.0, *(repr(float(v)) for v in P[k])])
    rec = recordings.load_recording(path, ["x.1", "y.1", "z.1"], "stamp", stationary=0)
    assert_allclose(rec.positions, P)
    assert rec.columns == ("x.1", "y.1", "z.1")


def test_malformed_rows_name_their_line(tmp_path):
    t, P = surface_recording(n=30)
    path = tmp_path / "bad.csv"
    write_recording(path, t, P)
    lines = path.read_text().splitlines()
    lines[7] = lines[7].replace(",", ",oops,", 1).rsplit(",", 1)[0]  # same field count
    path.write_text("\n".join(lines) + "\n")
    message = r"bad.csv:8:2: column 'x' \(column 2\): 'oops' is not a number"
    with pytest.raises(ValueError, match=message):
        recordings.load_recording(path)
    lines[7] = "1,2,3"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(ValueError, match=r"bad.csv:8: 3 field\(s\), but the header has 8"):
        recordings.load_recording(path)


def test_missing_file_and_column(tmp_path):
    with pytest.raises(ValueError, match="no such data file"):
        recordings.load_recording(tmp_path / "nope.csv")
    t, P = surface_recording(n=30)
    write_recording(tmp_path / "r.csv", t, P)
    with pytest.raises(ValueError, match="'speed'"):
        recordings.load_recording(tmp_path / "r.csv", "x,y,speed")


# ------------------------------------------------------------------- glitches
def test_glitches_are_found_counted_and_repaired(tmp_path):
    t, P = surface_recording(n=800)
    clean = P.copy()
    glitched = P.copy()
    glitched[300:320] *= -1.0  # tracker hemisphere flip, 20 samples
    glitched[500] += [0.4, -0.3, 0.2]  # one-sample spike
    glitched[600:602] += [-0.5, 0.1, 0.3]  # two-sample spike
    stamps = t.copy()
    stamps[100] = stamps[99]  # duplicate timestamp
    stamps[200] = stamps[198] - 0.001  # timestamp going back
    path = tmp_path / "glitches.csv"
    write_recording(path, stamps, glitched)
    text = path.read_text().splitlines()
    fields = text[1 + 700].split(",")
    fields[2] = ""  # a missing reading
    text[1 + 700] = ",".join(fields)
    path.write_text("\n".join(text) + "\n")

    rec = recordings.load_recording(path, stationary=0)
    report = rec.report
    assert (report.nan, report.duplicate_time, report.time_reversal) == (1, 1, 1)
    assert report.sign_flip == 20
    assert report.spike == 3
    assert (report.steps, report.gaps, report.too_short, report.stationary) == (0, 0, 0, 0)
    assert report.touched == 26 and report.n_kept == 800 - 6
    assert report.n_rows == 800 and report.n_trajectories == 1
    kept = np.setdiff1d(np.arange(800), [100, 200, 500, 600, 601, 700])
    assert_allclose(rec.positions, clean[kept])
    assert any("sign flip" in line for line in report.lines())
    # velocities stay sane across the repaired and bridged places
    assert np.linalg.norm(rec.U, axis=1).max() < 1.0


@pytest.mark.parametrize("z_noise", [0.0, 5e-4])
def test_smooth_motion_with_noise_in_one_axis_has_no_glitches(tmp_path, z_noise):
    # x and y noise-free and smooth: a robust scale pooled over the entries of the
    # residuals is ~0 here, which once made every sample a "spike"
    t = np.arange(3000) * 0.02
    noise = z_noise * np.random.default_rng(0).standard_normal(t.size)
    P = np.c_[0.1 * np.cos(3 * t), 0.1 * np.sin(3 * t), noise]
    write_recording(tmp_path / "clean.csv", t, P, ns=False)
    rec = recordings.load_recording(tmp_path / "clean.csv")
    assert rec.report.touched == 0, rec.report.lines()
    assert rec.X.shape[0] == t.size
    # the spike test still fires on such data
    P[1500] += [0.05, 0.0, 0.0]
    write_recording(tmp_path / "spike.csv", t, P, ns=False)
    assert recordings.load_recording(tmp_path / "spike.csv").report.spike == 1


def test_a_step_splits_the_trajectory(tmp_path):
    t, P = surface_recording(n=600)
    P[300:] += [0.3, 0.0, 0.0]  # the sensor is moved: no return
    write_recording(tmp_path / "step.csv", t, P)
    rec = recordings.load_recording(tmp_path / "step.csv", stationary=0)
    assert rec.report.steps == 1 and rec.report.n_trajectories == 2
    assert np.sum(rec.trajectory == 0) == 300


def test_sign_flip_repair_can_be_turned_off(tmp_path):
    t, P = surface_recording(n=600)
    P[200:220] *= -1.0
    write_recording(tmp_path / "flip.csv", t, P)
    rec = recordings.load_recording(tmp_path / "flip.csv", repair_sign_flips=False, stationary=0)
    # without the repair the stretch is longer than a spike: split off at both ends
    assert rec.report.sign_flip == 0 and rec.report.steps == 2
    assert rec.report.n_trajectories == 3 and np.sum(rec.trajectory == 1) == 20


def test_stationary_parts_are_dropped(tmp_path):
    t, P = surface_recording(n=900, noise=2e-4)
    rng = np.random.default_rng(3)
    P[400:600] = P[400] + 2e-4 * rng.standard_normal((200, 3))  # the hand rests
    write_recording(tmp_path / "rest.csv", t, P)
    rec = recordings.load_recording(tmp_path / "rest.csv")
    assert 180 <= rec.report.stationary <= 215
    assert not rec.moving[420:580].any() and rec.moving[:380].all()


# ----------------------------------------------------------- several trajectories
def test_trajectory_column_gaps_and_files(tmp_path):
    t1, P1 = surface_recording(n=300, seed=1)
    t2, P2 = surface_recording(n=200, seed=2)
    t = np.concatenate([t1, t2 + 0.001])  # ids separate them, not time
    write_recording(
        tmp_path / "ids.csv", t, np.vstack([P1, P2]),
        header=[*HEADER, "trial"], extra=[7] * 300 + [9] * 200,
    )  # fmt: skip
    rec = recordings.load_recording(tmp_path / "ids.csv", trajectory="trial", stationary=0)
    assert rec.report.n_trajectories == 2
    assert np.bincount(rec.trajectory).tolist() == [300, 200]
    assert rec.sources == ("ids.csv:7", "ids.csv:9")

    t3 = np.concatenate([t1, t1[-1] + 2.0 + t2])  # a 2 s pause in the log
    write_recording(tmp_path / "gap.csv", t3, np.vstack([P1, P2]))
    rec = recordings.load_recording([tmp_path / "gap.csv", tmp_path / "ids.csv"], stationary=0)
    assert rec.report.gaps == 1
    assert rec.report.n_trajectories == 3  # gap.csv splits in two; ids.csv is read as one
    assert rec.report.n_rows == 1000


def test_large_file_is_streamed_with_bounded_memory(tmp_path):
    n = 200_000
    path = tmp_path / "large.csv"
    rng = np.random.default_rng(0)
    values = np.column_stack([np.arange(n) * 0.02, rng.standard_normal((n, 7))])
    np.savetxt(path, values, fmt="%.6f", delimiter=",", header=",".join(HEADER), comments="")
    tracemalloc.start()
    table = read_csv_table(path, ["rosbagTimestamp", "x", "y", "z"], chunk_rows=16384)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert table.shape == (n, 4)
    assert_allclose(table[-1, 0], (n - 1) * 0.02)
    # the result is 6.4 MB; Python lists for every row would take well over 40 MB
    assert peak < 3 * table.nbytes + 8e6, f"peak {peak / 1e6:.1f} MB"


# ------------------------------------------------------------------- learning
def test_plane_normal_and_angle():
    t, P = surface_recording(n=500, noise=1e-4)
    normal, centre, rms = recordings.plane_normal(P)
    assert recordings.constraint_angle(normal[None], NORMAL) < 0.2
    assert rms == pytest.approx(1e-4, rel=0.2)
    assert recordings.constraint_angle([[0, 0, 1.0]], [1.0, 0, 0]) == pytest.approx(90)
    assert recordings.constraint_angle([[1.0, 1, 0]], [-1.0, -1, 0]) == pytest.approx(0, abs=1e-6)
    assert np.isnan(recordings.constraint_angle(np.zeros((0, 3)), [1.0, 0, 0]))
    with pytest.raises(ValueError, match="shape"):
        recordings.constraint_angle([[1.0, 0]], [1.0, 0, 0])


def test_surface_is_learnt_from_a_noisy_synthetic_recording(tmp_path):
    t, P = surface_recording(n=2000, noise=5e-4)
    P[900:930] *= -1.0
    write_recording(tmp_path / "plane.csv", t, P)
    rec = recordings.load_recording(tmp_path / "plane.csv")
    assert rec.report.sign_flip == 30
    result = recordings.validate_surface(rec)
    assert result.fit.n_constraints == 1 and result.heldout_fit.n_constraints == 1
    assert isinstance(result.fit.model, ConstraintModel)
    assert result.angle < 1.0
    learnt = result.fit.model.predict_constraint(rec.X[:1])[0]
    assert recordings.constraint_angle(learnt, NORMAL) < 1.0
    assert result.heldout_npoe < 0.01
    assert result.heldout_floor <= result.heldout_npoe + 1e-12
    assert result.n_train + result.n_test == rec.X.shape[0]
    assert result.n_train == round(0.7 * rec.X.shape[0])


def test_fit_surface_rule_and_fixed_s():
    t, P = surface_recording(n=1000, noise=5e-4)
    estimate = recordings.estimate_velocity(t, P)
    fit = recordings.fit_surface(P, estimate.velocities, estimate.difference_noise, rule="noise")
    assert fit.n_constraints == 1 and "10 x N sigma^2" in fit.rule
    ratios = fit.direction_energies / fit.noise_energy
    assert ratios[0] < 10 < ratios[1]  # the rule's margin is visible
    fixed = recordings.fit_surface(P, estimate.velocities, n_constraints=2)
    assert fixed.n_constraints == 2 and fixed.rule == "S = 2 given"
    with pytest.raises(ValueError, match="noise"):
        recordings.fit_surface(P, estimate.velocities, rule="noise")
    with pytest.raises(ValueError, match="rule"):
        recordings.fit_surface(P, estimate.velocities, rule="gap")
    with pytest.raises(ValueError, match="kind"):
        recordings.fit_surface(P, estimate.velocities, 1.0, kind="selection")


def test_closed_form_surface_fit_agrees_with_the_iterative_one():
    t, P = surface_recording(n=1000, noise=5e-4)
    estimate = recordings.estimate_velocity(t, P)
    sigma = estimate.difference_noise
    iterative = recordings.fit_surface(P, estimate.velocities, sigma)
    closed = recordings.fit_surface(P, estimate.velocities, sigma, method="closed_form")
    assert isinstance(closed.model, ClosedFormConstraint)
    assert closed.n_constraints == iterative.n_constraints == 1
    rows = [fit.model.predict_constraint(P[:1])[0] for fit in (iterative, closed)]
    assert recordings.constraint_angle(rows[1], NORMAL) < 1.0
    assert recordings.constraint_angle(rows[1], rows[0][0]) < 0.1
    with pytest.raises(ValueError, match="method"):
        recordings.fit_surface(P, estimate.velocities, sigma, method="newton")


def test_validate_surface_checks_its_input():
    with pytest.raises(ValueError, match="Recording"):
        recordings.validate_surface(np.zeros((3, 3)))


def test_plot_surface_recording_writes_a_png(tmp_path):
    from cclearn.recordings._figure import plot_surface_recording

    t, P = surface_recording(n=300)
    normal, centre, _ = recordings.plane_normal(P)
    path = tmp_path / "surface.png"
    plot_surface_recording(P, normal, centre, [-NORMAL], path, title="t")
    assert path.read_bytes().startswith(b"\x89PNG") and path.stat().st_size > 1000
    plot_surface_recording(P, normal, centre, np.zeros((0, 3)), path)
    with pytest.raises(ValueError, match="positions"):
        plot_surface_recording(P[:, :2], normal, centre, [NORMAL], path)


# ------------------------------------------------------------------- real data
@pytest.mark.skipif(not REAL.is_file(), reason=f"the real recording is absent: {REAL}")
def test_real_recording_gives_one_constraint_near_the_plane_normal():
    rec = recordings.load_recording(REAL, "x,y,z", "rosbagTimestamp")
    assert rec.report.n_rows == 3060 and rec.report.time_unit == "ns"
    assert rec.report.sign_flip == 51  # three hemisphere flips: 13 + 22 + 16 samples
    result = recordings.validate_surface(rec)
    assert result.fit.n_constraints == 1
    assert result.angle < 10.0
    assert result.heldout_npoe < 0.2


def test_the_package_exports_its_names_and_each_module_declares_its_own():
    import importlib

    assert sorted(recordings.__all__) == sorted(
        ["CleaningReport", "HELDOUT_SHARE", "QuadricSurface", "Recording", "SurfaceFit",
         "SurfaceValidation", "VelocityEstimate", "TIME_UNITS", "constraint_angle",
         "estimate_velocity", "fit_quadric", "fit_surface", "heldout_shares",
         "load_recording", "plane_normal", "to_seconds", "validate_surface"]
    )  # fmt: skip
    modules = ["_reading", "_cleaning", "_velocity", "_loading", "_report", "_geometry",
               "_surface", "_figure"]  # fmt: skip
    exported = set()
    for name in modules:
        module = importlib.import_module(f"cclearn.recordings.{name}")
        assert module.__all__, name
        assert all(hasattr(module, item) for item in module.__all__), name
        exported |= set(module.__all__)
    assert set(recordings.__all__) <= exported
