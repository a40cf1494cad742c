"""Evaluation: leave-one-out exposure prediction of a stack (no reference needed) and the
comparison protocol of a test image against a reference, PU21 and ColorVideoVDP included
(re-exported by :mod:`hdrkit`).

>>> hdrkit.check_stack(images, times).mean_psnr_db
>>> hdrkit.pu21(reference_radiance, test_radiance, fit_scale=True).psnr
>>> hdrkit.cvvdp(reference_radiance, tonemapped_picture)
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from typing import Any, Optional, Sequence

import numpy as np

from . import _hdrkit

__all__ = ["CheckStack", "check_stack", "compare", "Pu21", "pu21", "cvvdp"]


@dataclass(frozen=True)
class CheckStack:
    """What ``hdrkit check-stack --json`` reports: the merge and calibration under test
    (``"given"`` with a response), one dict per held-out frame (frame, name — ``images[i]`` —,
    time, psnr_db, mean_abs_code_error, values: the well-exposed values compared) and the means
    over frames."""

    merge: str
    calibration: str
    frames: list = field(default_factory=list)
    mean_psnr_db: float = math.nan
    mean_abs_code_error: float = math.nan


def check_stack(
    images: Sequence[np.ndarray],
    times: Sequence[float],
    response: Optional[np.ndarray] = None,
    *,
    bits: Optional[int] = None,
    channel_order: str = "rgb",
    **options: Any,
) -> CheckStack:
    """Predicts each exposure from the others, as ``hdrkit check-stack``: the other frames are
    calibrated (unless ``response`` is given) and merged, the radiance re-exposed to the held-out
    time and compared with the real frame over its well-exposed values (PSNR with the largest
    code as peak, +inf for a perfect prediction; mean absolute code error).

    Options: merge (noise-optimal, debevec or robertson; the library's default noise-optimal),
    weight (the merge's, and the calibration's), well_exposed ((low, high) normalised codes
    counted; the library's default), and without ``response`` calibration (auto, debevec,
    robertson, mitsunaga; default auto) with the calibration options of :func:`hdrkit.calibrate`.
    """
    response = getattr(response, "response", response)
    report, merge, calibration = _hdrkit.check_stack(
        list(images), [float(t) for t in times], response, bits, channel_order, dict(options)
    )
    r = json.loads(report)
    # JSON has no infinity: a perfect prediction's PSNR comes back as null.
    inf = lambda v: math.inf if v is None else v  # noqa: E731
    frames = [dict(f, psnr_db=inf(f["psnr_db"])) for f in r["frames"]]
    return CheckStack(
        merge=merge,
        calibration=calibration,
        frames=frames,
        mean_psnr_db=inf(r["mean_psnr_db"]),
        mean_abs_code_error=r["mean_abs_code_error"],
    )


def compare(
    reference: np.ndarray,
    test: np.ndarray,
    metrics: Optional[Sequence[str]] = None,
    *,
    channel_order: str = "rgb",
    **options: Any,
) -> dict:
    """The comparison protocol of ``hdrkit compare``: the library's report as a dict (width,
    height, channels, absolute_scale, fitted_scale, metrics; an infinite PSNR is None, as in the
    CLI's JSON).

    ``reference``, ``test``: float32 radiance or uint8/uint16 pictures (display-encoded codes,
    seen through the GOG display model where light is compared). ``metrics``: names as
    ``--metric`` (psnr, ssim, ms-ssim, pu-psnr, pu-ssim, pu-ms-ssim, log, rel, dr, cvvdp, all);
    None: by the kind of the inputs. Options (the CLI's, by the same names): peak,
    peak_luminance, absolute, seed_display, display_peak, vdp_display, range_percentiles
    ((low, high)), fit_scale.
    """
    report = _hdrkit.compare(reference, test, list(metrics or []), channel_order, dict(options))
    return json.loads(report)


@dataclass(frozen=True)
class Pu21:
    """PU21 metrics on absolute luminance (Mantiuk & Azimi 2021): ``psnr`` in dB (peak 256; +inf
    for identical luminance), ``ssim``, ``ms_ssim`` (None unless asked for),
    ``absolute_scale`` the factor radiance was multiplied by to reach cd/m² (None with
    ``absolute`` or ``seed_display``), ``fitted_scale`` the exposure factor of ``fit_scale``."""

    psnr: float
    ssim: float
    ms_ssim: Optional[float] = None
    absolute_scale: Optional[float] = None
    fitted_scale: Optional[float] = None


def pu21(
    reference: np.ndarray,
    test: np.ndarray,
    *,
    ms_ssim: bool = False,
    channel_order: str = "rgb",
    **options: Any,
) -> Pu21:
    """PU21-PSNR and PU21-SSIM (and PU21-MS-SSIM with ``ms_ssim=True``) as ``hdrkit compare
    --metric pu-psnr,pu-ssim`` computes them: relative radiance is scaled so that the
    reference's maximum is ``peak_luminance`` cd/m² (the test by the same factor), or taken as
    cd/m² with ``absolute=True``; pictures are shown on the GOG display (``display_peak``).
    Options: peak_luminance, absolute, seed_display, display_peak, fit_scale.
    """
    names = ["pu-psnr", "pu-ssim"] + (["pu-ms-ssim"] if ms_ssim else [])
    r = compare(reference, test, names, channel_order=channel_order, **options)
    m = r["metrics"]
    psnr = m["pu21_psnr"]["value"]
    return Pu21(
        psnr=math.inf if psnr is None else psnr,
        ssim=m["pu21_ssim"]["value"],
        ms_ssim=m["pu21_ms_ssim"]["value"] if ms_ssim else None,
        absolute_scale=r.get("absolute_scale"),
        fitted_scale=r.get("fitted_scale"),
    )


def cvvdp(
    reference: np.ndarray,
    test: np.ndarray,
    *,
    channel_order: str = "rgb",
    **options: Any,
) -> float:
    """ColorVideoVDP (Mantiuk et al. 2024) of one image pair in JOD (10: no visible
    difference), as ``hdrkit compare --metric cvvdp``. Options: vdp_display (a display model
    of cvvdp's display_models.json, e.g. standard_4k, standard_hdr_linear, or "seed"),
    peak_luminance, absolute, seed_display, display_peak, fit_scale.
    """
    r = compare(reference, test, ["cvvdp"], channel_order=channel_order, **options)
    return r["metrics"]["cvvdp"]["jod"]
