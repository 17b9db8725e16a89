"""Grasps: the request's frames to the domain Mounting; the domain grasp motion to the
ROS-shaped wire Grasp and JointTrajectory (moveit_msgs/Grasp, trajectory_msgs)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from robot_models.arrays import Array
from robot_models.transforms import matrix_to_quaternion
from schemas import grasp as wire
from schemas.frames import Frames
from service.mappers.geometry import pose_to_matrix
from solvers.society.commands import Mounting
from solvers.society.grasp_motion import ArmPath, HandPostures


def mounting_of(frames: Frames | None) -> Mounting:
    """The domain mounting of a request's frames (each unset one its default)."""
    if frames is None:
        return Mounting()
    default = Mounting()
    a = frames.approach
    return Mounting(
        default.T_world_base if frames.arm_base is None else pose_to_matrix(frames.arm_base),
        default.T_flange_palm if frames.hand_mount is None else pose_to_matrix(frames.hand_mount),
        np.array(a.direction, dtype=float),
        float(a.distance),
    )


def duration_of(t: float) -> wire.Duration:
    """builtin_interfaces/Duration of t [s] >= 0, to the nanosecond."""
    ns = round(float(t) * 1e9)
    return wire.Duration(sec=ns // 10**9, nanosec=ns % 10**9)


def header(frame_id: str) -> wire.Header:
    return wire.Header(frame_id=frame_id)


def pose_stamped(T: Array, frame_id: str) -> wire.PoseStamped:
    """T (4, 4) in ``frame_id`` as a geometry_msgs/PoseStamped."""
    p = [float(x) for x in T[:3, 3]]
    q = [float(x) for x in matrix_to_quaternion(T[:3, :3])]
    return wire.PoseStamped(
        header=header(frame_id),
        pose=wire.PoseMsg(
            position=wire.Point(x=p[0], y=p[1], z=p[2]),
            orientation=wire.Quaternion(x=q[0], y=q[1], z=q[2], w=q[3]),
        ),
    )


def translation(
    direction: ArrayLike, frame_id: str, desired: float, minimum: float
) -> wire.GripperTranslation:
    d = [float(x) for x in np.asarray(direction, float)]
    return wire.GripperTranslation(
        direction=wire.Vector3Stamped(
            header=header(frame_id), vector=wire.Vector3(x=d[0], y=d[1], z=d[2])
        ),
        desired_distance=float(desired),
        min_distance=float(minimum),
    )


def joint_trajectory(
    frame_id: str, names: Sequence[str], positions: ArrayLike, times: ArrayLike
) -> wire.JointTrajectory:
    """Waypoints (rows of ``positions``) at ``times`` [s] from the start."""
    P = np.atleast_2d(np.asarray(positions, float))
    return wire.JointTrajectory(
        header=header(frame_id),
        joint_names=list(names),
        points=[
            wire.JointTrajectoryPoint(
                positions=[float(x) for x in row], time_from_start=duration_of(float(t))
            )
            for row, t in zip(P, np.asarray(times, float), strict=True)
        ],
    )


def posture(frame_id: str, postures: HandPostures, which: str) -> wire.JointTrajectory:
    """One hand posture (``open`` or ``grasp``) as a one-point trajectory, reached after
    the time to move between the two."""
    q = postures.open if which == "open" else postures.grasp
    return joint_trajectory(frame_id, postures.joint_names, [q], [postures.duration])


def arm_trajectory(frame_id: str, path: ArmPath) -> wire.JointTrajectory:
    return joint_trajectory(frame_id, path.joint_names, path.positions, path.times)
