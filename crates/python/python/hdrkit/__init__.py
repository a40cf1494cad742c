"""hdrkit for Python: calibrated high-dynamic-range imaging on numpy arrays.

Every function calls hdrkit's Rust library once, with the GIL released; arrays are H×W×C in RGB
order (``channel_order="bgr"`` for OpenCV's order), uint8/uint16 codes or float32 radiance.
Options are keyword arguments whose defaults are the library's (the papers'); an option the chosen
method does not use is an error, never ignored. Errors hdrkit reports are :class:`HdrkitError`
with the library's message; a wrong dtype or type is a ``TypeError``, a wrong shape or layout a
``ValueError``.

>>> import hdrkit
>>> cal = hdrkit.calibrate(images, times, method="debevec")
>>> hdr = hdrkit.merge(images, times, response=cal.response)
>>> png = hdrkit.tonemap(hdr.radiance, operator="reinhard").picture
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Any, Optional, Sequence

import numpy as np

from . import _hdrkit
from ._hdrkit import HdrkitError

__all__ = [
    "HdrkitError",
    "Calibration",
    "Merged",
    "Tonemapped",
    "read",
    "write",
    "calibrate",
    "merge",
    "tonemap",
    "fuse_mertens",
    "clahe",
    "psnr",
    "ssim",
    "ms_ssim",
    "Stokes",
    "polar_stokes",
    "read_exposure_list",
    "DynamicRange",
    "dynamic_range",
    "read_response",
    "write_response",
    "Simulated",
    "simulate",
    "polar",
    "photometric",
]


@dataclass(frozen=True)
class Calibration:
    """A recovered inverse camera response.

    ``response`` is levels × channels float64, f⁻¹ of every code (the CSV's columns);
    ``method`` the method that ran (``auto`` names its choice); ``report`` the library's report
    (samples, residuals, iterations... by method), ``repairs`` what was made monotonic.
    """

    response: np.ndarray
    method: str
    report: dict = field(default_factory=dict)
    repairs: list = field(default_factory=list)
    auto: Optional[dict] = None


@dataclass(frozen=True)
class Merged:
    """A merged radiance map: ``radiance`` H×W×C float32 (relative units per second),
    ``uncertainty`` the relative standard error σ/x of every value (noise-optimal merge; None
    for the others), ``report`` the clipping counts."""

    radiance: np.ndarray
    uncertainty: Optional[np.ndarray]
    report: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Tonemapped:
    """A tone-mapped picture: ``picture`` H×W×C uint8 (or uint16 at depth 16), encoded for
    display; ``report`` what the operator measured (key, white point, ...)."""

    picture: np.ndarray
    operator: str
    report: dict = field(default_factory=dict)


def read(path: str, channel_order: str = "rgb") -> np.ndarray:
    """Reads an image file: codes (uint8/uint16 H×W×C) from PNG, JPEG or integer TIFF; radiance
    (float32 H×W×C) from .hdr, .exr, .pfm or float TIFF."""
    return _hdrkit.read(str(path), channel_order)


def write(path: str, image: np.ndarray, channel_order: str = "rgb", bits: Optional[int] = None) -> None:
    """Writes an array atomically: float32 as radiance (.hdr, .exr, .pfm, .tif), uint8/uint16 as
    codes (.png, .tif); ``bits`` declares the depth of uint16 codes (default 16)."""
    _hdrkit.write(str(path), image, channel_order, bits)


def calibrate(
    images: Sequence[np.ndarray],
    times: Sequence[float],
    method: str = "debevec",
    *,
    bits: Optional[int] = None,
    channel_order: str = "rgb",
    **options: Any,
) -> Calibration:
    """Recovers the inverse response f⁻¹ from an exposure stack.

    ``images``: H×W×C uint8/uint16 arrays of one scene; ``times``: their exposure times in
    seconds; ``method``: debevec, robertson, mitsunaga or auto (each candidate scored by
    leave-one-out exposure prediction). ``bits`` declares the code depth of uint16 images
    (default 16). Options (the CLI's, by the same names; ``lambda_`` for λ): samples, lambda_,
    sampling, patch_radius, percentile_step, quantiles, exclude_fill, seed, weight, max_order,
    order, refine_ratios, max_iter, opencv_robertson.
    """
    response, chosen, report = _hdrkit.calibrate(
        list(images), [float(t) for t in times], method, bits, channel_order, dict(options)
    )
    r = json.loads(report)
    return Calibration(
        response=response,
        method=chosen,
        report=r.get("method_report") or {},
        repairs=r.get("repairs", []),
        auto=r.get("auto"),
    )


def merge(
    images: Sequence[np.ndarray],
    times: Sequence[float],
    response: Optional[np.ndarray] = None,
    method: str = "noise-optimal",
    *,
    bits: Optional[int] = None,
    channel_order: str = "rgb",
    **options: Any,
) -> Merged:
    """Merges an exposure stack into radiance.

    ``response``: levels × channels f⁻¹ (e.g. ``calibrate(...).response``); None calibrates the
    stack with the library's default method first. ``method``: noise-optimal (the default:
    weights from the noise model fitted to the stack, with the uncertainty map), debevec or
    robertson. Options: weight (hat, triangle, robertson, gaussian[:σ]; debevec and robertson
    only), shared_weight (debevec only), deghost (True: leave moving objects out with the
    library's default ghost masks, as ``hdrkit merge --deghost``) or masks (one H×W uint8 mask
    per frame, 0 = leave that sample out, e.g. :func:`deghost`'s).
    """
    if isinstance(response, Calibration):
        response = response.response
    radiance, uncertainty, report = _hdrkit.merge(
        list(images), [float(t) for t in times], response, method, bits, channel_order, dict(options)
    )
    return Merged(radiance=radiance, uncertainty=uncertainty, report=json.loads(report))


def tonemap(
    radiance: np.ndarray,
    operator: str = "reinhard",
    *,
    depth: int = 8,
    channel_order: str = "rgb",
    **options: Any,
) -> Tonemapped:
    """Tone maps a float32 radiance map to a display picture.

    ``operator``: reinhard, reinhard-local, devlin, drago, mantiuk, retina, clahe, exposure or
    gamma; ``depth``: 8 or 16 bits. Options (the CLI's, by the same names): key, auto_key, white,
    auto_white, phi, epsilon, intensity, light_adapt, color_adapt, contrast, equalize, bias,
    saturation, clip_low, clip_high, clip_limit, tiles, ev, auto_exposure, opencv, gamma.
    """
    picture, report = _hdrkit.tonemap(radiance, operator, depth, channel_order, dict(options))
    r = json.loads(report)
    return Tonemapped(picture=picture, operator=operator, report=r if isinstance(r, dict) else {})


def fuse_mertens(
    images: Sequence[np.ndarray],
    *,
    opencv: bool = False,
    bits: Optional[int] = None,
    channel_order: str = "rgb",
    **options: Any,
) -> np.ndarray:
    """Mertens exposure fusion (no exposure times, no radiance): float32 H×W×C display values,
    nominally 0..1 but not clipped (the pyramid blend over- and undershoots, as OpenCV's).

    Options: contrast, saturation, exposure (the exponents ω, default 1 each, the paper's),
    sigma (the well-exposedness width, 0.2), levels (pyramid depth; default as OpenCV).
    ``opencv=True`` starts from OpenCV's settings (exposure 0 and its grey weights), so
    ``fuse_mertens(bgr_images, opencv=True, channel_order="bgr")`` is
    ``cv2.createMergeMertens().process(bgr_images)``.
    """
    return _hdrkit.fuse_mertens(list(images), opencv, bits, channel_order, dict(options))


def clahe(image: np.ndarray, clip_limit: Optional[float] = None, tiles: Optional[tuple] = None) -> np.ndarray:
    """Contrast-limited adaptive histogram equalisation of a one-channel uint8/uint16 image (H×W
    or H×W×1), as ``cv2.createCLAHE(clip_limit, tiles)``: clip limit 40 and 8×8 tiles by
    default; the result has the input's shape as H×W×1."""
    return _hdrkit.clahe(image, clip_limit, tiles)


def psnr(reference: np.ndarray, test: np.ndarray, peak: Optional[float] = None) -> float:
    """PSNR in dB of two images of the same shape (uint8, uint16 or float32). ``peak`` defaults
    to the reference dtype's largest value (255, 65535; 1 for float32), as
    ``skimage.metrics.peak_signal_noise_ratio(data_range=peak)``."""
    return _hdrkit.metric("psnr", reference, test, peak)


def ssim(reference: np.ndarray, test: np.ndarray, peak: Optional[float] = None) -> float:
    """Mean SSIM (Gaussian window, σ 1.5, K 0.01/0.03, population covariances), as
    ``skimage.metrics.structural_similarity(gaussian_weights=True, sigma=1.5,
    use_sample_covariance=False, data_range=peak, channel_axis=2)``; ``peak`` as for :func:`psnr`."""
    return _hdrkit.metric("ssim", reference, test, peak)


def ms_ssim(reference: np.ndarray, test: np.ndarray, peak: Optional[float] = None) -> float:
    """MS-SSIM over five scales with Wang et al.'s weights (as ``pytorch_msssim.ms_ssim``);
    ``peak`` as for :func:`psnr`."""
    return _hdrkit.metric("ms_ssim", reference, test, peak)


@dataclass(frozen=True)
class Stokes:
    """Stokes maps of a polarization mosaic at super-pixel resolution (H/2 × W/2 float32): S0,
    S1, S2 in code units, the degree (0..1) and angle of polarization (radians, [0, π)), and
    per-pixel ``flags`` (1 dark: DoP undefined; 2 clipped; 4 DoP clamped from above 1)."""

    s0: np.ndarray
    s1: np.ndarray
    s2: np.ndarray
    dop: np.ndarray
    aop: np.ndarray
    flags: np.ndarray
    report: dict = field(default_factory=dict)
    dynamic_range: dict = field(default_factory=dict)


def polar_stokes(mosaic: np.ndarray, layout: Optional[str] = None, *, bits: Optional[int] = None) -> Stokes:
    """Stokes maps, DoP and AoP of a one-channel micro-polarizer mosaic (uint8/uint16 H×W, even
    sizes), one value per 2×2 cell. ``layout``: the cell's angles as the CLI's ``--layout``
    (default: the IMX250MZR's, (0,0) = 90°, polanalyser's convention)."""
    return polar.stokes(mosaic, layout, bits=bits)


def read_exposure_list(path: str) -> list:
    """An exposure list (``FILE SECONDS`` per line, fractions such as 1/30 allowed, ``#``
    comments, files relative to the list) as (path, seconds) pairs, as the CLI's --exposures."""
    return [(str(p), t) for p, t in _hdrkit.read_exposure_list(str(path))]


@dataclass(frozen=True)
class DynamicRange:
    """The dynamic range of a map's Rec. 709 luminance between two percentiles: the luminances
    there, their ratio, in stops (log2), decibels (20·log10) and orders (log10), and the pixels
    that counted."""

    low: float
    high: float
    ratio: float
    stops: float
    decibels: float
    orders: float
    pixels: int


def dynamic_range(radiance: np.ndarray, low: float = 1.0, high: float = 99.0,
                  clip_level: Optional[float] = None) -> DynamicRange:
    """Dynamic range of a float32 radiance map between the ``low`` and ``high`` luminance
    percentiles (1 and 99 by default, as HDR Toolbox's robust ``imDynamicRange``), over
    positive, finite pixels with no channel at or above ``clip_level``."""
    return DynamicRange(**_hdrkit.dynamic_range(radiance, low, high, clip_level))


def read_response(path: str, channel_order: str = "rgb") -> np.ndarray:
    """Reads a response CSV (the CLI's ``code,r,g,b`` or ``code,y``) as levels × channels f⁻¹."""
    return _hdrkit.read_response(str(path), channel_order)


def write_response(path: str, response: np.ndarray, channel_order: str = "rgb") -> None:
    """Writes levels × channels f⁻¹ as the CLI's response CSV, atomically."""
    if isinstance(response, Calibration):
        response = response.response
    _hdrkit.write_response(str(path), response, channel_order)


@dataclass(frozen=True)
class Simulated:
    """A virtual camera's exposure stack with its ground truth: ``images`` (H×W×C codes),
    ``times`` (seconds), the true ``radiance`` (float32) and the camera's true inverse
    ``response`` (levels × channels, in the radiance's units per second)."""

    images: list
    times: list
    radiance: np.ndarray
    response: np.ndarray


def simulate(radiance: Optional[np.ndarray] = None, **options: Any) -> Simulated:
    """The virtual camera, as ``hdrkit simulate``: a built-in scene (or ``radiance``, a float32
    map) through a response curve, shot and read noise and quantisation, at exposure times that
    cover it (or ``times``). Options (the CLI's names and defaults): scene, width, height,
    channels, frames, times, curve, bits, full_well, read_noise, shot_noise, seed."""
    images, times, truth, response = _hdrkit.simulate(radiance, dict(options))
    return Simulated(images=images, times=times, radiance=truth, response=response)


from . import stereo  # noqa: E402  (stereo HDR video: hdrkit.stereo.spatial, .temporal)
from . import polar  # noqa: E402  (hdrkit.polar: uses the dataclasses above)
from . import photometric  # noqa: E402
# Alignment and deghosting; stack checks and the comparison metrics (PU21, ColorVideoVDP).
from ._align import *  # noqa: E402,F401,F403
from ._evaluate import *  # noqa: E402,F401,F403

__all__ += _align.__all__ + _evaluate.__all__  # noqa: F405
