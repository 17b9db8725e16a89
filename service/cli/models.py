"""``grasp-society models``: the bundled and installed hands and arms."""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Sequence
from typing import Any

from service.cli.common import UsageError, build_parameters


def add(sub: Any) -> None:
    p = sub.add_parser(
        "models",
        help="list the bundled and installed hands and arms",
        description="List the hands and arms. Example: grasp-society models --json; "
        "grasp-society models --workspace utah_mit (build its workspace models now).",
    )
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.add_argument(
        "--workspace",
        nargs="+",
        metavar="HAND",
        help="also build (or load from the cache) the hands' workspace models",
    )
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from robot_models.registry import arm_entries, hand_entries, hand_spec, load_arm, load_hand

    rows: list[dict[str, object]] = []
    lines: list[str] = []
    for name, entry in sorted(hand_entries().items()):
        spec = hand_spec(name)
        row: dict[str, object] = {
            "kind": "hand",
            "name": name,
            "source": entry.source,
            "available": entry.available,
            "fingers": list(spec.finger_names),
            "description": spec.description,
        }
        if entry.available:
            row["dof"] = {f.name: f.dof for f in load_hand(name).fingers.values()}
        rows.append(row)
        lines.append(
            _line("hand", name, entry.source, ", ".join(spec.finger_names), entry.available)
        )
    for name, arm in sorted(arm_entries().items()):
        row = {
            "kind": "arm",
            "name": name,
            "source": arm.source,
            "available": arm.available,
            "description": arm.spec.description,
        }
        dof = load_arm(name).dof if arm.available else None
        if dof is not None:
            row["dof"] = dof
        rows.append(row)
        lines.append(_line("arm", name, arm.source, f"{dof or '?'} dof", arm.available))
    print(json.dumps(rows, indent=2) if args.json else "\n".join(lines))
    if args.workspace:
        _workspace(args.workspace)
    return 0


def _line(kind: str, name: str, source: str, detail: str, available: bool) -> str:
    missing = "" if available else "  (not installed: needs example-robot-data)"
    return f"{kind:5} {name:10} {source:19} {detail}{missing}"


def _workspace(names: Sequence[str]) -> None:
    from robot_models.registry import hand_entries, load_hand
    from robot_models.workspace import load_or_build
    from service.settings import get_settings

    cache = get_settings().cache_dir
    params = build_parameters()
    unknown = [n for n in names if n not in hand_entries()]
    if unknown:
        raise UsageError(f"unknown hand {unknown[0]!r}; hands: {', '.join(sorted(hand_entries()))}")
    for name in names:
        hand = load_hand(name)
        for finger in hand.finger_names:
            t0 = time.perf_counter()

            def show(frac: float, msg: str, name: str = name, finger: str = finger) -> None:
                if sys.stderr.isatty():
                    print(
                        f"\r  {name}/{finger}: {100 * frac:3.0f}% {msg:<40}",
                        end="",
                        file=sys.stderr,
                    )
                    sys.stderr.flush()

            model = load_or_build(hand, finger, cache, params, progress=show)
            if sys.stderr.isatty():
                print("", file=sys.stderr)
            print(
                f"workspace {name}/{finger}: {len(model.bins)} bins, built in "
                f"{model.build_time_s:.2f} s, loaded in {time.perf_counter() - t0:.2f} s "
                f"(cache {cache})"
            )
