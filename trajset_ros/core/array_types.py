"""Numpy array aliases, in the style of ``av2.utils.typing``."""

from typing import Any, TypeAlias

import numpy as np
import numpy.typing as npt

NDArrayFloat: TypeAlias = npt.NDArray[np.floating[Any]]
NDArrayFloat32: TypeAlias = npt.NDArray[np.float32]
NDArrayFloat64: TypeAlias = npt.NDArray[np.float64]
NDArrayInt: TypeAlias = npt.NDArray[np.int64]
NDArrayBool: TypeAlias = npt.NDArray[np.bool_]
NDArrayUInt8: TypeAlias = npt.NDArray[np.uint8]
