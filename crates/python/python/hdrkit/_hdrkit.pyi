"""The native module: see hdrkit's functions for what each does."""

from typing import Any, Optional, Sequence, Tuple

import numpy as np

class HdrkitError(Exception): ...

def read(path: str, channel_order: str = ...) -> np.ndarray: ...
def write(path: str, image: np.ndarray, channel_order: str = ..., bits: Optional[int] = ...) -> None: ...
def calibrate(
    images: Sequence[np.ndarray], times: Sequence[float], method: str, bits: Optional[int],
    channel_order: str, options: dict[str, Any],
) -> Tuple[np.ndarray, str, str]: ...
def merge(
    images: Sequence[np.ndarray], times: Sequence[float], response: Optional[np.ndarray],
    method: str, bits: Optional[int], channel_order: str, options: dict[str, Any],
) -> Tuple[np.ndarray, Optional[np.ndarray], str]: ...
def tonemap(
    radiance: np.ndarray, operator: str, depth: int, channel_order: str, options: dict[str, Any],
) -> Tuple[np.ndarray, str]: ...
