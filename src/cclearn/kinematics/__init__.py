"""Kinematics of serial arms of revolute joints, batched over configurations.

:class:`SerialChain` gives forward kinematics (end-effector poses, (n, 4, 4)) and the
geometric Jacobian in the base frame ((n, 6, n_joints), rows linear then angular velocity)
for n configurations at once, and :meth:`SerialChain.jacobian_function` the callable
``X -> J(X)`` that ``ConstraintModel(kind="selection", jacobian=...)`` takes. Chains come
from joint origins and axes (as in URDF), from Denavit–Hartenberg rows
(:meth:`SerialChain.from_dh`), from a URDF file (:meth:`SerialChain.from_urdf`, needs the
extra ``cclearn[urdf]``), or ready-made for two real arms: :func:`panda` and
:func:`iiwa14`.

>>> from cclearn.kinematics import panda
>>> arm = panda()
>>> q = arm.random_configurations(1000, random_state=0)
>>> arm.jacobian(q).shape, arm.jacobian(q, rows=[0, 1, 2]).shape
((1000, 6, 7), (1000, 3, 7))
"""

from ._chain import OPERATIONAL_ROWS, JacobianFunction, SerialChain
from ._dh import DH_CONVENTIONS
from ._models import iiwa14, panda

__all__ = [
    "DH_CONVENTIONS",
    "OPERATIONAL_ROWS",
    "JacobianFunction",
    "SerialChain",
    "iiwa14",
    "panda",
]
