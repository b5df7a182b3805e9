"""
Iterative or closed-form step 2
===============================

Step 2 learns the constraint from the null-space and task-space components, either by the
paper's Algorithm 1 (:class:`~cclearn.ConstraintModel`, Levenberg–Marquardt, one vector at
a time) or in closed form (:class:`~cclearn.ClosedFormConstraint`, the estimator of
Armesto et al. 2018: eigenvectors of small moment matrices, no iterations).

Here both fit a free state-dependent constraint (``kind="state_dependent"``, "learn α") to
the *true* components of the three-link arm under the (x, z) constraint, 15 trajectories
per seed, six seeds. On true components the iterative fit is the more accurate and the
closed form the faster; on components learnt by step 1 the ranking can change (see the
guide *Iterative or closed form?*).
"""

import time

import matplotlib.pyplot as plt
import numpy as np

import cclearn
from cclearn.systems import make_arm

estimators = {
    "iterative": lambda seed: cclearn.ConstraintModel(
        "state_dependent", n_basis=30, random_state=seed
    ),
    "closed form": lambda seed: cclearn.ClosedFormConstraint(
        "state_dependent", n_basis=30, random_state=seed
    ),
}
errors = {name: [] for name in estimators}
seconds = {name: [] for name in estimators}
for seed in range(6):
    train = make_arm("xz", n_trajectories=15, random_state=seed)
    test = make_arm("xz", n_trajectories=15, random_state=100 + seed)
    for name, make in estimators.items():
        model = make(seed)
        start = time.perf_counter()
        model.fit(train.X, train.U_ns, train.U_ts)
        seconds[name].append(time.perf_counter() - start)
        N_learnt = model.predict_projection(test.X)
        errors[name].append(cclearn.metrics.nppe(test.N, N_learnt, test.Pi, test.U))

for name in estimators:
    print(
        f"{name:12s} median NPPE {np.median(errors[name]):.1e}, "
        f"median fit {np.median(seconds[name]):.3f} s"
    )

# %%
# One point per seed: the test NPPE (eq. (12)) of each method and the time its fit took.

fig, ax = plt.subplots(figsize=(5.5, 4))
for name, marker in zip(estimators, ["o", "s"], strict=True):
    ax.loglog(seconds[name], errors[name], marker, linestyle="none", label=name)
ax.set(xlabel="fit time [s]", ylabel="NPPE on test trajectories")
ax.set_title("arm (x, z), true components, 6 seeds")
ax.legend()
fig.tight_layout()
plt.show()
