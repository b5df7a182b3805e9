"""
Iterative or closed-form step 2
===============================

Step 2 learns the constraint from step 1's null-space component, either by the paper's
Algorithm 1 (``method="iterative"``, Levenberg–Marquardt, one vector at a time) or in
closed form (``method="closed_form"``, the estimator of Armesto et al. 2018, eigenvectors
of small moment matrices). This example fits both to the same toy data sets, eight seeds
of 150 points each, and compares the projected policy error NPPE (eq. (12)) and the time of
the fit.
"""

import time

import matplotlib.pyplot as plt
import numpy as np

import cclearn
from cclearn.systems import make_toy

seeds = range(8)
errors = {"iterative": [], "closed_form": []}
seconds = {"iterative": [], "closed_form": []}
for seed in seeds:
    train = make_toy(150, "limit_cycle", random_state=seed)
    test = make_toy(150, "limit_cycle", theta=train.info["theta"], random_state=100 + seed)
    for method in errors:
        model = cclearn.ProjectionLearner(
            "state_independent", n_basis=16, method=method, refine=False, random_state=seed
        )
        start = time.perf_counter()
        model.fit(train.X, train.U)
        seconds[method].append(time.perf_counter() - start)
        N_learnt = model.predict_projection(test.X)
        errors[method].append(cclearn.metrics.nppe(test.N, N_learnt, test.Pi, test.U))

for method in errors:
    print(
        f"{method:12s} median NPPE {np.median(errors[method]):.2e}, "
        f"median fit {np.median(seconds[method]):.3f} s"
    )

# %%
# Each point is one seed; both methods share step 1 up to its random starts, so most of the
# spread comes from step 1 (see the guide *Iterative or closed form?*).

fig, ax = plt.subplots(figsize=(5, 4))
ax.loglog(errors["iterative"], errors["closed_form"], "o")
low = min(min(errors["iterative"]), min(errors["closed_form"]))
high = max(max(errors["iterative"]), max(errors["closed_form"]))
ax.plot([low, high], [low, high], "k:", label="equal error")
ax.set(xlabel="NPPE, iterative", ylabel="NPPE, closed form", title="toy system, 8 seeds")
ax.legend()
fig.tight_layout()
plt.show()
