"""What a run leaves: the attractor table, named and ordered, its counts, and the
per-trial results."""

import dataclasses

import numpy as np

from .attractor import Attractor


@dataclasses.dataclass
class Outcome:
    """The attractor table, named and ordered, its counts, and the per-trial results
    (numpy; None when the run kept counts only)."""

    counts: np.ndarray  # (name,) trials on each
    names: list[str]  # attractors, then `_status.FAILURES`
    descs: list[Attractor | None]  # per name; None for the failure labels
    representative: np.ndarray  # (name, state) final state of a trial on it
    label: np.ndarray | None  # (trial,) index into `names`
    status: np.ndarray | None  # (trial,) a `_status.Status`
    blocks: np.ndarray | None  # (trial,) blocks integrated
    initial: np.ndarray | None  # (trial, state) initial conditions
    # Settled trials the full attractor table had no room for (counted as unresolved),
    # and per trial which they were (None when the run kept counts only).
    overflow: int = 0
    spilled: int = 0  # attractors among them (a second table's count; full: that many at least)
    no_room: np.ndarray | None = None
    # Where each unresolved trial ended (trial -> state; keep_trials runs only).
    unresolved_final: dict | None = None
    # Every trial's last state (models with `features` only).
    final: np.ndarray | None = None
    captured: int = 0  # trials settled by a capture region (`_engine/capture`)
    capture: dict | None = None  # how the run's orbit capture went (`_run/pilot.py`)
