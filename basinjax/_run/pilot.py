"""The pilot of a run with orbit capture: its first trials find the orbits to capture.

A forced model's trials on a slowly attracting periodic orbit spend most of their
blocks waiting for the settle test (Case 1's period-1 orbit, multiplier 0.964 a
period: ~290 blocks a trial). The run's first `CAPTURE_PILOT` trials are integrated
without capture; the stable orbits they settled on get verified regions
(`_linear/orbit_capture.py`), and every other trial is settled once it is inside one.
The pilot's trials are always integrated the same way and are the same trials, so a
run's result depends on its seed, n and settings alone, with a store, a cluster or
neither. The run waits for the pilot's slowest trial, which costs most where nothing
is captured (a chaotic model's trials are observed for 1,400 blocks): so only runs of
at least `CAPTURE_MIN_TRIALS` trials have a pilot, where that wait is at most ~1/8 of
the run.
"""

import dataclasses
from collections.abc import Iterator

import jax
import numpy as np

from .. import defaults
from .._engine.pool import Finished
from .._linear import orbit_capture
from .._model import ODEModel
from .._settings import Settings
from .workers import Job, queue_length, queues_of, run_local


def plan(model: ODEModel, s: Settings, n: int, done: int) -> dict | None:
    """None where this run has a pilot; otherwise the attrs that say why not (none
    where orbit capture does not apply to the model at all)."""
    if orbit_capture.usable(model, s) is not None:
        return {}
    if not s.capture_orbits:
        return {"capture": "off: capture_orbits=False"}
    if n < defaults.CAPTURE_MIN_TRIALS:
        return {"capture": f"off: fewer than {defaults.CAPTURE_MIN_TRIALS:,} trials"}
    if done >= n:  # the stored trials were captured as that run did (`captured`)
        return {"capture": "as stored: every trial was read from the store"}
    return None


def _joined(parts: list) -> Finished:
    """The pilot's finished trials in index order: the order they finished in depends
    on the workers, lanes and queues, and the regions must not."""
    rows = [p._replace(count=None) for p in parts if int(p.count)]
    joined = jax.tree.map(lambda *a: np.concatenate(a), *rows)
    order = np.argsort(joined.idx, kind="stable")
    joined = jax.tree.map(lambda a: a[order], joined)
    return joined._replace(count=np.int32(len(order)))


def run(model: ODEModel, s: Settings, job: Job, devices, shapes, *, y0_all, take, bar,
        collect, ahead) -> tuple[Job, dict, Iterator]:  # fmt: skip
    """Integrate the pilot (on the run's workers, compiling the engine the run then
    uses), hand its trials that are not stored yet to `take`, and return the run's
    job with the verified regions as its capture, a description of them, and the
    queues of the rest (the trials after the pilot, in equal queues). An
    interrupt during the pilot keeps none of its trials (a resumed run integrates the
    pilot again in any case). With a Dask client the pilot runs here, on this
    process's devices, before the cluster's tasks."""
    m = defaults.CAPTURE_PILOT

    def compile_ahead():  # the map the regions are checked on, then the run's own
        orbit_capture.prepare(model, s)
        if ahead is not None:
            ahead()

    job = dataclasses.replace(job, capture=orbit_capture.empty(model, shapes, job.dtype))
    parts: list = []
    queues = np.array_split(np.arange(m), max(len(devices), -(-m // job.queue)))
    run_local(job, iter(queues), devices, y0_all=y0_all, take=lambda out: parts.append(out) or 0,
              bar=_Quiet(), collect=collect, ahead=compile_ahead)  # fmt: skip
    rows = _joined(parts)
    cap, about = orbit_capture.regions(model, s, rows, job.dtype)
    keep = np.isin(rows.idx, collect.done.pending(0, m))  # not in the store already
    if keep.any():
        part = jax.tree.map(lambda a: a[keep], rows._replace(count=None))
        bar.update(take(part._replace(count=np.int32(keep.sum()))))
    rest = queue_length(s.chunk_size, collect.done.n - m, len(devices), job.lanes)
    job = dataclasses.replace(job, capture=cap, queue=rest)
    return job, about, queues_of(collect.done, job.queue, start=m)


class _Quiet:
    """The pilot's progress goes to the run's bar when its trials are taken."""

    def update(self, _n) -> None:
        pass
