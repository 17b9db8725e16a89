"""cvxpy, imported on its first use: the direct solver paths never touch it, and importing
it costs a process about 0.3 s of its start (``grasp-society plan``, every plan worker)."""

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
