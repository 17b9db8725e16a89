"""The upload worker: builds an uploaded hand (its Pinocchio model, kinematic chains and
collision geometry) in a process of its own, under a memory and a CPU-time limit
(``resource.setrlimit``), so a hand that is too much for the limits fails there and never
in the server. It answers with one message: ``Built`` (the fingers, for the reply) or
``Refused`` (why the hand cannot be used)."""

from __future__ import annotations

import math
import resource
import sys
import traceback
from dataclasses import dataclass
from multiprocessing.connection import Connection
from typing import Any


@dataclass(frozen=True)
class BuiltFinger:
    name: str
    tip_frame: str
    tip_radius: float  # [m]
    joints: tuple[str, ...]


@dataclass(frozen=True)
class Built:
    fingers: tuple[BuiltFinger, ...]


@dataclass(frozen=True)
class Refused:
    detail: str


def _virtual_size() -> int:
    """This process's virtual memory [bytes] (the address-space limit counts from here)."""
    with open("/proc/self/status", encoding="ascii") as f:
        for line in f:
            if line.startswith("VmSize:"):
                return int(line.split()[1]) * 1024
    return 0


def limit_resources(memory_bytes: int, cpu_seconds: float) -> None:
    """At most ``memory_bytes`` more address space and ``cpu_seconds`` of CPU from now."""
    cpu = resource.getrusage(resource.RUSAGE_SELF)
    used = cpu.ru_utime + cpu.ru_stime
    soft = math.ceil(used + cpu_seconds)
    resource.setrlimit(resource.RLIMIT_CPU, (soft, soft + 1))
    limit = _virtual_size() + memory_bytes
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))


def check_hand(urdf_xml: str, mapping: dict[str, Any]) -> Built:
    """Build the hand as the planner will, and check what the planner needs of it: a model,
    finger chains whose kinematics are valid (KinematicChain), nominal joints inside their
    limits, finite kinematics over each finger's range, and collision geometry. Raises a
    RobotModelError saying what is wrong."""
    import numpy as np

    from robot_models.errors import SpecError
    from robot_models.hand import Hand
    from robot_models.spec import HandSpec, parse_spec
    from solvers.society.clearance import HandClearance

    spec = parse_spec(mapping)
    if not isinstance(spec, HandSpec):
        raise SpecError("the spec is not a hand's")
    hand = Hand(urdf_xml, spec)
    rng = np.random.default_rng(0)
    for f in hand.fingers.values():
        if not f.within_limits(f.nominal):
            raise SpecError(f"finger {f.name!r}: its nominal joints lie outside their limits")
        Q = f.lower + rng.random((64, f.dof)) * (f.upper - f.lower)
        p, index = f.batch_index(np.vstack([Q, f.lower, f.upper, f.nominal]))
        if not (np.all(np.isfinite(p)) and np.all(np.isfinite(index))):
            raise SpecError(f"finger {f.name!r}: its kinematics are not finite over its range")
    try:
        HandClearance(hand)
    except Exception as exc:  # coal and Pinocchio raise what they raise
        raise SpecError(f"its collision geometry cannot be built: {exc}") from exc
    return Built(
        tuple(
            BuiltFinger(f.name, f.spec.tip_frame, f.tip_radius, f.joint_names)
            for f in hand.fingers.values()
        )
    )


def build_worker(
    conn: Connection,
    urdf_xml: str,
    mapping: dict[str, Any],
    memory_bytes: int,
    cpu_seconds: float,
) -> None:
    """Check the hand under the limits and send Built or Refused; exit."""
    reply: Built | Refused
    try:
        # What the build imports is imported before the limits (a forkserver that preloads
        # the planner has it already): the budget is the hand's alone.
        import robot_models.hand  # noqa: F401
        import solvers.society.clearance  # noqa: F401
        from robot_models.errors import RobotModelError

        limit_resources(memory_bytes, cpu_seconds)
        try:
            reply = check_hand(urdf_xml, mapping)
        except RobotModelError as exc:
            reply = Refused(" ".join(str(exc).split())[:500])
    except MemoryError:
        reply = Refused(f"building the hand needs more than {memory_bytes // 2**20} MiB")
    except Exception as exc:  # never raised past the worker: logged, reported plainly
        traceback.print_exception(exc, file=sys.stderr)
        reply = Refused("the hand could not be built (an unexpected error; it was logged)")
    try:
        conn.send(reply)
    finally:
        conn.close()
