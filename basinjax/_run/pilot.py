"""The pilot of a run with orbit capture: its first trials find the orbits to capture.

A forced model's trials on a slowly attracting periodic orbit spend most of their
blocks waiting for the settle test (Case 1's period-1 orbit, multiplier 0.964 a
period: ~290 blocks a trial). The run's first `CAPTURE_PILOT` trials are integrated
without capture for at most `CAPTURE_PILOT_BLOCKS` blocks each; the stable orbits
they settled on, and those their stopped trials are approaching, get verified
regions (`_linear/orbit_capture.py`), and every other trial, the stopped ones
integrated again from their start, is settled once it is inside one. The pilot's
trials are always integrated the same way and are the same trials, so a run's result
depends on its seed, n and settings alone, with a store, a cluster or neither. Only
runs of at least `CAPTURE_MIN_TRIALS` trials have a pilot: its stopped trials are
integrated twice and checking the regions takes a fixed time (0.4 s for Case 1's
three, 2.7 s for Case 2's thirteen), which a small run does not win back.
"""

import dataclasses
from collections.abc import Iterator

import numpy as np

from .. import defaults
from .._engine.pool import Finished, joined, subset
from .._linear import orbit_capture
from .._model import ODEModel
from .._settings import Settings
from .._status import Status
from .workers import Job, pending_queues, run_local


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
    rows = joined([p for p in parts if int(p.count)])
    return subset(rows, np.argsort(rows.idx, kind="stable"))


def blocks(s: Settings) -> int:
    """The blocks a pilot's trial runs at most (`CAPTURE_PILOT_BLOCKS`, a multiple of
    the judging, at least twice `min_blocks`, at most `max_blocks`)."""
    B = max(defaults.CAPTURE_PILOT_BLOCKS, 2 * s.min_blocks)
    return min(-(-B // s.judge_every) * s.judge_every, s.max_blocks)


def _integrated(job: Job, queues, devices, collect, y0_all=None, ahead=None) -> Finished:
    """The trials of `queues` through the run's engine, their rows in index order."""
    parts: list = []
    run_local(job, iter(queues), devices, y0_all=y0_all, take=lambda out: parts.append(out) or 0,
              bar=_Quiet(), collect=collect, ahead=ahead)  # fmt: skip
    return _joined(parts)


def run(model: ODEModel, s: Settings, job: Job, devices, shapes, *, y0_all, take, bar,
        collect, ahead) -> tuple[Job, dict, Iterator]:  # fmt: skip
    """Integrate the pilot (on the run's workers, compiling the engine the run then
    uses) for at most `blocks(s)` blocks a trial, hand its finished trials that are not
    stored yet to `take`, and return the run's job with the verified regions as its
    capture, a description of them, and the queues of the rest (every trial not
    finished: the pilot's stopped ones again from their start, then the others, in
    equal queues). An interrupt during the pilot keeps none of its trials (a resumed
    run integrates the pilot again in any case). With a Dask client the pilot runs
    here, on this process's devices, before the cluster's tasks."""
    m, B = defaults.CAPTURE_PILOT, blocks(s)

    def compile_ahead():  # the map the regions are checked on, then the run's own
        orbit_capture.prepare(model, s)
        if ahead is not None:
            ahead()

    empty = orbit_capture.empty(model, shapes, job.dtype)
    pilot = dataclasses.replace(job, capture=empty, limit=B)
    queues = np.array_split(np.arange(m), max(len(devices), -(-m // job.queue)))
    rows = _integrated(pilot, queues, devices, collect, y0_all, ahead=compile_ahead)
    stopped = (np.asarray(rows.status) == Status.UNRESOLVED) & (np.asarray(rows.blocks) >= B)
    stopped &= B < s.max_blocks  # at `max_blocks` a trial is unresolved in any case

    def settle(states: np.ndarray) -> Finished:  # orbits' own points: their features
        at = lambda full: states[np.minimum(full, len(states) - 1)]  # noqa: E731
        own = dataclasses.replace(pilot, initial=at, limit=None)
        return _integrated(own, [np.arange(len(states))], devices[:1], collect)

    finished, cut = subset(rows, ~stopped), subset(rows, stopped)
    cap, about = orbit_capture.regions(model, s, finished, job.dtype, stopped=cut, settle=settle)
    keep = np.isin(finished.idx, collect.done.pending(0, m))  # not in the store already
    if keep.any():
        bar.update(take(subset(finished, keep)))
    rest, queues = pending_queues(collect.done, s.chunk_size, len(devices), job.lanes)
    return dataclasses.replace(job, capture=cap, queue=rest), about, queues


class _Quiet:
    """The pilot's progress goes to the run's bar when its trials are taken."""

    def update(self, _n) -> None:
        pass
