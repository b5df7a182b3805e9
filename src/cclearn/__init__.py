"""cclearn: constraint-consistent learning.

Learn, from states X and actions U alone, the null-space component of the actions, the
constraint matrix Ã(x), the null-space projection Ñ(x) = I − Ã⁺Ã and the number of
constraints, following Lin & Howard, "Learning Null Space Projections in Operational Space
Formulation" (2016).

>>> import cclearn
>>> model = cclearn.ProjectionLearner(n_basis=16, random_state=0)  # doctest: +SKIP
>>> model.fit(X, U).predict_projection(X)                          # doctest: +SKIP
"""

from . import metrics, recordings
from ._step2 import IdentifiabilityWarning
from .closed_form import CLOSED_FORM_KINDS, ClosedFormConstraint
from .constraints import KINDS, ConstraintModel
from .null_space import NullSpaceComponent
from .objectives import OBJECTIVES
from .persistence import load, save
from .policy import PolicyLearner
from .projection import ProjectionLearner
from .simulate import simulate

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
    "load",
    "metrics",
    "recordings",
    "save",
    "simulate",
    "__version__",
]
