"""The planner's convex subproblems (capability, task error, grasp forces, migration, hand
step, differential IK), each on one ``Subproblem`` base, and the contact systems they take.

Every subproblem is built once per shape and re-solved: ``solve(...)`` returns a result that
keeps its validated ``data``, and ``inspect(result.data)`` gives the cvxpy problem of that
solve with its Parameters assigned.
"""

from solvers.subproblems.capability import (
    BasisCapability,
    CapabilityData,
    CapabilityForm,
    CapabilityResult,
    WrenchCapability,
)
from solvers.subproblems.contact_system import (
    CAPABILITY_KINDS,
    ContactSystem,
    ShapeKey,
    as_shape_key,
    ellipsoid_from_pcas,
    fingertip_system,
    from_contacts,
    nominal_sigma,
    normal_force_bound,
    object_only_system,
    torque_polytope,
)
from solvers.subproblems.differential_ik import (
    DifferentialIK,
    IKForm,
    IKStepData,
    IKStepResult,
)
from solvers.subproblems.grasp_forces import (
    CLOSURE_TOLERANCE,
    OBJECTIVES,
    GraspForceData,
    GraspForceForm,
    GraspForceOptimization,
    GraspForces,
    force_closure_margin,
)
from solvers.subproblems.hand_step import (
    HandStep,
    HandStepData,
    HandStepForm,
    HandStepResult,
    conditioning_model,
    fingertip_motion,
    task_model,
    virtual_displacement_search,
    virtual_displacements,
)
from solvers.subproblems.ik import IKResult, arm_ik, finger_ik, rotation_vector
from solvers.subproblems.metrics import GraspMetrics, epsilon_l1, grasp_metrics
from solvers.subproblems.migration import (
    MigrationData,
    MigrationForm,
    MigrationForms,
    MigrationStep,
    ObjectMigration,
    residual_jacobians,
)
from solvers.subproblems.rank import RANK_TOLERANCE, wrench_rank, wrench_space_basis
from solvers.subproblems.reach import FingerReach
from solvers.subproblems.subproblem import Subproblem
from solvers.subproblems.task import TaskSet, task_set
from solvers.subproblems.task_error import (
    ERROR_MODELS,
    TaskError,
    TaskErrorData,
    TaskErrorForm,
    TaskErrorResult,
)

__all__ = [
    "CAPABILITY_KINDS",
    "CLOSURE_TOLERANCE",
    "ERROR_MODELS",
    "OBJECTIVES",
    "RANK_TOLERANCE",
    "BasisCapability",
    "CapabilityData",
    "CapabilityForm",
    "CapabilityResult",
    "ContactSystem",
    "DifferentialIK",
    "FingerReach",
    "GraspForceData",
    "GraspForceForm",
    "GraspForceOptimization",
    "GraspForces",
    "GraspMetrics",
    "HandStep",
    "HandStepData",
    "HandStepForm",
    "HandStepResult",
    "IKForm",
    "IKResult",
    "IKStepData",
    "IKStepResult",
    "MigrationData",
    "MigrationForm",
    "MigrationForms",
    "MigrationStep",
    "ObjectMigration",
    "ShapeKey",
    "Subproblem",
    "TaskError",
    "TaskErrorData",
    "TaskErrorForm",
    "TaskErrorResult",
    "TaskSet",
    "WrenchCapability",
    "arm_ik",
    "as_shape_key",
    "conditioning_model",
    "ellipsoid_from_pcas",
    "epsilon_l1",
    "finger_ik",
    "fingertip_motion",
    "fingertip_system",
    "force_closure_margin",
    "from_contacts",
    "grasp_metrics",
    "nominal_sigma",
    "normal_force_bound",
    "object_only_system",
    "residual_jacobians",
    "rotation_vector",
    "task_model",
    "task_set",
    "torque_polytope",
    "virtual_displacement_search",
    "virtual_displacements",
    "wrench_rank",
    "wrench_space_basis",
]
