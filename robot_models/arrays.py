"""The array types of the domain code: one home, imported everywhere."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]  # a float64 array; shapes are stated where it is used
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]

__all__ = ["Array", "BoolArray", "IntArray"]
