"""What the Actuation agent is given besides the plan, and what it reports.

Units: [m], [rad], [s], [N], [kg]. Thresholds: ``strict`` (2 cm, 15 deg, the defaults) and
DexGraspBench's (10 cm, any rotation) are both evaluated on every run; ``held`` follows the
options' thresholds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

from robot_models.arrays import Array

DIRECTIONS: tuple[tuple[str, tuple[float, float, float]], ...] = (
    ("+x", (1.0, 0.0, 0.0)),
    ("-x", (-1.0, 0.0, 0.0)),
    ("+y", (0.0, 1.0, 0.0)),
    ("-y", (0.0, -1.0, 0.0)),
    ("+z", (0.0, 0.0, 1.0)),
    ("-z", (0.0, 0.0, -1.0)),
)
DEFAULT_MASS = 0.1  # [kg] an object without a mass
DEXGRASPBENCH_DISPLACEMENT = 0.10  # [m], any rotation
# The grip's damping ratio for the object's share of the mass: overdamped, because that
# share leaves out the fingers' own inertia and the object's coupled rotations. Swept on the
# grasp suite's plans, seed 0 and the held-out seed 1, the same plans at every ratio
# (docs/physics.md): 1 held 43 and 40 of 48, 3 held 44 and 43, 4, 5 and 8 held 44 and 44.
HOLD_DAMPING_RATIO = 5.0

# held: every push held; slipped: some push moved the object past the thresholds; dropped:
# the object moved past the displacement threshold under gravity alone (settling);
# unstable: NaN or a MuJoCo warning; time_limit: the wall-time limit ended it; error: the
# scene could not be built (``message`` says why).
SimulationStatus = Literal["held", "slipped", "dropped", "unstable", "time_limit", "error"]


@dataclass(frozen=True)
class SimulationOptions:
    timestep: float = 0.001  # [s], fixed
    push_acceleration: float = 10.0  # [m/s^2]; the push is this times the object's mass
    push_time: float = 1.0  # [s] per direction
    settle_time: float = 0.5  # [s] under gravity before the pushes
    approach_time: float = 0.3  # [s] palm from the approach pose to the hand pose
    close_speed: float = 0.1  # [m/s] of each fingertip's guarded move
    close_lead: float = 0.01  # [m] each guarded move ends along the site's normal this far
    close_dwell: float = 0.2  # [s] the targets wait at their lead points before that
    squeeze_time: float = 0.2  # [s] ramp of the targets from the touch to x_cmd
    preshape_clearance: float = 0.02  # [m] fingertips off the object in the pre-grasp
    approach_distance: float = 0.05  # [m] along the palm's -x axis
    max_displacement: float = 0.02  # [m]
    max_rotation: float | None = math.radians(15.0)  # [rad]; None: any rotation
    wall_time_limit: float = 30.0  # [s]
    solver_iterations: int = 100
    # the fingers' impedance damping: each finger's share of the object's mass damped at
    # this ratio along each stiffness direction (0: stiffness only, the joints' own damping)
    # while the fingers close, and at hold_damping_ratio from the squeeze on (the grip)
    damping_ratio: float = 1.0
    hold_damping_ratio: float = HOLD_DAMPING_RATIO
    # where the squeeze applies the packet's force: "touch" moves x_cmd with the point where
    # the guarded move found the object (x_touch + K^-1 f: the commanded force at the real
    # contact); "packet" keeps x_cmd as the packet gives it (the planned site + K^-1 f), so
    # a touch off the site adds K (site - x_touch) to the force
    anchor: Literal["touch", "packet"] = "touch"


@dataclass(frozen=True)
class DirectionResult:
    direction: str
    displacement: float  # [m] largest over the push, from the settled pose
    rotation: float  # [rad] largest over the push
    held: bool  # under the options' thresholds
    held_dexgraspbench: bool  # under 10 cm, any rotation
    max_penetration: float  # [m]
    max_contact_force: float  # [N]


@dataclass(frozen=True)
class SimulationResult:
    status: SimulationStatus
    message: str
    directions: tuple[DirectionResult, ...] = ()
    settle_displacement: float = math.nan  # [m] from the planned pose after settling
    settle_rotation: float = math.nan  # [rad]
    touched: tuple[str, ...] = ()  # fingers whose guarded move stopped at contact
    # [m] per touched finger: from where its guarded move touched to its planned site
    touch_offsets: tuple[tuple[str, float], ...] = ()
    max_penetration: float = 0.0  # [m] deepest hand-object penetration, whole run
    max_contact_force: float = 0.0  # [N] largest hand-object contact force, whole run
    simulated_time: float = 0.0  # [s]
    wall_time: float = 0.0  # [s]
    mass: float = DEFAULT_MASS  # [kg] as simulated
    friction: float = 0.0
    timestep: float = 0.001
    commanded_force: bool = True  # False: packets without forces, stiffness only
    final_object_pose: Array | None = field(default=None, compare=False)

    @property
    def held_all(self) -> bool:
        return self.status == "held"

    @property
    def held_all_dexgraspbench(self) -> bool:
        return bool(self.directions) and all(d.held_dexgraspbench for d in self.directions)
