"""A plan's grasp for robot software, in the shapes of ROS 2 messages: ``moveit_msgs/Grasp``
(``GET /v1/plans/{id}/grasp``) and ``trajectory_msgs/JointTrajectory`` (the hand's postures
and the arm's approach, ``GET /v1/plans/{id}/arm_trajectory``). Field names are the
messages', so the JSON loads into them as it is (e.g. rosbridge, rclpy message_conversion);
units are ROS's: metres, radians, seconds, newtons. See docs/reference.md."""

from __future__ import annotations

from pydantic import ConfigDict, Field

from schemas.common import Finite, WireModel


class _Message(WireModel):
    model_config = ConfigDict(extra="forbid", use_attribute_docstrings=True)


class Time(_Message):
    """builtin_interfaces/Time; zero: latest available (tf's convention)."""

    sec: int = 0
    """[s] whole seconds."""
    nanosec: int = 0
    """[ns] the rest, below 10^9."""


class Duration(_Message):
    """builtin_interfaces/Duration."""

    sec: int
    """[s] whole seconds."""
    nanosec: int
    """[ns] the rest, below 10^9."""


class Header(_Message):
    """std_msgs/Header."""

    stamp: Time = Time()
    """Zero: the data hold at any time."""
    frame_id: str
    """The frame the data are expressed in: ``world``, or a URDF link of the hand or arm."""


class Point(_Message):
    """geometry_msgs/Point [m]."""

    x: Finite
    """[m]"""
    y: Finite
    """[m]"""
    z: Finite
    """[m]"""


class Vector3(_Message):
    """geometry_msgs/Vector3."""

    x: Finite
    """x component (unit vector: no unit)."""
    y: Finite
    """y component."""
    z: Finite
    """z component."""


class Quaternion(_Message):
    """geometry_msgs/Quaternion, unit."""

    x: Finite
    """Vector part, x."""
    y: Finite
    """Vector part, y."""
    z: Finite
    """Vector part, z."""
    w: Finite
    """Scalar part (>= 0)."""


class PoseMsg(_Message):
    """geometry_msgs/Pose: the child frame's origin and orientation in the header's frame."""

    position: Point
    """[m] origin of the pose's frame, in the header's frame."""
    orientation: Quaternion
    """Rotation from the pose's frame to the header's frame."""


class PoseStamped(_Message):
    """geometry_msgs/PoseStamped."""

    header: Header
    """The frame the pose is in."""
    pose: PoseMsg
    """The pose."""


class Vector3Stamped(_Message):
    """geometry_msgs/Vector3Stamped."""

    header: Header
    """The frame the vector is in."""
    vector: Vector3
    """The vector (a unit direction here)."""


class GripperTranslation(_Message):
    """moveit_msgs/GripperTranslation: a straight-line motion of the end effector."""

    direction: Vector3Stamped
    """Unit direction of the motion, in the end-effector link's frame (header.frame_id)."""
    desired_distance: Finite
    """[m] the distance to move."""
    min_distance: Finite
    """[m] the least distance that still counts as done."""


class JointTrajectoryPoint(_Message):
    """trajectory_msgs/JointTrajectoryPoint."""

    positions: list[Finite]
    """[rad or m] each joint's position, in joint_names' order."""
    velocities: list[Finite] = Field(default_factory=list)
    """Empty: the controller interpolates (constant velocity between points is the timing's
    assumption)."""
    accelerations: list[Finite] = Field(default_factory=list)
    """Empty."""
    effort: list[Finite] = Field(default_factory=list)
    """Empty."""
    time_from_start: Duration
    """When this point is reached, from the trajectory's start."""


class JointTrajectory(_Message):
    """trajectory_msgs/JointTrajectory."""

    header: Header
    """frame_id: the robot's base (the arm's base link, or the hand's palm link)."""
    joint_names: list[str]
    """URDF joint names."""
    points: list[JointTrajectoryPoint]
    """Waypoints, time_from_start increasing."""


class Grasp(_Message):
    """moveit_msgs/Grasp of a plan."""

    id: str
    """The plan id."""
    pre_grasp_posture: JointTrajectory
    """The open hand, held during the approach: one point; time_from_start is the time to
    open from the grasp posture within the hand's joint velocity limits."""
    grasp_posture: JointTrajectory
    """The planned hand: one point; time_from_start is the time to close from the open
    posture within the hand's joint velocity limits."""
    grasp_pose: PoseStamped
    """The end-effector link's pose at the grasp (the plan's hand pose, moved to that link),
    in the world frame (frame_id ``world``)."""
    grasp_quality: Finite
    """The plan's Ferrari-Canny epsilon (metrics.epsilon, unit normal forces, torques over
    the torque scale): 0 without force closure, larger for a grasp that resists every
    wrench direction better; comparable between grasps of one object."""
    pre_grasp_approach: GripperTranslation
    """The approach motion toward the object, ending at the grasp pose."""
    post_grasp_retreat: GripperTranslation
    """The motion after closing, holding the object."""
    post_place_retreat: GripperTranslation
    """The motion after releasing the object: the retreat."""
    max_contact_force: Finite
    """[N] the largest planned contact force (its norm); 0 (moveit: no limit) when no grip
    forces hold the object."""
    allowed_touch_objects: list[str] = Field(default_factory=list)
    """Empty: the request names no collision objects."""
