"""Stereo HDR video from two ordinary LDR cameras (seed 002), as ``hdrkit stereo``.

- :func:`spatial`: one camera keeps a long exposure, the other a short one; every stereo pair
  gives an HDR left and right view, aligned by exposure-aware disparity estimation (§3.4).
- :func:`temporal`: a camera cycles through N exposures; every frame gives an HDR frame from it
  and its neighbours in the cycle, aligned by exposure-aware motion estimation (§3.5). A rig's
  cameras are processed independently: run it once per camera.

Frames are H×W×C uint8/uint16 code arrays (RGB, or ``channel_order="bgr"``), given as a list or
any iterator; :func:`spatial_stream` and :func:`temporal_stream` consume an iterator and yield HDR
frames one at a time, holding only what the library's stream holds (the temporal mode: the last
N frames). ``response`` is the inverse camera response, levels × channels float64 (e.g.
``hdrkit.calibrate(...).response``); without it the response is **linear**, as the CLI assumes
(the seed's cameras, §3.1.2). Options are the CLI's, by the same snake_case names; their defaults
are the library's.

>>> from hdrkit import stereo
>>> views = stereo.spatial(left_frames, right_frames, 1/37, 1/150, response=r)
>>> hdr = stereo.temporal(frames, [1/150, 1/37], response=r)
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Any, Iterable, Iterator, Optional, Sequence, Union

import numpy as np

from . import _hdrkit

__all__ = ["SpatialFrame", "TemporalFrame", "spatial", "spatial_pair", "spatial_stream",
           "temporal", "temporal_stream", "exposure_cycle", "list_frames"]

Times = Union[float, Sequence[float]]


@dataclass(frozen=True)
class SpatialFrame:
    """Both HDR views of one stereo pair: ``left``/``right`` float32 H×W×C radiance (the
    response's units per second); ``left_disparity``/``right_disparity`` float32 H×W horizontal
    disparity |dx| in pixels (NaN where a region keeps its own data, R₁); ``left_classes``/
    ``right_classes`` uint8 H×W region classes (1 = R₁ clipped in the other view, 2 = R₂ clipped
    here, 3 = R₃ matched); ``report`` the region counts per view (regions, clipped_there,
    clipped_here, matchable, idp_iterations, unfilled)."""

    left: np.ndarray
    right: np.ndarray
    left_disparity: np.ndarray
    right_disparity: np.ndarray
    left_classes: np.ndarray
    right_classes: np.ndarray
    report: dict = field(default_factory=dict)


@dataclass(frozen=True)
class TemporalFrame:
    """One HDR frame of the temporal mode: ``index`` the input frame it is registered to,
    ``radiance`` float32 H×W×C, ``moving`` uint8 H×W (1 where a frame of the window was fetched
    with nonzero motion), ``report`` the window (window_start, window_len), one motion report
    per aligned frame and the moving pixels."""

    index: int
    radiance: np.ndarray
    moving: np.ndarray
    report: dict = field(default_factory=dict)


def _time_of(times: Times, i: int) -> float:
    """Frame ``i``'s time: one time for every frame, or a list repeated over the frames (as the
    CLI's ``--left-times 1/240,1/60``)."""
    if np.ndim(times) == 0:
        return float(times)
    return float(times[i % len(times)])


def spatial_pair(left: np.ndarray, right: np.ndarray, left_time: float, right_time: float, *,
                 response: Optional[np.ndarray] = None, bits: Optional[int] = None,
                 channel_order: str = "rgb", **options: Any) -> SpatialFrame:
    """The spatial mode on one stereo pair taken at ``left_time`` and ``right_time`` seconds
    (distinct; either may be the short one). See :func:`spatial` for the options."""
    maps, report = _hdrkit.stereo_spatial(left, right, float(left_time), float(right_time),
                                          _response(response), bits, channel_order, dict(options))
    return SpatialFrame(report=json.loads(report), **maps)


def spatial_stream(left: Iterable[np.ndarray], right: Iterable[np.ndarray], left_times: Times,
                   right_times: Times, *, response: Optional[np.ndarray] = None,
                   bits: Optional[int] = None, channel_order: str = "rgb",
                   **options: Any) -> Iterator[SpatialFrame]:
    """:func:`spatial` one stereo pair at a time, consuming ``left`` and ``right`` as it goes
    (any iterables: lists, generators, readers). The options are checked before the first pair."""
    _hdrkit.stereo_spatial_check(dict(options))
    response = _response(response)

    def run():
        lit, rit = iter(left), iter(right)
        i = 0
        while True:
            l, r = next(lit, None), next(rit, None)
            if l is None and r is None:
                return
            if l is None or r is None:
                raise ValueError(f"the {'left' if l is None else 'right'} camera ran out of frames "
                                 f"at frame {i}: a stereo video needs one frame per camera per instant")
            yield spatial_pair(l, r, _time_of(left_times, i), _time_of(right_times, i),
                               response=response, bits=bits, channel_order=channel_order, **options)
            i += 1

    return run()


def spatial(left: Union[np.ndarray, Iterable[np.ndarray]], right: Union[np.ndarray, Iterable[np.ndarray]],
            left_times: Times, right_times: Times, *, response: Optional[np.ndarray] = None,
            bits: Optional[int] = None, channel_order: str = "rgb", **options: Any):
    """The spatial mode, as ``hdrkit stereo spatial``: the two cameras' frames (lists or
    iterators of H×W×C code arrays, one per instant; or one array each for a single pair) taken
    at ``left_times`` and ``right_times`` (one time for every frame, or a list repeated over the
    frames) → a list of :class:`SpatialFrame` (one :class:`SpatialFrame` for a single pair).

    ``response``: levels × channels f⁻¹ (default linear, as the CLI). ``bits``: the code depth of
    uint16 frames (default 16). Options (the CLI's): naive (the seed's 6×6 SAD block matcher;
    excludes grid, cell, cost), cost ("sad" or "ncc"), grid (square blocks of this size), cell
    (the over-segmentation's initial cell), no_reexpose, no_classify, no_idp, no_consensus,
    exhaustive, max_disparity, vertical. Disparity maps are always returned.
    """
    if isinstance(left, np.ndarray) and left.ndim in (2, 3):
        return spatial_pair(left, right, _time_of(left_times, 0), _time_of(right_times, 0),
                            response=response, bits=bits, channel_order=channel_order, **options)
    return list(spatial_stream(left, right, left_times, right_times, response=response, bits=bits,
                               channel_order=channel_order, **options))


def _response(response):
    from . import Calibration  # the package's result type, when a calibration is passed

    return response.response if isinstance(response, Calibration) else response


def exposure_cycle(times: Sequence[float], cycle: Optional[int] = None) -> list:
    """The exposure cycle of frames taken at ``times`` (one per frame, or the cycle itself): the
    first ``cycle`` times, checked against the rest, or the smallest period of the times, as
    ``hdrkit stereo temporal`` finds it."""
    return _hdrkit.stereo_cycle([float(t) for t in times], cycle)


def temporal_stream(frames: Iterable[np.ndarray], times: Sequence[float], *,
                    cycle: Optional[int] = None, response: Optional[np.ndarray] = None,
                    bits: Optional[int] = None, channel_order: str = "rgb",
                    **options: Any) -> Iterator[TemporalFrame]:
    """:func:`temporal` as a stream: consumes ``frames`` (any iterable) one at a time and yields
    each HDR frame as soon as the N − 1 frames after it are in, the last N − 1 at the end; only
    the library's stream state (the last N frames) is held. The options are checked here, before
    the first frame."""
    times = [float(t) for t in times]
    c = exposure_cycle(times, cycle)
    native = _hdrkit.StereoTemporal(c, _response(response), bits, channel_order, dict(options))

    def run():
        for i, frame in enumerate(frames):
            native.push(frame, times[i] if i < len(times) else c[i % len(c)])
            while (h := native.pop()) is not None:
                yield _temporal_frame(h)
        for h in native.finish():
            yield _temporal_frame(h)

    return run()


def temporal(frames: Iterable[np.ndarray], times: Sequence[float], *, cycle: Optional[int] = None,
             response: Optional[np.ndarray] = None, bits: Optional[int] = None,
             channel_order: str = "rgb", **options: Any) -> list:
    """The temporal mode of one camera, as ``hdrkit stereo temporal`` runs each camera: frames
    (a list or iterator of H×W×C code arrays) cycling through N ≥ 2 exposure times → one
    :class:`TemporalFrame` per input frame, in order.

    ``times``: one time per frame, or the cycle itself (repeated over the frames); ``cycle``: N,
    when the times do not show it (default: their smallest period). ``response``: levels ×
    channels f⁻¹ (default linear, as the CLI). Options (the CLI's): no_motion (merge every frame
    where it is, the seed's Fig. 3.20(a) baseline; excludes block and search), block (motion
    block size, pixels), search (motion search radius, pixels).
    """
    return list(temporal_stream(frames, times, cycle=cycle, response=response, bits=bits,
                                channel_order=channel_order, **options))


def _temporal_frame(h) -> TemporalFrame:
    index, radiance, moving, report = h
    return TemporalFrame(index=index, radiance=radiance, moving=moving, report=json.loads(report))


def list_frames(spec: str, radiance: bool = False) -> list:
    """A camera's frames in frame order, as ``hdrkit stereo`` lists them: a folder (numbered
    image files, checked for gaps and duplicates; radiance files .exr/.hdr/.pfm/.tif with
    ``radiance=True``) or a pattern (``left_%04d.png``, ``frames/*.tif``)."""
    return _hdrkit.list_frames(str(spec), radiance)
