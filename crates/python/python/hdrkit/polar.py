"""Polarization cameras (``hdrkit polar``): angle planes, Stokes maps, DoP/AoP and their pictures,
single-shot HDR (the polarization seed's Algorithm 1) and the expected dynamic-range gain
(Table I, Eq. 9).

A *shot* is one micro-polarizer mosaic (uint8/uint16 H×W, even sizes, cell angles ``layout``), or
a list of four per-angle images in the order 0°, 45°, 90°, 135° (the CLI's four-file form).
Colour sensors (a Bayer pattern inside each angle plane) take ``colour="rggb"`` (or bggr, grbg,
gbrg, or OpenCV's names cv:BG, cv:GB, cv:RG, cv:GR). One-channel maps are H×W arrays, colour
maps H×W×3 (RGB, or ``channel_order="bgr"``).

>>> from hdrkit import polar
>>> s = polar.stokes(mosaic)                    # s0, s1, s2, dop, aop, flags
>>> png = polar.dop_picture(s.dop, s.flags)     # as hdrkit polar stokes --dop dop.png
>>> h = polar.hdr(mosaic, t0=0.01)              # radiance from one shot
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Any, Optional, Sequence, Union

import numpy as np

from . import Stokes, _hdrkit

__all__ = [
    "Stokes",
    "stokes",
    "dop",
    "aop",
    "split",
    "dop_picture",
    "aop_picture",
    "PolarHdr",
    "hdr",
    "DrTable",
    "dr_table",
]

Shot = Union[np.ndarray, Sequence[np.ndarray]]


def _shot(shot: Shot) -> Any:
    """An array stays a mosaic; a list or tuple of four arrays is the four angle planes."""
    return list(shot) if isinstance(shot, (list, tuple)) else shot


def stokes(
    shot: Shot,
    layout: Optional[str] = None,
    *,
    bits: Optional[int] = None,
    channel_order: str = "rgb",
    **options: Any,
) -> Stokes:
    """Stokes maps S0, S1, S2, the degree (0..1) and angle of polarization (radians, [0, π)) and
    per-value ``flags`` (1 dark, 2 clipped, 4 DoP clamped), as ``hdrkit polar stokes``.

    ``layout``: the mosaic cell's angles as the CLI's ``--layout`` (default the IMX250MZR's,
    (0,0) = 90°); ``bits``: the code depth of uint16 input. Options (the CLI's names):
    demosaic (superpixel, the default: half resolution; or bilinear), colour (the Bayer pattern
    of a colour sensor), response (levels × channels f⁻¹: Stokes of linear irradiance),
    luminance (colour input: one set of maps of the Rec. 709 luminance). ``report`` holds the
    library's counts and means, ``dynamic_range`` the Eq. 9 range of the (green channel's) maps.
    """
    maps, report, rng = _hdrkit.polar_stokes(_shot(shot), layout, bits, False, channel_order, dict(options))
    return Stokes(report=json.loads(report), dynamic_range=json.loads(rng), **maps)


def dop(shot: Shot, layout: Optional[str] = None, *, bits: Optional[int] = None, **options: Any) -> np.ndarray:
    """The degree of polarization map of :func:`stokes` (what ``--dop x.pfm`` writes)."""
    return stokes(shot, layout, bits=bits, **options).dop


def aop(
    shot: Shot,
    layout: Optional[str] = None,
    *,
    bits: Optional[int] = None,
    degrees: bool = False,
    channel_order: str = "rgb",
    **options: Any,
) -> np.ndarray:
    """The angle of polarization map of :func:`stokes`: radians in [0, π), or with
    ``degrees=True`` degrees in [0, 180) (what ``--aop x.pfm`` writes)."""
    maps, _, _ = _hdrkit.polar_stokes(_shot(shot), layout, bits, degrees, channel_order, dict(options))
    return maps["aop"]


def split(shot: Shot, layout: Optional[str] = None, *, bits: Optional[int] = None, **options: Any) -> list:
    """The four angle planes (0°, 45°, 90°, 135°) as codes of the shot's depth, as ``hdrkit polar
    split`` writes them: H×W (mono) or H×W×3 (``colour=``, demosaiced). Options: demosaic
    (superpixel, the default, or bilinear), colour."""
    return _hdrkit.polar_split(_shot(shot), layout, bits, dict(options))


def dop_picture(dop: np.ndarray, flags: np.ndarray, **options: Any) -> np.ndarray:
    """A DoP picture (H×W×3 uint8 RGB; grey from 0 to ``max_dop``), as the CLI's ``--dop x.png``.

    ``dop``: an H×W float32 map, ``flags`` its uint8 flags (e.g. :func:`stokes`' or
    :class:`PolarHdr`'s). Options: max_dop (the DoP shown at full scale), colour_map (viridis or
    turbo instead of grey), dark (RGB of dark values), clipped (RGB painted over clipped ones).
    """
    return _hdrkit.dop_picture(dop, flags, dict(options))


def aop_picture(aop: np.ndarray, dop: np.ndarray, flags: np.ndarray, **options: Any) -> np.ndarray:
    """An AoP picture (H×W×3 uint8 RGB; hue = angle, weighted by the DoP), as the CLI's
    ``--aop x.png``. ``aop`` in radians (H×W float32), ``dop`` and ``flags`` as for
    :func:`dop_picture`. Options: weight (value, the default: unpolarized goes dark;
    saturation; none), max_dop, dark, clipped."""
    return _hdrkit.aop_picture(aop, dop, flags, dict(options))


@dataclass(frozen=True)
class PolarHdr:
    """A single-shot HDR reconstruction.

    ``radiance``: H×W×C float32 irradiance per second of ``t0`` (demosaiced for a colour
    sensor); per calculation unit: ``dop``, ``aop`` (radians), ``weight`` (the summed sample
    weight), ``validity`` (0 valid, 255 clipped high, 128 clipped low), ``filled`` (channels whose
    polarization came from the neighbourhood); ``validity_picture`` (255 valid, 128 clipped
    high, 0 black: the CLI's ``--validity`` PNG); ``flags`` the pictured polarization's flags
    (non-valid units clipped); ``report`` the library's counts.
    """

    radiance: np.ndarray
    dop: np.ndarray
    aop: np.ndarray
    weight: np.ndarray
    validity: np.ndarray
    filled: np.ndarray
    validity_picture: np.ndarray
    flags: np.ndarray
    shown_dop: np.ndarray = field(repr=False)
    shown_aop: np.ndarray = field(repr=False)
    report: dict = field(default_factory=dict)

    def dop_picture(self, **options: Any) -> np.ndarray:
        """The DoP picture of the reconstruction (green channel for colour), as ``polar hdr
        --dop x.png`` (which shows it at max_dop 1)."""
        return dop_picture(self.shown_dop, self.flags, **options)

    def aop_picture(self, **options: Any) -> np.ndarray:
        """The AoP picture of the reconstruction, as ``polar hdr --aop x.png``."""
        return aop_picture(self.shown_aop, self.shown_dop, self.flags, **options)


def hdr(
    shot: Shot,
    t0: float,
    response: Optional[np.ndarray] = None,
    method: Optional[str] = None,
    *,
    layout: Optional[str] = None,
    bits: Optional[int] = None,
    channel_order: str = "rgb",
    **options: Any,
) -> PolarHdr:
    """Single-shot HDR (Algorithm 1) as ``hdrkit polar hdr``: the four polarizers as four
    pixel-specific exposures of one shot exposed ``t0`` seconds.

    ``response``: levels × channels f⁻¹ (any calibration; None: a linear camera);
    ``method``: eq16 (pair sums; the library's default), eq13 (each pixel at its Eq. 7
    exposure) or hybrid. Options (the CLI's names): colour, sigma, well_exposed (low, high),
    weighting (exposure, seed or noise), full_well and read_noise (weighting noise only),
    no_fill, fill_sigma, fill_min_confidence.
    """
    if response is not None and hasattr(response, "response"):
        response = response.response
    maps, report = _hdrkit.polar_hdr(_shot(shot), float(t0), response, method, layout, bits, channel_order,
                                     dict(options))
    return PolarHdr(report=json.loads(report), **maps)


@dataclass(frozen=True)
class DrTable:
    """The expected dynamic-range gain of Eq. 9, angle uniform (Table I): the camera's ``bits``,
    its base range ``base_db`` (20·log10(2^bits − 1)) and one row per DoP (dop, mean_bits,
    std_bits, gain_db, dynamic_range_db, ...), as ``hdrkit polar dr-table --json``."""

    bits: int
    base_db: float
    rows: list


def dr_table(dop: Optional[Sequence[float]] = None, bits: Optional[int] = None) -> DrTable:
    """Table I: the dynamic-range gain for degrees of polarization ``dop`` (each in [0, 1);
    default the table's rows) of a ``bits``-bit camera (default the table's)."""
    b, base, rows = _hdrkit.polar_dr_table(None if dop is None else [float(d) for d in dop], bits)
    return DrTable(bits=b, base_db=base, rows=json.loads(rows))
