"""Recordings on flat and curved surfaces: is S = 1, and how close are the learnt normals?

Beyond the paper (issue: a finger on a surface has one constraint, flat or curved). Each
trial is one simulated tracker recording (:func:`cclearn.systems.make_surface_recording`)
of one case, the cases cycling through every surface (plane, sphere, cylinder, saddle),
stroke kind (circles, free strokes) and tracker noise level (the simulator's default, and
three times its noise), so that 16 trials cover each case once. The recording goes through
the whole pipeline a user's file does: written to CSV, read, cleaned and differentiated by
:func:`cclearn.recordings.load_recording`, then fitted by
:func:`cclearn.recordings.fit_surface`:

* with each kind (``state_independent``, ``state_dependent``) and the held-out rule for S
  (the default), and with the constant kind and the noise-tied rule that came before it;
* scored by S (right when 1) and, where S = 1, by the median angle between the learnt
  constraint and the surface's true normals at the samples, and against the normals of the
  quadric and of the plane fitted to the positions (what a user without ground truth sees).
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from .. import recordings
from .._plotting import new_figure, save_figure
from ..recordings._surface import _median_angle
from ..systems import RECORDING_STROKES, RECORDING_SURFACES, make_surface_recording
from ._common import (
    RunClock,
    markdown_table,
    prepare_output,
    run_time_text,
    run_trials,
    trial_seeds,
    write_json,
    write_text,
)

__all__ = ["CASES", "FITS", "NAME", "NOISE_LEVELS", "run", "surface_trial"]

NAME = "surfaces"
#: Tracker settings of :func:`~cclearn.systems.make_surface_recording`: its defaults, and
#: three times their noise.
NOISE_LEVELS: dict[str, dict[str, float]] = {
    "default": {},
    "noisy": {"noise": 0.0015, "coloured_noise": 0.003, "press": 0.003},
}
#: (surface, strokes, noise level) of trial i is CASES[i % len(CASES)].
CASES = tuple(
    (surface, strokes, level)
    for surface in RECORDING_SURFACES
    for strokes in RECORDING_STROKES
    for level in NOISE_LEVELS
)
#: The fits of each recording: label → (kind, rule).
FITS = {
    "state-dependent, held-out rule": ("state_dependent", "heldout"),
    "constant, held-out rule": ("state_independent", "heldout"),
    "constant, noise rule": ("state_independent", "noise"),
}


def surface_trial(task: tuple[int, int]) -> dict[str, Any]:
    """One recording: ``task`` is (case index into :data:`CASES`, seed)."""
    index, seed = task
    surface, strokes, level = CASES[index]
    data = make_surface_recording(surface, strokes, random_state=seed, **NOISE_LEVELS[level])
    with tempfile.TemporaryDirectory() as folder:
        path = data.write_csv(Path(folder) / "recording.csv")
        recording = recordings.load_recording(path, time="time_ns", trajectory="trajectory")
    X, U = recording.X, recording.U
    truth = data.normals(X)
    normal = recordings.plane_normal(recording.positions)[0]
    quadric = recordings.fit_quadric(recording.positions)
    quadric_normals = quadric.normals(X)
    result: dict[str, Any] = {
        "surface": surface,
        "strokes": strokes,
        "noise": level,
        "seed": seed,
        "n_samples": int(X.shape[0]),
    }
    import warnings

    for label, (kind, rule) in FITS.items():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # a thin margin is recorded as "uncertain"
            fit = recordings.fit_surface(
                X,
                U,
                recording.report.difference_noise,
                kind=kind,
                rule=rule,
                groups=recording.trajectory,
            )
        entry: dict[str, Any] = {"n_constraints": int(fit.n_constraints)}
        if fit.heldout_shares is not None:
            entry["shares"] = [float(r) for r in fit.heldout_shares]
            entry["uncertain"] = bool(fit.uncertain)
        if fit.n_constraints == 1:
            entry["true_angle"] = _median_angle(fit.model, X, truth)
            entry["quadric_angle"] = _median_angle(fit.model, X, quadric_normals)
            entry["plane_angle"] = _median_angle(fit.model, X, np.broadcast_to(normal, X.shape))
        result[label] = entry
    return result


def _summary_of(results: list[dict[str, Any]], label: str) -> dict[str, Any]:
    entries = [r[label] for r in results]
    right = [e["n_constraints"] == 1 for e in entries]
    summary: dict[str, Any] = {
        "s_right": int(sum(right)),
        "trials": len(entries),
        "s_found": [e["n_constraints"] for e in entries],
    }
    for key in ("true_angle", "quadric_angle", "plane_angle"):
        values = [e[key] for e in entries if key in e]
        summary[key] = {
            "median": float(np.median(values)) if values else None,
            "max": float(np.max(values)) if values else None,
        }
    if "shares" in entries[0]:
        summary["uncertain"] = int(sum(e["uncertain"] for e in entries))
    return summary


def summarise_trials(results: list[dict[str, Any]]) -> dict[str, Any]:
    """Per fit: overall, per surface and per noise level, S right and median angles."""
    summary: dict[str, Any] = {}
    for label in FITS:
        summary[label] = {"all": _summary_of(results, label)}
        for surface in RECORDING_SURFACES:
            chosen = [r for r in results if r["surface"] == surface]
            if chosen:
                summary[label][surface] = _summary_of(chosen, label)
        for level in NOISE_LEVELS:
            chosen = [r for r in results if r["noise"] == level]
            if chosen:
                summary[label][f"noise {level}"] = _summary_of(chosen, label)
    return summary


def run(
    out_dir: str | os.PathLike,
    *,
    trials: int = 48,
    seed: int = 0,
    jobs: int = 2,
    progress: bool = True,
) -> dict[str, Any]:
    """Run the recordings; write ``surfaces.json``, ``surfaces.md`` and ``surfaces.png``.

    Returns
    -------
    dict
        The content of ``surfaces.json``: ``trials`` (one record per recording),
        ``summary`` (per fit and group: S right, the S found, median and largest angles
        in degrees), ``seconds`` (and ``trials_run``, ``trials_read_back``), ``seed``, ``share``
        (the held-out rule's threshold).
    """
    out_dir = prepare_output(out_dir)
    clock = RunClock()
    seeds = trial_seeds(seed, trials)
    tasks = [(i % len(CASES), s) for i, s in enumerate(seeds)]
    results = run_trials(surface_trial, tasks, n_jobs=jobs, desc=NAME, progress=progress)
    content = {
        "trials": results,
        "summary": summarise_trials(results),
        **clock.summary(),
        "n_trials": trials,
        "seed": seed,
        "share": recordings.HELDOUT_SHARE,
    }
    write_json(out_dir / f"{NAME}.json", content)
    write_text(out_dir / f"{NAME}.md", format_markdown(content))
    plot_surfaces(results, out_dir / f"{NAME}.png")
    return content


def _angle(entry: dict[str, Any]) -> str:
    return "n/a" if entry["median"] is None else f"{entry['median']:.2f} ({entry['max']:.2f})"


def format_markdown(content: dict[str, Any]) -> str:
    """S right and median (largest) angles per fit, overall and per group."""
    rows = []
    for label, groups in content["summary"].items():
        for group, entry in groups.items():
            rows.append(
                [
                    label,
                    group,
                    f"{entry['s_right']}/{entry['trials']}",
                    _angle(entry["true_angle"]),
                    _angle(entry["quadric_angle"]),
                    _angle(entry["plane_angle"]),
                ]
            )
    return (
        f"# Recordings on flat and curved surfaces ({content['n_trials']} simulated "
        f"recordings, seed {content['seed']})\n\n"
        "Each recording: 6 trajectories of 12 s at 50 Hz on a plane, sphere (radius 0.25 m), "
        "cylinder or saddle, circles or free strokes, with tracker noise, the finger pressing "
        "into and off the surface, sign flips and dropped samples (`cclearn.systems."
        "make_surface_recording`; `noisy`: three times the default noise). Angles in degrees "
        "between the learnt constraint and the normals, median over samples, then median "
        "(largest) over recordings with S = 1.\n\n"
        + markdown_table(
            [
                "fit",
                "recordings",
                "S = 1",
                "to true normals",
                "to the quadric's",
                "to the plane's",
            ],
            rows,
        )
        + f"\nHeld-out rule threshold {content['share']:g}. {run_time_text(content)}.\n"
    )


def plot_surfaces(results: list[dict[str, Any]], path: str | os.PathLike) -> None:
    """Left: angle to the true normals per recording, by case and fit. Right: the held-out
    shares of the first and second constraint vector against the threshold."""
    figure = new_figure((11.0, 4.2))
    left, right = figure.subplots(1, 2, width_ratios=(1.6, 1.0))
    cases = [(s, k) for s in RECORDING_SURFACES for k in RECORDING_STROKES]
    markers = {"state-dependent, held-out rule": "o", "constant, held-out rule": "s"}
    for offset, (label, marker) in zip((-0.15, 0.15), markers.items(), strict=True):
        xs, ys, noisy = [], [], []
        for r in results:
            entry = r[label]
            if "true_angle" in entry:
                xs.append(cases.index((r["surface"], r["strokes"])) + offset)
                ys.append(max(entry["true_angle"], 1e-3))
                noisy.append(r["noise"] == "noisy")
        xs, ys, noisy = np.array(xs), np.array(ys), np.array(noisy, dtype=bool)
        for chosen, fill in ((~noisy, True), (noisy, False)):
            if chosen.any():
                left.scatter(
                    xs[chosen], ys[chosen], marker=marker, s=22,
                    facecolors=None if fill else "none",
                    edgecolors="tab:blue" if marker == "o" else "tab:orange",
                    color="tab:blue" if marker == "o" else "tab:orange",
                    label=f"{label} ({'default' if fill else 'noisy'} tracker)",
                )  # fmt: skip
    left.set_yscale("log")
    left.set_xticks(range(len(cases)), [f"{s}\n{k}" for s, k in cases], fontsize="small")
    left.set_ylabel("median angle to the true normals (deg)")
    left.legend(fontsize="x-small", loc="lower right")
    left.set_title("Learnt normals (recordings with S = 1)", fontsize="medium")
    label = "state-dependent, held-out rule"
    shares = np.array([r[label]["shares"] for r in results])
    for column, colour in ((0, "tab:green"), (1, "tab:red")):
        right.hist(
            np.log10(shares[:, column]), bins=20, color=colour, alpha=0.7,
            label=f"vector {column + 1}",
        )  # fmt: skip
    right.axvline(np.log10(recordings.HELDOUT_SHARE), color="black", linestyle="--")
    right.set_xlabel("log10 held-out share (0: an average direction)")
    right.set_ylabel("recordings")
    right.legend(fontsize="small")
    right.set_title("Held-out shares; dashed: the threshold", fontsize="medium")
    save_figure(figure, path)
