"""cvxpy and osqp, imported on their first use: the direct solver paths never touch cvxpy,
and osqp only when a QP is solved by OSQP (asked for, or as a fallback). Importing cvxpy
costs a process about 0.3 s of its start (``grasp-society plan``, every plan worker), osqp
(jinja2 with it) about 50 ms. The server imports osqp at start-up and its fork server
preloads it, so that no first import falls inside a request."""

from __future__ import annotations

import importlib
from types import ModuleType
from typing import Any


class LazyModule(ModuleType):
    """A module that imports the real one (kept in ``sys.modules``) when an attribute is
    first read."""

    def __getattr__(self, attr: str) -> Any:
        return getattr(importlib.import_module(self.__name__), attr)


cvxpy = LazyModule("cvxpy")
osqp = LazyModule("osqp")
