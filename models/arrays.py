"""The array types the models compute with: float64 arrays of SI values, masks and counts."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
"""A float64 array of SI values (shape in the docstring of whoever takes or returns it)."""
BoolArray = NDArray[np.bool_]
"""A boolean mask."""
IntArray = NDArray[np.int_]
"""An array of integer counts or indices."""
