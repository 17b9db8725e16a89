"""A stored plan's grasp for robot software (``GET /v1/plans/{id}/grasp``) and its arm's
approach trajectory (``GET /v1/plans/{id}/arm_trajectory``): models are loaded and the
motion computed here (solvers.society.grasp_motion), mapped by ``service.mappers.grasp``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from robot_models.arrays import Array
from robot_models.registry import load_arm, load_hand
from schemas.frames import Approach, Frames
from schemas.grasp import Grasp, GripperTranslation, JointTrajectory
from schemas.plan import Plan, PlanRequest
from service.errors import InvalidRequestError
from service.mappers.geometry import pose_out_to_matrix
from service.mappers.grasp import (
    arm_trajectory,
    mounting_of,
    pose_stamped,
    posture,
    translation,
)
from solvers.society.commands import mounted_arm_command
from solvers.society.grasp_motion import approach_path, hand_postures, link_in_palm

WORLD = "world"


class NoGraspError(InvalidRequestError):
    """The plan has nothing to hand over: no hand, or no hand pose."""


def _hand_pose(plan: Plan) -> Array:
    if plan.hand is None or plan.hand_pose is None:
        raise NoGraspError(f"plan {plan.id!r} has no hand pose: there is no grasp to give")
    return pose_out_to_matrix(plan.hand_pose)


def end_effector(req: PlanRequest, plan: Plan) -> tuple[str, Array]:
    """The end-effector link's name and T_palm_link: the request's (a hand frame fixed to
    the palm, or the arm's flange frame), by default the palm."""
    hand = load_hand(str(plan.hand))
    link = None if req.frames is None else req.frames.end_effector_link
    if link is None or link == hand.spec.palm_frame:
        return hand.spec.palm_frame, np.eye(4)
    if req.arm is not None and link == load_arm(req.arm).spec.flange_frame:
        return link, np.asarray(np.linalg.inv(mounting_of(req.frames).T_flange_palm), float)
    return link, link_in_palm(hand, link)


def check_end_effector(req: PlanRequest) -> None:
    """The request's end-effector link exists where it may (a RobotModelError otherwise)."""
    link = None if req.frames is None else req.frames.end_effector_link
    if link is None or req.hand is None:
        return
    hand = load_hand(req.hand)
    if link == hand.spec.palm_frame:
        return
    if req.arm is not None and link == load_arm(req.arm).spec.flange_frame:
        return
    link_in_palm(hand, link)


def motion(direction: Array, link: str, a: Approach) -> GripperTranslation:
    """A straight motion of the end effector: ``direction`` in the link's frame, the
    request's distances (the least one unset: the whole distance)."""
    least = a.distance if a.min_distance is None else a.min_distance
    return translation(direction, link, a.distance, least)


def grasp(req: PlanRequest, plan: Plan) -> Grasp:
    """The plan as a moveit_msgs/Grasp (docs/reference.md says where each number is from)."""
    T_world_palm = _hand_pose(plan)
    hand = load_hand(str(plan.hand))
    R_palm_world = T_world_palm[:3, :3].T
    outward = {
        c.finger: R_palm_world @ np.asarray(c.normal, float)
        for c in plan.contacts
        if c.finger is not None
    }
    postures = hand_postures(hand, {f.name: f.joints for f in plan.fingers}, outward)
    link, T_palm_link = end_effector(req, plan)
    R_link_palm = T_palm_link[:3, :3].T
    frames = req.frames or Frames()
    a = frames.approach
    r = frames.retreat or Approach(
        direction=[-x for x in a.direction], distance=a.distance, min_distance=a.min_distance
    )
    approach = motion(R_link_palm @ np.array(a.direction), link, a)
    back = motion(R_link_palm @ np.array(r.direction), link, r)
    forces = [np.asarray(c.force, dtype=float) for c in plan.contacts if None not in c.force]
    holds = bool(forces) and len(forces) == len(plan.contacts)
    return Grasp(
        id=plan.id,
        pre_grasp_posture=posture(hand.spec.palm_frame, postures, "open"),
        grasp_posture=posture(hand.spec.palm_frame, postures, "grasp"),
        grasp_pose=pose_stamped(T_world_palm @ T_palm_link, WORLD),
        grasp_quality=plan.metrics.epsilon,
        pre_grasp_approach=approach,
        post_grasp_retreat=back,
        post_place_retreat=back,
        max_contact_force=max(float(np.linalg.norm(f)) for f in forces) if holds else 0.0,
    )


@dataclass(frozen=True)
class ArmMotion:
    """The arm's approach trajectory, and whether the arm can follow it."""

    trajectory: JointTrajectory
    feasible: bool


def arm_motion(req: PlanRequest, plan: Plan, arm_name: str) -> ArmMotion:
    """The arm's straight-line approach (approach pose to grasp pose) as joint waypoints
    timed within the arm's velocity limits, in the request's frames."""
    T_world_palm = _hand_pose(plan)
    arm = load_arm(arm_name)
    mounting = mounting_of(req.frames)
    ac = mounted_arm_command(arm, T_world_palm, mounting)
    M_inv = np.linalg.inv(mounting.T_flange_palm)
    path = approach_path(
        arm,
        ac.T_base_approach @ M_inv,
        [ac.approach_joints[j] for j in arm.joint_names],
        [ac.joints[j] for j in arm.joint_names],
        ac.T_base_flange,
    )
    ok = ac.reachable and path.feasible and math.isfinite(float(path.times[-1]))
    return ArmMotion(arm_trajectory(arm.spec.base_frame, path), ok)
