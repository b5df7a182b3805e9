"""Simulated constrained systems with ground truth (Lin & Howard, §4.2-4.3; a 7-joint arm,
:mod:`.seven_dof`), and simulated tracker recordings on known surfaces (:mod:`.recording`)."""

from ._dataset import ConstrainedDataset
from .arm import (
    DEFAULT_DT,
    DEFAULT_GAIN,
    DEFAULT_LENGTHS,
    SELECTION_MATRICES,
    ThreeLinkArm,
    make_arm,
    rollout,
    selection_rows,
)
from .recording import (
    RECORDING_STROKES,
    RECORDING_SURFACES,
    SurfaceRecordingData,
    make_surface_recording,
    surface_normals,
)
from .seven_dof import SEVEN_DOF_CONSTRAINTS, make_seven_dof
from .surfaces import SURFACES, TASK_MODES, make_point_on_surface
from .synthetic import make_synthetic
from .toy import (
    TASK_GAIN,
    TOY_POLICIES,
    limit_cycle_policy,
    linear_policy,
    make_toy,
    sinusoidal_policy,
)

__all__ = [
    "DEFAULT_DT",
    "DEFAULT_GAIN",
    "DEFAULT_LENGTHS",
    "RECORDING_STROKES",
    "RECORDING_SURFACES",
    "SELECTION_MATRICES",
    "SEVEN_DOF_CONSTRAINTS",
    "SURFACES",
    "TASK_GAIN",
    "TASK_MODES",
    "TOY_POLICIES",
    "ConstrainedDataset",
    "SurfaceRecordingData",
    "ThreeLinkArm",
    "limit_cycle_policy",
    "linear_policy",
    "make_arm",
    "make_point_on_surface",
    "make_seven_dof",
    "make_surface_recording",
    "make_synthetic",
    "make_toy",
    "rollout",
    "selection_rows",
    "sinusoidal_policy",
    "surface_normals",
]
