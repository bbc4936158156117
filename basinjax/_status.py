"""The status of a finished trial, and the two labels of trials on no attractor.

An `IntEnum`, so that the engine compares and stores it as an int inside JAX (as
diffrax keeps its `RESULTS` codes in arrays) while the host reads it by name.
"""

import enum


class Status(enum.IntEnum):
    """How a trial ended (the `status` variable of a result)."""

    SETTLED = 0  # on an attractor: periodic, rotating, at rest or irregular
    UNRESOLVED = 1  # nothing decided within `max_blocks`
    DIVERGED = 2  # left the bounded region or became non-finite
    NEAR = 3  # unresolved, then found on a known attractor by proximity (`_run/proximity`)
    # Settled on a known stable fixed point by entering its verified capture region
    # (`_engine/capture`); the engine's code only: the host counts it as SETTLED.
    CAPTURED = 4

    @property
    def message(self) -> str:
        return _MESSAGES[self]


_MESSAGES = {
    Status.SETTLED: "settled on an attractor",
    Status.UNRESOLVED: "nothing decided within max_blocks",
    Status.DIVERGED: "diverged (beyond divergence_bound, or not finite)",
    Status.NEAR: "on a known attractor by proximity (its statistics had not converged)",
    Status.CAPTURED: "settled in the verified capture region of a stable fixed point",
}

UNRESOLVED = "unresolved"
"""The label of trials that settled on nothing (and of those beyond the table's room)."""
DIVERGED = "diverged"
"""The label of trials that diverged."""
FAILURES = (UNRESOLVED, DIVERGED)
"""The labels that end every result's `attractor` coordinate, in this order."""
