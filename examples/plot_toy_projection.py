"""
Learn a constraint on the paper's toy system
============================================

The toy system of the paper's §4.2: a point in the plane follows a limit-cycle policy
π(x) while a task pulls it along a constraint direction â towards a target drawn per
demonstration. Only the states X and actions U are given to the learner; it returns the
null-space component ũ_ns(x), the constraint Ã and the projection Ñ = I − Ã⁺Ã.

The left panel shows the observed actions and the learnt null-space component on the
training points, the right one the true and learnt constraint directions.
"""

import matplotlib.pyplot as plt
import numpy as np

import cclearn
from cclearn.systems import make_toy

train = make_toy(150, "limit_cycle", random_state=0)
test = make_toy(150, "limit_cycle", theta=train.info["theta"], random_state=1)

model = cclearn.ProjectionLearner("state_independent", n_basis=16, random_state=0)
model.fit(train.X, train.U)
N_learnt = model.predict_projection(test.X)
U_ns = model.predict_null_space(train.X)

print("constraints found:", model.n_constraints_)
print(f"NPPE on the test points: {cclearn.metrics.nppe(test.N, N_learnt, test.Pi, test.U):.2e}")

# %%
# The learnt direction is the row of Ã; it is defined up to its sign, so the plot draws
# both the true â and the learnt row through the origin.

true_row = train.A[0, 0]
learnt_row = model.predict_constraint(test.X[:1])[0, 0]
angle = np.degrees(np.arccos(min(1.0, abs(true_row @ learnt_row))))
print(f"angle between the true and learnt constraint: {angle:.2e} degrees")

fig, (left, right) = plt.subplots(1, 2, figsize=(9, 4.2))
left.quiver(*train.X.T, *train.U.T, color="tab:blue", angles="xy", label="observed u")
left.quiver(*train.X.T, *U_ns.T, color="black", angles="xy", label="learnt ũ_ns")
left.set(title="training data", xlabel="x₁", ylabel="x₂", aspect="equal")
left.legend(loc="lower left")
for row, style, name in [(true_row, "k-", "true â"), (learnt_row, "r--", "learnt row of Ã")]:
    right.plot([-row[0], row[0]], [-row[1], row[1]], style, label=name)
right.set(title="constraint direction", xlim=(-1.1, 1.1), ylim=(-1.1, 1.1), aspect="equal")
right.legend(loc="lower left")
fig.tight_layout()
plt.show()
