"""cclearn: constraint-consistent learning.

Learn, from states X and actions U alone, the null-space component of the actions, the
constraint matrix Ã(x), the null-space projection Ñ(x) = I − Ã⁺Ã and the number of
constraints, following Lin & Howard, "Learning Null Space Projections in Operational Space
Formulation" (2016).

>>> import cclearn
>>> model = cclearn.ProjectionLearner(n_basis=16, random_state=0)  # doctest: +SKIP
>>> model.fit(X, U).predict_projection(X)                          # doctest: +SKIP
"""

from . import metrics
from .constraints import KINDS, ConstraintModel
from .null_space import NullSpaceComponent
from .objectives import OBJECTIVES
from .persistence import load, save
from .projection import ProjectionLearner

__version__ = "0.1.0"

__all__ = [
    "ConstraintModel",
    "KINDS",
    "NullSpaceComponent",
    "OBJECTIVES",
    "ProjectionLearner",
    "load",
    "metrics",
    "save",
    "__version__",
]
