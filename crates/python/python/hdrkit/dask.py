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
             workers: Optional[int] = None, progress: Optional[bool] = None) -> list:
    """Submits ``task(bracket, output, *args)`` for every bracket and gathers the Outcomes in
    order, on ``client``, a client of ``scheduler``, or a :func:`local_client` closed at the end;
    a line on stderr as tasks finish when ``progress`` (default: stderr is a terminal)."""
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
                print(f"\r{what} {done}/{len(futures)} brackets", end="", file=sys.stderr, flush=True)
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
