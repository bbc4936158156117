"""The collector: finished trials grouped into attractors a batch at a time as they
arrive, one bit a trial to know which are done, and the per-trial data kept."""

from typing import NamedTuple

import jax
import numpy as np

from .._float64 import float64
from .._identify import record, table
from .._identify.record import Features
from .._model import ODEModel
from .._status import DIVERGED, UNRESOLVED, Status


def per_trial_bytes(model: ODEModel, keep_trials: bool) -> float:
    """Host memory a run holds per trial: labels, statuses, blocks and initial
    conditions while it runs and again in the result Dataset (keep_trials), or just
    the one bit that says it is done (counts only)."""
    if keep_trials:
        while_running = 8 + 8 + 8 + 8 * model.dim  # label, status, blocks, initial
        in_result = 8 + 1 + 8 + 8 + 8 * model.dim  # label, status, blocks, trial, coords
        return while_running + in_result + 1 / 8
    return 1 / 8


class Done:
    """Which trials are finished, one bit each: n beyond memory needs no more."""

    def __init__(self, n: int):
        self.n = n
        self.bits = np.zeros(-(-n // 8), np.uint8)

    def mark(self, idx: np.ndarray) -> None:
        np.bitwise_or.at(self.bits, idx >> 3, (1 << (idx & 7)).astype(np.uint8))

    def pending(self, start: int, stop: int) -> np.ndarray:
        """Unfinished trials in [start, stop)."""
        flags = np.unpackbits(self.bits[start // 8 : -(-stop // 8)], bitorder="little")
        return start + np.flatnonzero(flags[start % 8 : start % 8 + stop - start] == 0)

    def count(self) -> int:
        return int(np.unpackbits(self.bits, bitorder="little")[: self.n].sum())


class _Waiting(NamedTuple):
    """Finished trials not grouped yet (one call's, numpy)."""

    idx: np.ndarray
    status: np.ndarray
    features: Features
    final: np.ndarray


class Representative(NamedTuple):
    """The lowest-index trial found on a table entry: it describes the entry."""

    trial: int
    features: Features  # one trial's (numpy leaves)
    final: np.ndarray  # its state when it finished: on the attractor


def _row(tree, j: int):
    """Row j of every leaf, copied (a view would keep the whole batch's arrays alive)."""
    return jax.tree.map(lambda a: np.array(a[j]), tree)


def _take(tree, rows):
    return jax.tree.map(lambda a: a[rows], tree)


def _rows(tree, start: int, stop: int):
    return jax.tree.map(lambda a: a[start:stop], tree)


def _pad(tree, rows: int):
    return jax.tree.map(lambda a: np.pad(a, [(0, rows)] + [(0, 0)] * (a.ndim - 1)), tree)


class Collector:
    """Groups finished trials into attractors and keeps the per-trial data.

    Labels come from matching against the online table. Each attractor's description
    and representative state come from its lowest-index trial, whatever the order in
    which trials finished, so that a resumed or re-chunked run describes it exactly
    as an uninterrupted one does.
    """

    def __init__(
        self, s, n, shapes: Features, batch: int, *, keep_trials: bool = True,
        angles: tuple[int, ...] = (), keep_finals: bool = False,
    ):  # fmt: skip
        dtype = shapes.value.dtype
        self.shapes = shapes  # one trial's `Features`, as the engine makes them
        self.table = (record.blank(shapes, (s.max_attractors,)), np.zeros((), np.int32))
        self.spill = (record.blank(shapes, (s.max_attractors,)), np.zeros((), np.int32))
        self.tol = tuple(np.asarray(v, dtype) for v in (s.cluster_tol, s.stat_z, s.settle_tol))
        self.angles = tuple(angles)  # the model's angles: compared on the circle
        self.batch = batch  # `group` always sees this many trials: compiled once
        self.cpu = jax.devices("cpu")[0]
        self._compiling = None
        self._grouped = False  # `group` has run (so it is compiled)
        self.keep = keep_trials
        if keep_trials:
            self.label = np.full(n, -1, np.int64)
            self.status = np.full(n, Status.UNRESOLVED, np.int64)
            self.blocks = np.zeros(n, np.int64)
        self.done = Done(n)
        self.captured = 0  # trials settled by a capture region (`_engine/capture`)
        self._waiting: list[_Waiting] = []  # not grouped yet (`flush`)
        self._n_waiting = 0
        # Counts per table entry, and of trials unresolved / diverged / not in the table.
        self.entry_counts = np.zeros(s.max_attractors, np.int64)
        self.fail_counts = {UNRESOLVED: 0, DIVERGED: 0, "overflow": 0}
        self.rep: dict[int, Representative] = {}  # per table entry
        self.unresolved_final: dict[int, np.ndarray] = {}  # trial -> its last state
        dim = shapes.regular["lo"].shape[-1]
        self.final = np.full((n, dim), np.nan) if keep_finals and keep_trials else None

    @property
    def n_used(self) -> int:
        """Entries of the attractor table in use (after `flush`)."""
        return int(np.asarray(self.table[1]))

    def precompile(self, executor) -> None:
        """Compile `group` on another thread while the engine compiles: the first
        run of a model then waits for one compilation at a time, not two in a row."""
        if self._compiling is not None or self._grouped:
            return  # asked again (a run with a pilot): compiled, or compiling
        features = record.blank(self.shapes, (self.batch,))
        args = (features, np.zeros(self.batch, bool), *self.table, self.tol)
        args = jax.device_put(args, self.cpu)  # as `_group` passes them: same cache entry
        lower = lambda: table.group.lower(*args, angles=self.angles).compile()  # noqa: E731
        self._compiling = executor.submit(float64(lower))  # threads start without x64

    def __call__(self, out) -> int:
        """Take a batch of finished trials (a `Finished`, or the same as numpy). They
        are grouped once `batch` of them are waiting (`flush`): `group` costs the
        same for one trial as for a batch, and a run's calls each finish a few."""
        c = int(out.count)
        if c == 0:
            return 0
        idx = np.asarray(out.idx)[:c]
        status = np.asarray(out.status)[:c]
        captured = status == Status.CAPTURED  # settled on a fixed point (`_engine/capture`)
        self.captured += int(captured.sum())
        status = np.where(captured, Status.SETTLED, status)
        features = jax.tree.map(lambda a: np.asarray(a)[:c], out.features)
        final = np.asarray(out.final)[:c]
        self.done.mark(idx)
        if self.keep:
            self.blocks[idx] = np.asarray(out.blocks)[:c]
        if self.final is not None:  # every trial's last state (`_run/featurize`)
            self.final[idx] = final
        self._waiting.append(_Waiting(idx, status, features, final))
        self._n_waiting += c
        if self._n_waiting >= self.batch:
            self.flush()
        return c

    def flush(self) -> None:
        """Group the trials waiting, in the order they arrived (the labels are those
        of grouping them call by call: `group` takes a batch's trials in order)."""
        if not self._waiting:
            return
        parts, self._waiting, self._n_waiting = self._waiting, [], 0
        idx, status, features, final = jax.tree.map(lambda *a: np.concatenate(a), *parts)
        c = len(idx)
        lab = np.concatenate(
            [self._group(_rows(features, i, i + self.batch), status[i : i + self.batch])
             for i in range(0, c, self.batch)]
        )  # fmt: skip
        self._spill(features, status, lab)
        if self.keep:
            self.label[idx], self.status[idx] = lab, status
        self._count(lab, status)
        if self.keep:  # where an unresolved trial ended: `_run/proximity` goes on from it
            for j in np.flatnonzero(status == Status.UNRESOLVED):
                self.unresolved_final[int(idx[j])] = final[j].copy()  # not a view
        for k in np.unique(lab[lab >= 0]):
            members = np.flatnonzero(lab == k)
            j = members[np.argmin(idx[members])]
            if int(k) not in self.rep or idx[j] < self.rep[int(k)].trial:
                rep = Representative(int(idx[j]), _row(features, j), final[j].copy())
                self.rep[int(k)] = rep

    def _count(self, lab, status) -> None:
        settled = status == Status.SETTLED
        K = len(self.entry_counts)
        self.entry_counts += np.bincount(lab[settled & (lab >= 0)], minlength=K)
        self.fail_counts[UNRESOLVED] += int((status == Status.UNRESOLVED).sum())
        self.fail_counts[DIVERGED] += int((status == Status.DIVERGED).sum())
        self.fail_counts["overflow"] += int((settled & (lab < 0)).sum())

    def _group(self, features: Features, status, spill: bool = False):
        """`table.group` on one batch, padded to `self.batch` trials (into the spill
        table: the same shapes, the same compiled function)."""
        if self._compiling is not None:
            self._compiling.result()
            self._compiling = None
        self._grouped = True
        c, pad = len(status), self.batch - len(status)
        valid = np.pad(status == Status.SETTLED, (0, pad))
        into = self.spill if spill else self.table
        args = jax.device_put((_pad(features, pad), valid, *into, self.tol), self.cpu)
        lab, *into = table.group(*args, angles=self.angles)
        if spill:
            self.spill = tuple(into)
        else:
            self.table = tuple(into)
        return np.asarray(lab)[:c]

    def _spill(self, features: Features, status, lab) -> None:
        """Settled trials with no room in the table, grouped in a second table of the
        same size: how many more attractors they are on (`spilled`), so that the hint
        names a `max_attractors` that holds them, or says none tried would."""
        lost = np.flatnonzero((status == Status.SETTLED) & (lab < 0))
        for i in range(0, len(lost), self.batch):
            rows = lost[i : i + self.batch]
            self._group(_take(features, rows), status[rows], spill=True)

    @property
    def spilled(self) -> int:
        """Attractors found among the trials with no room (at most `max_attractors`:
        the spill table is then full too)."""
        return int(np.asarray(self.spill[1]))
