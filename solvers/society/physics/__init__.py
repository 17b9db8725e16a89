"""Physics for the Actuation agent: the MuJoCo scene (hand URDF + object), the fingers'
controller, the grasp sequence with its disturbance protocol, and the result types."""

from solvers.society.physics.control import FingerController, FingerPlan
from solvers.society.physics.objects import SceneError
from solvers.society.physics.protocol import run
from solvers.society.physics.scene import Scene, fingertip_scene, hand_scene
from solvers.society.physics.types import (
    DEFAULT_MASS,
    DIRECTIONS,
    DirectionResult,
    SimulationOptions,
    SimulationResult,
    SimulationStatus,
)

__all__ = [
    "DEFAULT_MASS",
    "DIRECTIONS",
    "DirectionResult",
    "FingerController",
    "FingerPlan",
    "Scene",
    "SceneError",
    "SimulationOptions",
    "SimulationResult",
    "SimulationStatus",
    "fingertip_scene",
    "hand_scene",
    "run",
]
