"""Runners that reproduce the experiments of Lin & Howard (2016), §4.

Each module has a ``run(out_dir, *, trials, seed, jobs, progress, …)`` that writes
``<name>.json`` (raw numbers), ``<name>.md`` (a Markdown table, the paper's values beside
ours where the paper gives numbers) and ``<name>.png`` to ``out_dir`` and returns the JSON
content. Trial k is seeded from ``numpy.random.SeedSequence(seed).spawn(trials)[k]``.

========================  ===============================================  ==================
name                      paper                                            module
========================  ===============================================  ==================
``toy``                   Table 1, toy system, three policies              :mod:`.toy`
``arm``                   Table 2, three-link arm, learn α and learn Λ     :mod:`.arm`
``arm-dt0.1``             Table 2 with the arm simulated at dt = 0.1 s     :mod:`.arm`
``rank``                  Fig. 4, rank found by each objective             :mod:`.rank`
``sweep-size``            Fig. 6 left, errors against training-set size    :mod:`.sweep_size`
``sweep-noise``           Fig. 6 right, errors against training noise      :mod:`.sweep_noise`
``trajectories``          Fig. 7, arm paths under learnt and true Ñ        :mod:`.trajectories`
``adapt``                 §2, learnt Ñ and π̃ under a new constraint/task   :mod:`.adapt`
``compare``               iterative (Algorithm 1) against closed-form Ã     :mod:`.compare`
``surfaces``              beyond it: S and normals on curved recordings    :mod:`.surfaces`
``wiping``                §2 on a 7-joint arm: wiping tables never shown   :mod:`.wiping`
``lwr``                   Table 2 on a 7-joint arm, S = 1 to 5              :mod:`.lwr`
``demo``                  Table 2 in one short run (``cclearn demo``)      :mod:`.demo`
========================  ===============================================  ==================

The demo is not a reproduction: its ``run(out_dir, *, seed, n_trajectories, …)`` has no
trials and writes ``demo.json`` and its figures but no table, so it is run by ``cclearn
demo`` and is not in :data:`EXPERIMENTS` (what ``cclearn reproduce`` runs). Each module
draws its own figure (its ``plot_*`` function); the matplotlib helpers they share are in
:mod:`cclearn._plotting`.

These sit on top of the library (and need joblib, tqdm and matplotlib); ``import cclearn``
does not import them.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from . import (
    adapt,
    arm,
    compare,
    demo,
    lwr,
    rank,
    surfaces,
    sweep_noise,
    sweep_size,
    toy,
    trajectories,
    wiping,
)

__all__ = [
    "EXPERIMENTS",
    "adapt",
    "arm",
    "compare",
    "demo",
    "lwr",
    "rank",
    "surfaces",
    "sweep_noise",
    "sweep_size",
    "toy",
    "trajectories",
    "wiping",
]

#: Runner of each experiment of ``cclearn reproduce`` by its name, in the order ``all``
#: runs them.
EXPERIMENTS: dict[str, Callable[..., dict[str, Any]]] = {
    toy.NAME: toy.run,
    arm.NAME: arm.run,
    arm.COARSE_NAME: arm.run_coarse,
    rank.NAME: rank.run,
    sweep_size.NAME: sweep_size.run,
    sweep_noise.NAME: sweep_noise.run,
    trajectories.NAME: trajectories.run,
    adapt.NAME: adapt.run,
    compare.NAME: compare.run,
    surfaces.NAME: surfaces.run,
    wiping.NAME: wiping.run,
    lwr.NAME: lwr.run,
}
