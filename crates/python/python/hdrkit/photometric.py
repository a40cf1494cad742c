"""Photometric calibration (``hdrkit photometric``): a camera as a luminance meter, cd/m² per
pixel (Krawczyk, Goesele & Seidel), ordinary and HDR sensors alike.

- :func:`fit`: code = a·log10(L) + b, a·L + b or a·L^g + b fitted to codes vs measured luminance;
- :func:`calibrate`: patches of measured luminance in radiance maps, raw code frames or an
  exposure stack → the scale (or fit) giving cd/m², as a :class:`Calibration`;
- :func:`decode`: raw sensor words → linear values, or cd/m² with a calibration.

A :class:`Calibration` is the calibration file's content: ``save(path)`` writes the file the CLI
writes (``to_json()`` its text), :func:`load` reads one, and ``hdrkit merge
--calibration-file`` / ``photometric decode --calibration`` use it.

Encodings: linear10, linear12, linear14, linear16, mantissa-exponent (``:m12e4`` for the exponent
in the low bits), log10 (``log10:MIN``). Models: log, linear, gamma.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from typing import Any, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from . import _hdrkit

__all__ = ["Calibration", "load", "Fit", "fit", "Calibrated", "calibrate", "Decoded", "decode"]

PathLike = Union[str, "os.PathLike[str]"]


@dataclass(frozen=True)
class Calibration:
    """A photometric calibration (the file's fields).

    ``kind`` "response" (relative radiance × ``scale`` cd/m² per unit; ``response`` the inverse
    response as levels × channels, or None for the encoding's own decoding) or "fit" (``fit``:
    model, a, b, g of the inverted fit); ``luminance_range`` the measured range it covers (cd/m²),
    ``patches`` and ``mean_relative_error`` what it was made from, ``notes`` how.
    """

    format: str
    version: int
    created: str
    encoding: str
    bits: int
    channels: int
    kind: str
    scale: float
    luminance_range: Tuple[float, float]
    patches: int
    mean_relative_error: float
    notes: list = field(default_factory=list)
    response: Optional[np.ndarray] = None
    fit: Optional[dict] = None

    @classmethod
    def from_json(cls, text: str) -> "Calibration":
        """A calibration from the text of its file (validated by the library)."""
        d = json.loads(_hdrkit.photometric_calibration_text(text))
        r = d.pop("response", None)
        d["response"] = None if r is None else np.array(r, dtype=np.float64).T.copy()
        d["luminance_range"] = tuple(d["luminance_range"])
        return cls(**d)

    def to_dict(self) -> dict:
        """The file's JSON object."""
        d = {k: getattr(self, k) for k in self.__dataclass_fields__}
        d["luminance_range"] = list(self.luminance_range)
        d["response"] = None if self.response is None else np.asarray(self.response, np.float64).T.tolist()
        return {k: v for k, v in d.items() if v is not None or k not in ("response", "fit")}

    def to_json(self) -> str:
        """The file's text, byte for byte what :meth:`save` (and the CLI) writes."""
        return _hdrkit.photometric_calibration_text(json.dumps(self.to_dict()))

    def save(self, path: PathLike) -> None:
        """Writes the calibration file atomically (validated first)."""
        _hdrkit.photometric_write_calibration(json.dumps(self.to_dict()), os.fspath(path))


def load(path: PathLike) -> Calibration:
    """Reads and validates a calibration file (errors name it)."""
    return Calibration.from_json(_hdrkit.photometric_read_calibration(os.fspath(path)))


def _csv(header: str, rows: Sequence[Sequence[Any]]) -> str:
    return header + "\n" + "".join(",".join(str(v) for v in r) + "\n" for r in rows)


@dataclass(frozen=True)
class Fit:
    """A fitted response (``model``, ``formula``; parameters a, b, g), its error over the points
    (``mean_relative_error``, ``max_relative_error`` of the inverted fit, ``rms_code``), the
    fitted ``luminance_range``, one ``predictions`` dict per point (code, luminance, predicted,
    relative_error, extrapolated), and ``calibration``, the file ``fit --output`` writes."""

    model: str
    formula: str
    a: float
    b: float
    g: float
    points: int
    luminance_range: Tuple[float, float]
    mean_relative_error: float
    max_relative_error: float
    rms_code: float
    predictions: list
    calibration: Calibration


def fit(points: Union[PathLike, Sequence[Sequence[float]], np.ndarray], model: str, *,
        encoding: Optional[str] = None) -> Fit:
    """Fits ``model`` (log, linear, gamma) to codes vs measured luminance, as ``hdrkit photometric
    fit``. ``points``: a points CSV (``code,luminance``) or N × 2 (code, luminance in cd/m²)
    values; ``encoding``: what the calibration records (default log10 for the log model, else
    linear16)."""
    if isinstance(points, (str, os.PathLike)):
        report, cal = _hdrkit.photometric_fit(os.fspath(points), None, model, encoding)
    else:
        rows = [(repr(float(c)), repr(float(lum))) for c, lum in np.asarray(points, dtype=np.float64)]
        report, cal = _hdrkit.photometric_fit(None, _csv("code,luminance", rows), model, encoding)
    r = json.loads(report)
    r["luminance_range"] = tuple(r["luminance_range"])
    return Fit(calibration=Calibration.from_json(cal), **r)


@dataclass(frozen=True)
class Calibrated:
    """An absolute calibration: the ``calibration`` (file content), ``scale`` (cd/m² per unit of
    relative value; None for a fit) and ``errors``: the calibrated range, the patches inside and
    outside it with their mean (max) relative errors, and one entry per patch."""

    calibration: Calibration
    scale: Optional[float]
    errors: dict


def _by_condition(x: Any) -> Optional[dict]:
    if x is None:
        return None
    if isinstance(x, Mapping):
        return {str(k): v for k, v in x.items()}
    return {"": x}


def calibrate(
    patches: Union[PathLike, Sequence[Any]],
    *,
    radiance: Union[np.ndarray, Mapping[str, np.ndarray], None] = None,
    codes: Union[np.ndarray, Mapping[str, np.ndarray], None] = None,
    images: Optional[Sequence[np.ndarray]] = None,
    times: Optional[Sequence[float]] = None,
    encoding: Optional[str] = None,
    model: Optional[str] = None,
    response: Optional[np.ndarray] = None,
    range: Optional[Tuple[float, float]] = None,
    bits: Optional[int] = None,
    channel_order: str = "rgb",
) -> Calibrated:
    """Absolute calibration from patches of measured luminance, as ``hdrkit photometric
    calibrate``.

    ``patches``: a patches CSV (``condition,x,y,w,h,luminance``) or rows of those six values
    (or dicts with those keys). Exactly one input: ``radiance`` (a float32 map, or
    ``{condition: map}``; the key "" serves every condition without its own), ``codes`` (raw
    frames, likewise, with ``encoding``; with ``model`` a parametric fit, else the decoded values
    are scaled) or an exposure stack ``images`` + ``times`` (Robertson's recovery unless
    ``response`` is given, then Robertson's merge). ``range``: the calibrated luminance range
    (low, high) in cd/m² (default every patch).
    """
    keys = ("condition", "x", "y", "w", "h", "luminance")
    if isinstance(patches, (str, os.PathLike)):
        path, text = os.fspath(patches), None
    else:
        rows = [[p[k] for k in keys] if isinstance(p, Mapping) else list(p) for p in patches]
        rows = [[str(r[0]), *(int(v) for v in r[1:5]), repr(float(r[5]))] for r in rows]
        path, text = None, _csv(",".join(keys), rows)
    if response is not None and hasattr(response, "response"):
        response = response.response
    cal, errors, scale = _hdrkit.photometric_calibrate(
        path, text, _by_condition(radiance), _by_condition(codes),
        None if images is None else list(images), None if times is None else [float(t) for t in times],
        encoding, model, response, None if range is None else (float(range[0]), float(range[1])),
        bits, channel_order,
    )
    return Calibrated(calibration=Calibration.from_json(cal), scale=scale, errors=json.loads(errors))


@dataclass(frozen=True)
class Decoded:
    """Decoded sensor words: ``values`` H×W×C float32 (linear relative values, or cd/m² with a
    calibration; invalid values 0), ``exposure`` the relative exposure divided out, and
    ``report``: below_range/saturated counts (decoding) or invalid, saturated,
    extrapolated_below/above (calibrated)."""

    values: np.ndarray
    exposure: float
    report: dict = field(default_factory=dict)


def decode(
    codes: np.ndarray,
    encoding: Optional[str] = None,
    *,
    calibration: Union[Calibration, PathLike, None] = None,
    exposure: Optional[str] = None,
    bits: Optional[int] = None,
    channel_order: str = "rgb",
) -> Decoded:
    """Raw sensor words (uint8/uint16 H×W×C) to linear values, or to cd/m² with ``calibration``
    (a :class:`Calibration` or a calibration file; ``encoding``, when given, must be its own), as
    ``hdrkit photometric decode``. ``exposure``: the frame's exposure against the calibration's,
    as the CLI's --exposure (e.g. "nd=10" or "t=1/60,N=4")."""
    cal_json = cal_path = None
    if isinstance(calibration, Calibration):
        cal_json = json.dumps(calibration.to_dict())
    elif calibration is not None:
        cal_path = os.fspath(calibration)
    values, report, e = _hdrkit.photometric_decode(codes, encoding, cal_json, cal_path, exposure, bits,
                                                   channel_order)
    return Decoded(values=values, exposure=e, report=json.loads(report))
