"""Alignment and deghosting of hand-held, moving brackets (re-exported by :mod:`hdrkit`).

>>> a = hdrkit.align(images, times)                  # MTB, as hdrkit merge --align mtb
>>> g = hdrkit.deghost(a.images, times, response)    # ghost masks, as hdrkit merge --deghost
>>> hdr = hdrkit.merge(a.images, times, response, masks=g.masks)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Optional, Sequence

import numpy as np

from . import _hdrkit

__all__ = ["Aligned", "align", "Ghosts", "deghost"]


@dataclass(frozen=True)
class Aligned:
    """A stack aligned by median threshold bitmaps.

    ``images``: the shifted frames (cropped to the region every frame covers, unless
    ``crop=False``: then the full size, pixels shifted in are code 0); ``shifts``: the (dx, dy)
    applied to each frame, ``aligned(x, y) = frame(x − dx, y − dy)``; ``reference``: the index of
    the frame the others were aligned to; ``origin``: the (x, y) of the output's top-left corner
    in the reference frame's pixels ((0, 0) without cropping).
    """

    images: list
    shifts: list
    reference: int
    origin: tuple


def align(
    images: Sequence[np.ndarray],
    times: Optional[Sequence[float]] = None,
    *,
    bits: Optional[int] = None,
    channel_order: str = "rgb",
    **options: Any,
) -> Aligned:
    """Aligns the frames of a hand-held bracket: Ward's median threshold bitmaps, translation
    only (``hdrkit merge --align mtb``; :func:`hdrkit.merge` of the result is that command's
    radiance).

    ``images``: H×W×C uint8/uint16 arrays; ``times``: their exposure times (the default
    reference and the chaining follow exposure order); None takes the frames as given in
    increasing exposure. Options (the library's ``MtbParams``; defaults as there): max_bits
    (shifts up to 2^max_bits − 1 px; the CLI's --align-bits), exclude_range, reference (frame
    index), crop (False: the CLI's --no-crop), pyramid ("average" or "decimate", OpenCV's),
    chain (align each frame to its neighbour in exposure), threshold ("adaptive" or "median",
    Ward's and OpenCV's).
    """
    images = list(images)
    if times is None:
        times = [float(i + 1) for i in range(len(images))]
    out, shifts, reference, origin = _hdrkit.align(
        images, [float(t) for t in times], bits, channel_order, dict(options)
    )
    return Aligned(images=out, shifts=[tuple(s) for s in shifts], reference=reference, origin=tuple(origin))


@dataclass(frozen=True)
class Ghosts:
    """Per-frame ghost masks: ``masks`` one H×W uint8 array per frame (1 = use this frame's
    sample there, 0 = leave it out), ``reference`` the frame whose view wins where the scene
    changed (its mask is all ones), ``rejected_pixels`` the zeros of each mask,
    ``inconsistent_pixels`` the pixels each frame disagreed at before the cleaning into regions,
    ``noise_scale`` per channel the widening of the noise model the stack asked for."""

    masks: list
    reference: int
    rejected_pixels: list
    inconsistent_pixels: list
    noise_scale: list


def deghost(
    images: Sequence[np.ndarray],
    times: Sequence[float],
    response: np.ndarray,
    *,
    bits: Optional[int] = None,
    channel_order: str = "rgb",
    **options: Any,
) -> Ghosts:
    """Ghost masks that leave moving objects out of a merge (``merge(..., masks=g.masks)``;
    with the default options these are what ``merge(..., deghost=True)`` and ``hdrkit merge
    --deghost`` use).

    ``response``: levels × channels f⁻¹ (or a :class:`hdrkit.Calibration`). Options (the
    library's ``DeghostParams``; defaults as there): reference (frame index), valid_low,
    valid_high (the valid code range as fractions of the top code), code_noise, relative_noise,
    k, min_neighbours, min_region, dilate, neighbourhood, fit_noise, face_value.
    """
    response = getattr(response, "response", response)
    masks, reference, rejected, inconsistent, scale = _hdrkit.deghost(
        list(images), [float(t) for t in times], response, bits, channel_order, dict(options)
    )
    return Ghosts(
        masks=masks,
        reference=reference,
        rejected_pixels=rejected,
        inconsistent_pixels=inconsistent,
        noise_scale=scale,
    )
