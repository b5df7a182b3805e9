"""
Carry a learnt behaviour to a new constraint
============================================

The paper's motivation (§2): learn the policy π underneath a constraint, then predict the
motion under a constraint never seen. The same limit-cycle behaviour is observed under
three constant constraints; step 1 gives the null-space components ũ_ns, a
:class:`~cclearn.PolicyLearner` learns π̃ from them, and :func:`cclearn.simulate` rolls the
learnt and the true policy out under a new constraint. A policy learnt under one constraint
alone has never seen π along that constraint's normal and fails under the new one.
"""

import matplotlib.pyplot as plt
import numpy as np

import cclearn
from cclearn import constraint_projection
from cclearn.systems import limit_cycle_policy, make_toy

X, U_ns = [], []
for k, theta in enumerate([0.3, 1.35, 2.4]):
    data = make_toy(150, "limit_cycle", theta=theta, random_state=k)
    model = cclearn.ProjectionLearner("state_independent", random_state=k).fit(data.X, data.U)
    X.append(data.X)
    U_ns.append(model.predict_null_space(data.X))
pooled = cclearn.PolicyLearner(n_basis=16, random_state=0).fit(np.vstack(X), np.vstack(U_ns))
single = cclearn.PolicyLearner(n_basis=16, random_state=0).fit(X[0], U_ns[0])

N_new = constraint_projection([[np.cos(2.0), np.sin(2.0)]])  # the new constraint's normal
start = np.array([[0.6, -0.2], [-0.4, 0.5]])
true, _ = cclearn.simulate(start, 50, policy=limit_cycle_policy, projection=N_new, dt=0.05)
paths = {
    "three constraints pooled": cclearn.simulate(
        start, 50, policy=pooled.predict, projection=N_new, dt=0.05
    )[0],
    "one constraint": cclearn.simulate(
        start, 50, policy=single.predict, projection=N_new, dt=0.05
    )[0],
}
for name, path in paths.items():
    rms = np.sqrt(np.mean(np.sum((path - true) ** 2, axis=-1)))
    print(f"{name}: RMS state error {rms:.3g}")

# %%
# Left: the true policy (black) and the two learnt ones on a grid. Right: the first state
# coordinate along the rollouts under the new constraint, true (black) and predicted.

grid = np.stack(np.meshgrid(np.linspace(-1, 1, 9), np.linspace(-1, 1, 9)), -1).reshape(-1, 2)
fig, (left, right) = plt.subplots(1, 2, figsize=(10, 4.5))
left.quiver(*grid.T, *limit_cycle_policy(grid).T, color="black", angles="xy", label="true π")
for learner, colour, name in [(pooled, "tab:green", "pooled"), (single, "tab:red", "one")]:
    left.quiver(*grid.T, *learner.predict(grid).T, color=colour, angles="xy", label=f"π̃, {name}")
left.set(title="policy fields", xlabel="x₁", ylabel="x₂", aspect="equal")
left.legend(loc="lower left")
steps = np.arange(true.shape[1])
for j in range(start.shape[0]):
    right.plot(steps, true[j, :, 0], "k-", lw=2, label="true" if j == 0 else None)
    for (name, path), colour in zip(paths.items(), ["tab:green", "tab:red"], strict=True):
        right.plot(steps, path[j, :, 0], "--", color=colour, label=name if j == 0 else None)
right.set(title="under a constraint never seen", xlabel="step", ylabel="x₁")
right.legend()
fig.tight_layout()
plt.show()
