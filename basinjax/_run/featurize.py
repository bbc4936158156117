"""User features: the researcher's own function of the state decides the outcome.

With `ODEModel(features=f)`, every settled trial (and every one placed by proximity)
is followed `window` blocks on from where it ended, `f` is evaluated at each block's
end, and the trial's features are their mean with its standard error over those
blocks. Trials are grouped by basinjax's own rule, as irregular trials are: two are
one outcome when every feature agrees within `stat_z` combined standard errors plus
`settle_tol` (no distance to tune), each group's first trial (lowest index) being
its template. The groups replace the attractor table: each is described by the
engine's description of its first trial, with `user_features` (the group's means)
added, and named as the engine would name it. Unresolved and diverged trials stay
what they are.
"""

import jax
import numpy as np

from .._float64 import float64
from .._identify import naming
from .._identify.outcome import Outcome
from .._model import ODEModel
from .._settings import Settings
from .._status import Status
from .follow import block_ends


@float64
def _values(model: ODEModel, states: np.ndarray) -> np.ndarray:
    """(trial, block, feature) of `model.features` at the block-end states."""
    fn = jax.jit(jax.vmap(jax.vmap(lambda y: model.features(y, model.args))))
    return np.asarray(fn(states), float)


def _groups(mean, err, z: float, floor: float) -> np.ndarray:
    """Per trial, its group: the first earlier group whose template it matches."""
    label = np.full(len(mean), -1)
    templates: list[int] = []
    for i in range(len(mean)):
        for g, t in enumerate(templates):
            allowed = z * np.sqrt(err[i] ** 2 + err[t] ** 2) + floor
            if np.all(np.abs(mean[i] - mean[t]) <= allowed):
                label[i] = g
                break
        else:
            label[i] = len(templates)
            templates.append(i)
    return label


def featurize(model: ODEModel, s: Settings, out: Outcome) -> Outcome:
    """`out` regrouped by the model's features (see the module); as it is without."""
    if model.features is None or out.final is None:
        return out
    on = np.flatnonzero(np.isin(out.status, (Status.SETTLED, Status.NEAR)))
    n_att = len(out.names) - 2
    if not len(on):
        return out
    states, _ = block_ends(model, s, out.final[on], s.window)
    values = _values(model, states)
    mean = values.mean(axis=1)
    err = values.std(axis=1, ddof=1) / np.sqrt(values.shape[1])
    group = _groups(mean, err, s.stat_z, s.settle_tol)
    first = np.unique(group, return_index=True)[1]  # each group's template, by position
    firsts = on[first]
    descs = [
        out.descs[out.label[t]].replace(user_features=mean[i].tolist())
        for i, t in zip(first, firsts, strict=True)
    ]
    names, index = naming.name_table(model, descs)
    label = np.where(out.label >= n_att, out.label - n_att + len(names), 0)
    label[on] = index[group]
    counts = np.concatenate([np.bincount(index[group], minlength=len(names)), out.counts[n_att:]])
    rep = np.full((len(names) + 2, model.dim), np.nan)
    merged = [None] * (len(names) + 2)
    for g, t in sorted(enumerate(firsts), key=lambda gt: gt[1]):  # lowest trial first
        if merged[index[g]] is None:
            merged[index[g]], rep[index[g]] = descs[g], out.final[t]
    out.names, out.descs = names + out.names[n_att:], merged
    out.counts, out.label, out.representative = counts, label, rep
    return out
