"""After the ensemble: each table entry described, analysed, merged with the entries
that are the same orbit, named; per-trial labels as positions along the names."""

import math

import numpy as np

from .. import defaults
from .._identify import naming
from .._identify.attractor import Attractor, Kind
from .._identify.outcome import Outcome
from .._identify.record import Layout
from .._linear import kinds, orbit
from .._status import DIVERGED, FAILURES, UNRESOLVED, Status
from .._validate import warn_user
from .collect import Collector


def _same_orbit(model, s, descs: list[Attractor], orbits: list) -> list[int]:
    """Per table entry, the first entry that is the same orbit (itself if none).

    Hybrid models record one event state per surface and block, so two trials on an
    orbit with two impacts on one side in quick succession can see different sets of
    them and enter the table twice. With a Poincare section each entry's orbit is
    refined by Newton onto the section: entries with the same period, the same events
    per period and a refined state on the other's section points (to `period_tol`)
    are one orbit."""
    same = _same_rest(model, s, descs)
    if model.section is None:
        return same
    lay = Layout.of(model)
    for k, d in enumerate(descs):
        for j in range(k):
            o, dj = orbits[j], descs[j]
            if same[j] != j or not o or "section_states" not in o or d.refined_state is None:
                continue
            if d.period != dj.period or d.events != dj.events:
                continue
            gap = np.asarray(lay.wrap(o["section_states"] - np.array(d.refined_state)))
            if np.min(np.max(np.abs(gap), axis=1)) < s.period_tol:
                same[k] = j
                break
    return same


def _same_rest(model, s, descs: list[Attractor]) -> list[int]:
    """Per entry, the first entry that is the same fixed point (itself if none): two
    whose Newton-refined states agree within `rest_tol` (a trial that settled on the
    point and one re-described as resting there by `_linear/focus.py`)."""
    same = list(range(len(descs)))
    lay = Layout.of(model)
    for k, d in enumerate(descs):
        if d.kind != Kind.FIXED_POINT or d.refined_state is None:
            continue
        for j in range(k):
            dj = descs[j]
            if same[j] != j or dj.kind != Kind.FIXED_POINT or dj.refined_state is None:
                continue
            gap = lay.wrap(np.array(d.refined_state) - np.array(dj.refined_state))
            if np.max(np.abs(gap)) < s.rest_tol:
                same[k] = j
                break
    return same


def finish(model, s, c: Collector, y0: np.ndarray | None) -> Outcome:
    c.flush()  # the trials still waiting to be grouped
    n_used = c.n_used
    reps = [c.rep[k] for k in range(n_used)]  # `collect.Representative`s
    overflow = c.fail_counts["overflow"]
    if overflow:
        warn_user(
            f"{overflow} settled trials found no room in the attractor table "
            f"(max_attractors={s.max_attractors}); they are counted as unresolved: "
            + full_table_advice(s, c.spilled)
        )
    orbits: list = [None] * n_used
    if model.section is not None and n_used:
        orbits = orbit.characterise(model, s, np.stack([r.final for r in reps]))
    descs = [naming.describe(model, s, r.features, o) for r, o in zip(reps, orbits, strict=True)]
    if s.linear_stability:
        descs = [
            kinds.analyse(model, s, d, r.final, o)
            for d, r, o in zip(descs, reps, orbits, strict=True)
        ]
    same = _same_orbit(model, s, descs, orbits)
    canon = [k for k in range(n_used) if same[k] == k]
    names, canon_index = naming.name_table(model, [descs[k] for k in canon])
    index = np.array([canon_index[canon.index(same[k])] for k in range(n_used)], np.int64)
    n_att = len(names)
    all_names = names + list(FAILURES)
    counts = np.zeros(len(all_names), np.int64)
    np.add.at(counts, index, c.entry_counts[:n_used])
    counts[n_att] = c.fail_counts[UNRESOLVED] + overflow
    counts[n_att + 1] = c.fail_counts[DIVERGED]
    merged_descs: list[Attractor | None] = [None] * len(all_names)
    rep = np.full((len(all_names), model.dim), np.nan)
    # Entries merged under one name (by a template) are described by the entry whose
    # representative trial has the lowest index.
    for k in sorted(range(n_used), key=lambda k: reps[k].trial):
        j = int(index[k])
        if merged_descs[j] is None:
            merged_descs[j] = descs[k]
            rep[j] = reps[k].final
    merged_descs = _contradicted_saddles(merged_descs, counts)
    out = Outcome(
        counts=counts, names=all_names, descs=merged_descs, representative=rep,
        label=None, status=None, blocks=None, initial=None, overflow=overflow,
        spilled=c.spilled, captured=c.captured,
    )  # fmt: skip
    if c.keep:
        out.label, out.status = _trial_labels(c, index, n_att)
        out.blocks, out.initial = c.blocks, y0
        out.no_room = (c.status == Status.SETTLED) & (c.label < 0)
        out.unresolved_final = c.unresolved_final
        out.final = c.final
    return out


def full_table_advice(s, spilled: int) -> str:
    """What to do about a full table, checked: the trials with no room were grouped in
    a second table of the same size (`Collector.spilled`), so doubling
    `max_attractors` is named only where that second table held them all."""
    if spilled < s.max_attractors:
        return (
            f"they are on {spilled} more attractor(s), so pass "
            f"max_attractors={2 * s.max_attractors}."
        )
    return (
        f"they are on at least {spilled} more (a second table of {s.max_attractors} "
        "filled too), so no max_attractors tried holds them: a continuous family of "
        "attractors (declare its symmetry: ODEModel(symmetry=...)) or attractors closer "
        "than cluster_tol may be what fills it."
    )


def _contradicted_saddles(descs: list, counts: np.ndarray) -> list:
    """A "saddle" that more than `SADDLE_SHARE` of the trials settled on contradicts
    itself (trials only shadow a saddle): its `stable` becomes unknown (NaN), with the
    reason in `stability_note`, rather than reported as a saddle."""
    n = int(counts.sum())
    out = list(descs)
    for j, d in enumerate(descs):
        if d is not None and d.get("stable") == 0.0 and counts[j] > defaults.SADDLE_SHARE * n:
            note = (
                f"the linearisation says saddle, but {counts[j]} of {n} trials settled on "
                "it, which trials cannot do on a saddle: the step or the tolerances are "
                "likely too coarse for this orbit (try a finer step)"
            )
            out[j] = d.replace(stable=math.nan, stability_note=note)
    return out


def _trial_labels(c: Collector, index: np.ndarray, n_att: int):
    """Per trial: the position of its attractor along the names, and its status (a
    settled trial with no room in the table counts as unresolved)."""
    label, status = c.label, c.status
    status = np.where((status == Status.SETTLED) & (label < 0), Status.UNRESOLVED, status)
    out = np.where(status == Status.SETTLED, index[np.maximum(label, 0)] if len(index) else 0, 0)
    out = np.where(status == Status.UNRESOLVED, n_att, out)
    return np.where(status == Status.DIVERGED, n_att + 1, out), status
