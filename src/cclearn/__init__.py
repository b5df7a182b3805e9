"""cclearn: constraint-consistent learning.

Learn, from states X and actions U alone, the null-space component of the actions, the
constraint matrix Ã(x), the null-space projection Ñ(x) = I − Ã⁺Ã and the number of
constraints, following Lin & Howard, "Learning Null Space Projections in Operational Space
Formulation" (2016).

>>> import cclearn
>>> model = cclearn.ProjectionLearner(n_basis=16, random_state=0)  # doctest: +SKIP
>>> model.fit(X, U).predict_projection(X)                          # doctest: +SKIP
"""

from . import kinematics, metrics, recordings
from ._closed_form import CLOSED_FORM_KINDS, ClosedFormConstraint
from ._constraints import KINDS, ConstraintModel
from ._null_space import NullSpaceComponent
from ._objectives import OBJECTIVES
from ._persistence import load, save
from ._policy import PolicyLearner
from ._projection import ProjectionLearner
from ._refine import refine_constraint, refine_rank, refine_with_null_space
from ._simulate import constraint_projection, simulate
from ._step2 import IdentifiabilityWarning

__version__ = "0.1.0"

__all__ = [
    "CLOSED_FORM_KINDS",
    "ClosedFormConstraint",
    "ConstraintModel",
    "IdentifiabilityWarning",
    "KINDS",
    "NullSpaceComponent",
    "OBJECTIVES",
    "PolicyLearner",
    "ProjectionLearner",
    "constraint_projection",
    "kinematics",
    "load",
    "metrics",
    "recordings",
    "refine_constraint",
    "refine_rank",
    "refine_with_null_space",
    "save",
    "simulate",
    "__version__",
]
