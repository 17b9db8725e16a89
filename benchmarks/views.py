"""How long seeing a plan takes: the 2-D figure (``service.figures.render``, PNG) and the 3-D
scene (``service.scene.scene_glb``, binary glTF) of examples' plans: CPU time of a first
(cold) call and the median of repeated calls in one process, with the scene's size.

    python benchmarks/views.py [--only fig7_four_fingers allegro_sphere] [--repeat 5]
"""

from __future__ import annotations

import argparse
import statistics
import time
from functools import partial

from schemas.plan import PlanRequest
from service.examples import examples_dir
from service.figures import render
from service.planning import run_plan
from service.scene import scene_glb
from service.settings import get_settings

DEFAULT = ("fig4_two_sites", "fig7_four_fingers", "allegro_sphere")


def timed(fn, repeat: int) -> tuple[float, float, object]:
    """(first call [s], median of ``repeat`` more [s], the last result), in this process's
    CPU time (a busy machine stretches wall time, not this)."""
    t = time.process_time()
    out = fn()
    first = time.process_time() - t
    times = []
    for _ in range(repeat):
        t = time.process_time()
        out = fn()
        times.append(time.process_time() - t)
    return first, statistics.median(times), out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="+", default=list(DEFAULT))
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    s = get_settings()
    from robot_models.workspace import BuildParameters

    params = BuildParameters(resolution=s.workspace_resolution, samples=s.workspace_samples)
    head = ("example", "figure first", "median", "scene first", "median")
    print(f"{head[0]:22} {head[1]:>12} {head[2]:>8} {head[3]:>12} {head[4]:>8}  size")
    for name in args.only:
        text = (examples_dir() / f"{name}.json").read_text(encoding="utf-8")
        req = PlanRequest.model_validate_json(text)
        plan = run_plan(req, s.cache_dir, params)
        f1, fm, _ = timed(partial(render, req, plan, name), args.repeat)
        s1, sm, glb = timed(partial(scene_glb, req, plan), args.repeat)
        size = len(glb)  # type: ignore[arg-type]
        print(
            f"{name:22} {f1 * 1e3:10.0f} ms {fm * 1e3:5.0f} ms {s1 * 1e3:10.0f} ms "
            f"{sm * 1e3:5.0f} ms  {size / 1e3:.0f} kB"
        )


if __name__ == "__main__":
    main()
