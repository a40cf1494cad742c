"""Scale-out on Dask: many brackets, one task per bracket (``pip install "dask[distributed]"``).

Each task reads one bracket, calibrates it (or takes a given response), merges it and writes the
radiance map atomically (no half-written file, ever), so a re-run skips every bracket whose
output is there and a failure stops only its own bracket. It runs on a ``LocalCluster`` (one
worker process per core, one thread each, the library's own threads limited to match) unless a
client or a scheduler address is given::

    from hdrkit.dask import brackets_in, merge_many
    results = merge_many(brackets_in("shoots/"), "radiance/")            # local cluster
    results = merge_many(brackets, "radiance/", scheduler="tcp://head:8786")   # a running cluster

Every result is an :class:`Outcome`: the bracket's name, its output, ``done``, ``skipped`` or
``failed`` with the error's message, and the seconds it took.

Frame sequences go the same way with :func:`map_frames`, one task per chunk of frames (a chunk
reads the neighbours its stage needs, so the temporal mode's HDR frames equal a serial run's),
one Outcome per frame::

    from hdrkit.dask import map_frames
    map_frames("temporal", "rig/left", "hdr/left", response=r, chunk_size=32)
    map_frames("tonemap", "hdr/left", "preview/", operator="drago")
"""

from __future__ import annotations

import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional, Sequence

import hdrkit


@dataclass(frozen=True)
class Bracket:
    """One exposure stack: a name (the output's stem) and its frames with their times."""

    name: str
    frames: tuple
    times: tuple

    @staticmethod
    def from_list(path: str, name: Optional[str] = None) -> "Bracket":
        """A bracket from an exposure list (``FILE SECONDS`` lines; see
        :func:`hdrkit.read_exposure_list`), named after its folder unless ``name`` is given."""
        pairs = hdrkit.read_exposure_list(path)
        return Bracket(
            name=name or Path(path).resolve().parent.name,
            frames=tuple(p for p, _ in pairs),
            times=tuple(t for _, t in pairs),
        )


@dataclass(frozen=True)
class Outcome:
    """What became of one bracket."""

    name: str
    output: str
    status: str
    error: Optional[str] = None
    seconds: float = 0.0
    report: dict = field(default_factory=dict)


def brackets_in(folder: str, list_name: str = "exposures.txt") -> list:
    """Every bracket under ``folder``: each sub-folder (at any depth) holding ``list_name``, in
    sorted order."""
    return [Bracket.from_list(str(p)) for p in sorted(Path(folder).rglob(list_name))]


def guarded(bracket: Bracket, output: str, overwrite: bool, work) -> Outcome:
    """Runs ``work(images)`` on one bracket's frames, which writes ``output`` and returns its
    report: skipped when ``output`` exists (unless ``overwrite``), and never raising — a failure
    is an Outcome naming the error, so the other brackets go on."""
    t0 = time.perf_counter()
    if not overwrite and Path(output).exists():
        return Outcome(bracket.name, output, "skipped")
    try:
        images = [hdrkit.read(f) for f in bracket.frames]
        Path(output).parent.mkdir(parents=True, exist_ok=True)
        report = work(images)
        return Outcome(bracket.name, output, "done", seconds=time.perf_counter() - t0, report=report)
    except Exception as e:
        return Outcome(bracket.name, output, "failed", error=f"{type(e).__name__}: {e}",
                       seconds=time.perf_counter() - t0)


def merge_one(bracket: Bracket, output: str, calibration: str, method: str, overwrite: bool,
              options: dict) -> Outcome:
    """One task: calibrate (``calibration``, or the response array given as ``options["response"]``)
    and merge one bracket, write ``output`` atomically."""
    options = dict(options)
    response = options.pop("response", None)

    def work(images):
        r = response
        if r is None:
            r = hdrkit.calibrate(images, bracket.times, method=calibration).response
        merged = hdrkit.merge(images, bracket.times, response=r, method=method, **options)
        hdrkit.write(output, merged.radiance)
        return merged.report

    return guarded(bracket, output, overwrite, work)


def local_client(workers: Optional[int] = None):
    """A ``LocalCluster`` client: ``workers`` processes (default: one per core) of one thread
    each, the library's threads per process limited to one so the cores are not oversubscribed."""
    from distributed import Client, LocalCluster

    n = workers or os.cpu_count() or 1
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                           env={"RAYON_NUM_THREADS": "1"}, dashboard_address=None)
    return Client(cluster)


def calibrate_one(bracket: Bracket, output: str, method: str, overwrite: bool, options: dict) -> Outcome:
    """One task: recover one bracket's response, write it as the CLI's CSV (atomically)."""

    def work(images):
        cal = hdrkit.calibrate(images, bracket.times, method=method, **options)
        hdrkit.write_response(output, cal.response)
        return cal.report

    return guarded(bracket, output, overwrite, work)


def run_many(task, brackets: Sequence[Bracket], outputs: Sequence[str], args: tuple, *,
             what: str, client: Any = None, scheduler: Optional[str] = None,
             workers: Optional[int] = None, progress: Optional[bool] = None,
             unit: str = "brackets") -> list:
    """Submits ``task(bracket, output, *args)`` for every bracket and gathers the Outcomes in
    order, on ``client``, a client of ``scheduler``, or a :func:`local_client` closed at the end;
    a line on stderr as tasks finish when ``progress`` (default: stderr is a terminal), counting
    ``unit``."""
    from distributed import Client, as_completed

    own = None
    if client is None:
        own = Client(scheduler) if scheduler else local_client(workers)
        client = own
    try:
        futures = [client.submit(task, b, o, *args, pure=False) for b, o in zip(brackets, outputs)]
        show = sys.stderr.isatty() if progress is None else progress
        for done, _ in enumerate(as_completed(futures), 1):
            if show:
                print(f"\r{what} {done}/{len(futures)} {unit}", end="", file=sys.stderr, flush=True)
        if show:
            print(file=sys.stderr)
        return [f.result() for f in futures]
    finally:
        if own is not None:
            cluster = own.cluster
            own.close()
            if cluster is not None:
                cluster.close()


def merge_many(brackets: Sequence[Bracket], out_dir: str, *, calibration: str = "debevec",
               method: str = "noise-optimal", extension: str = "exr", overwrite: bool = False,
               client: Any = None, scheduler: Optional[str] = None, workers: Optional[int] = None,
               progress: Optional[bool] = None, **options: Any) -> list:
    """Merges every bracket into ``out_dir/<name>.<extension>``, one Dask task each.

    ``calibration``: the response recovery run per bracket (or pass ``response=`` to use one
    response for all); ``method`` and ``options``: as :func:`hdrkit.merge`. ``client``: a
    ``distributed.Client`` to use; ``scheduler``: the address of a running scheduler; neither:
    a :func:`local_client` (closed at the end). Outputs already there are skipped unless
    ``overwrite``. ``progress``: a line on stderr as brackets finish (default: when stderr is a
    terminal). Returns one :class:`Outcome` per bracket, in the given order.
    """
    outputs = [str(Path(out_dir) / f"{b.name}.{extension}") for b in brackets]
    return run_many(merge_one, brackets, outputs, (calibration, method, overwrite, options),
                    what="merged", client=client, scheduler=scheduler, workers=workers,
                    progress=progress)


def calibrate_many(brackets: Sequence[Bracket], out_dir: str, *, method: str = "debevec",
                   overwrite: bool = False, client: Any = None, scheduler: Optional[str] = None,
                   workers: Optional[int] = None, progress: Optional[bool] = None,
                   **options: Any) -> list:
    """Recovers every bracket's response into ``out_dir/<name>.csv`` (the CLI's response CSV),
    one Dask task each; ``method`` and ``options`` as :func:`hdrkit.calibrate`, the rest as
    :func:`merge_many`."""
    outputs = [str(Path(out_dir) / f"{b.name}.csv") for b in brackets]
    return run_many(calibrate_one, brackets, outputs, (method, overwrite, options),
                    what="calibrated", client=client, scheduler=scheduler, workers=workers,
                    progress=progress)


# --- Frame sequences: map_frames ---------------------------------------------------------------


@dataclass(frozen=True)
class Chunk(Bracket):
    """One task's share of a frame sequence: the input ``frames`` and ``times`` it reads (the
    frames it writes plus the neighbours their stage needs) and ``skip``, the leading neighbours
    that get no output here."""

    skip: int = 0
    first: int = 0  # the index of frames[0] in the whole sequence


class PerFrame:
    """A stage that maps every frame on its own: ``fn(image, time)`` (time None where the
    frames have none) returns the array written for it. No neighbours needed."""

    radiance = False
    extension = "exr"

    def __init__(self, fn):
        self.fn = fn

    def inputs(self, a: int, b: int, total: int) -> tuple:
        return a, b

    def frame_inputs(self, chunk: Chunk, k: int) -> tuple:
        i = chunk.skip + k
        return (chunk.frames[i],), (chunk.times[i],)

    def compute(self, chunk: Chunk, k: int, images: list, cache: dict):
        return self.fn(images[0], chunk.times[chunk.skip + k])


class Tonemap(PerFrame):
    """:func:`hdrkit.tonemap` on every radiance frame (``operator`` and options as there): the
    display picture, written as PNG by default."""

    radiance = True
    extension = "png"

    def __init__(self, operator: str = "reinhard", **options: Any):
        self.operator, self.options = operator, options

    def compute(self, chunk: Chunk, k: int, images: list, cache: dict):
        return hdrkit.tonemap(images[0], self.operator, **self.options).picture


class Temporal:
    """:func:`hdrkit.stereo.temporal` over one camera's frames: an HDR frame per input frame.
    Frame f's window is frames f..f+N−1 (the last N near the end), so a chunk reads the N − 1
    frames after it (the N before its end, for the last one); its HDR frames are those of the
    whole sequence, bit for bit. Options: cycle, response, no_motion, block, search."""

    radiance = False
    extension = "exr"

    def __init__(self, times: Sequence[float], cycle: Optional[int] = None, **options: Any):
        from hdrkit import stereo

        self.n = len(stereo.exposure_cycle(times, cycle))
        self.options = options
        stereo.temporal_stream(iter(()), times, cycle=cycle, **options)  # refuses bad options now

    def inputs(self, a: int, b: int, total: int) -> tuple:
        hi = min(b + self.n - 1, total)
        return max(0, min(a, hi - self.n)), hi

    def frame_inputs(self, chunk: Chunk, k: int) -> tuple:
        return (), ()  # the chunk's frames are read once, by compute

    def compute(self, chunk: Chunk, k: int, images: list, cache: dict):
        if "frames" not in cache:
            from hdrkit import stereo

            cache["frames"], cache["error"] = {}, None
            try:
                source = (hdrkit.read(f) for f in chunk.frames)
                for h in stereo.temporal_stream(source, chunk.times, cycle=self.n, **self.options):
                    cache["frames"][h.index] = h
            except Exception as e:  # the frames before the failure are kept
                cache["error"] = e
        h = cache["frames"].get(chunk.skip + k)
        if h is None:
            raise cache["error"] or RuntimeError("no HDR frame")
        return h.radiance, dict(h.report, window_start=h.report["window_start"] + chunk.first)


def frames_in(source: Any, times: Any = None, radiance: bool = False) -> tuple:
    """A frame sequence's (paths, times): ``source`` is a folder of numbered frames (with an
    exposures.txt of ``FILE SECONDS`` lines beside them, matched by name, unless ``times`` is
    given) or a pattern (``left_%04d.png``, ``frames/*.exr``), as :func:`hdrkit.stereo.list_frames`
    lists them; an exposure list file; or a list of paths. ``times``: one per frame, a cycle
    repeated over the frames, or one for all; without any, the times are None."""
    from hdrkit import stereo

    if isinstance(source, (str, os.PathLike)) and Path(source).is_file():
        pairs = hdrkit.read_exposure_list(str(source))
        paths, listed = [p for p, _ in pairs], [t for _, t in pairs]
    elif isinstance(source, (str, os.PathLike)):
        paths = stereo.list_frames(str(source), radiance)
        folder = Path(source) if Path(source).is_dir() else Path(source).parent
        listed = None
        if times is None and (folder / "exposures.txt").is_file():
            by_name = {Path(p).name: t for p, t in hdrkit.read_exposure_list(str(folder / "exposures.txt"))}
            missing = [p for p in paths if Path(p).name not in by_name]
            if missing:
                raise ValueError(f"{folder / 'exposures.txt'} has no exposure time for {missing[0]}")
            listed = [by_name[Path(p).name] for p in paths]
    else:
        paths, listed = [str(p) for p in source], None
    if times is not None:
        listed = [stereo._time_of(times, i) for i in range(len(paths))]
    return paths, listed or [None] * len(paths)


def frames_one(chunk: Chunk, outputs: Sequence[str], stage: Any, overwrite: bool) -> list:
    """One task: the chunk's frames through ``stage``, each output written atomically by
    :func:`guarded` (skipped when there, a failure an Outcome of its own frame)."""
    cache: dict = {}
    results = []
    for k, output in enumerate(outputs):
        frames, times = stage.frame_inputs(chunk, k)

        def work(images, k=k, output=output):
            out = stage.compute(chunk, k, images, cache)
            array, report = out if isinstance(out, tuple) else (out, {})
            hdrkit.write(output, array)
            return report

        name = Path(chunk.frames[chunk.skip + k]).stem
        results.append(guarded(Bracket(name, frames, times), output, overwrite, work))
    return results


def map_frames(fn_or_stage: Any, frames_source: Any, out_dir: str, *, times: Any = None,
               chunk_size: int = 16, extension: Optional[str] = None, overwrite: bool = False,
               client: Any = None, scheduler: Optional[str] = None, workers: Optional[int] = None,
               progress: Optional[bool] = None, **options: Any) -> list:
    """Maps a stage over a frame sequence on Dask, ``chunk_size`` frames per task, into
    ``out_dir/<frame's stem>.<extension>``.

    ``fn_or_stage``: ``"temporal"`` (:func:`hdrkit.stereo.temporal` on one camera's frames,
    with ``options`` cycle, response, no_motion, block, search; chunks read the neighbours the
    windows need, so the HDR frames equal one serial run's), ``"tonemap"`` (:func:`hdrkit.tonemap`
    on radiance frames; options ``operator`` and tonemap's), a stage object (:class:`Temporal`,
    :class:`Tonemap`, :class:`PerFrame`), or a function ``fn(image, time) -> array`` applied to
    every frame (it must pickle: a module-level function). ``frames_source`` and ``times``: as
    :func:`frames_in`. ``extension``: the output format (default exr; png for tonemap).
    Outputs already there are skipped unless ``overwrite``; a failure is the Outcome of the
    frames it touched and the rest go on. ``client``, ``scheduler``, ``workers``, ``progress``:
    as :func:`merge_many` (a line on stderr counts finished chunks). Returns one
    :class:`Outcome` per frame, in frame order (``report``: the temporal frame's report).
    """
    if chunk_size < 1:
        raise ValueError(f"chunk_size: {chunk_size} frames (at least 1)")
    if fn_or_stage == "tonemap":
        stage = Tonemap(**options)
    elif fn_or_stage == "temporal":
        stage = None  # needs the times
    elif isinstance(fn_or_stage, str):
        raise ValueError(f"{fn_or_stage!r}: not a stage (temporal or tonemap, or pass a function)")
    elif hasattr(fn_or_stage, "compute"):
        stage = fn_or_stage
    elif callable(fn_or_stage):
        stage = PerFrame(fn_or_stage)
    else:
        raise TypeError(f"{fn_or_stage!r}: neither a stage nor a function")
    if stage is not None and not isinstance(stage, Tonemap) and options:
        raise TypeError(f"map_frames() got unexpected keyword arguments {sorted(options)}")
    paths, frame_times = frames_in(frames_source, times, getattr(stage, "radiance", False))
    if stage is None:
        if None in frame_times:
            raise ValueError("the temporal mode needs exposure times: an exposures.txt, an "
                             "exposure list or times=")
        stage = Temporal(frame_times, **options)
    ext = extension or stage.extension
    outputs = [str(Path(out_dir) / f"{Path(p).stem}.{ext}") for p in paths]
    if len(set(outputs)) < len(outputs):
        raise ValueError("two frames have the same file stem: their outputs would collide")
    chunks, chunk_outputs = [], []
    for a in range(0, len(paths), chunk_size):
        b = min(a + chunk_size, len(paths))
        lo, hi = stage.inputs(a, b, len(paths))
        chunks.append(Chunk(f"{Path(paths[a]).stem}..{Path(paths[b - 1]).stem}",
                            tuple(paths[lo:hi]), tuple(frame_times[lo:hi]), skip=a - lo, first=lo))
        chunk_outputs.append(tuple(outputs[a:b]))
    per_chunk = run_many(frames_one, chunks, chunk_outputs, (stage, overwrite), what="mapped",
                         client=client, scheduler=scheduler, workers=workers, progress=progress,
                         unit="chunks")
    return [o for chunk in per_chunk for o in chunk]
