"""Does a result survive its numerical settings? (issue #23.2)

`check_convergence` runs a random subsample of a result's own trials again, from the
same initial conditions, with each setting that could have decided it made stricter:

- `step`: half the step (`dt / 2`, or twice `steps_per_period` for a forced model);
- `transient`: twice the transient (`min_blocks` and `observe_after`, `max_blocks`
  raised by the extra transient);
- `budget`: twice `max_blocks`.

Each re-run's attractors are matched to the result's by where they are (their boxes,
as `continuation` matches them, in shares of the sampled ranges). The trials are
paired, so a share's change is tested exactly with McNemar's test: under "no change"
the trials that left an attractor and those that joined it are equally likely, a
binomial with p = 1/2 over the discordant pairs. A verdict is `converged` when no
share changes at the Bonferroni level over every (check, category) and no re-run
finds an attractor the result does not have, or gives an attractor another kind.
"""

import warnings

import jax.random as jr
import numpy as np
import xarray as xr

from .. import defaults
from .._float64 import float64
from .._identify.outcome import Outcome
from .._io import results
from .._model import ODEModel
from .._run import driver
from .._settings import FLAGS, NAMES, Settings
from .._status import FAILURES
from .._validate import check_positive_int, check_seed
from .continuation import _extent, match

CHECKS = ("step", "transient", "budget")
CHECKED = ("share_check", "change", "z", "p_value", "kind_check")  # carried by a result


def _settings_of(result: xr.Dataset) -> Settings:
    """The settings a result records (`setting_<name>` attrs), as a `Settings`."""
    values = {}
    for name in NAMES:
        v = result.attrs.get(f"setting_{name}")
        if name == "solver":
            if v not in (None, "RK4 (basinjax)"):
                raise ValueError(
                    f"the result was run with the diffrax solver {v}; check_convergence "
                    "re-runs with basinjax's RK4 only."
                )
            continue
        if name == "stepsize_controller":
            if v not in (None, "constant"):
                raise ValueError(
                    f"the result was run at adaptive steps ({v}); check_convergence halves "
                    "fixed steps only."
                )
            continue
        if v is None:
            continue
        v = v.item() if hasattr(v, "item") else v
        if v == "auto":
            v = None
        elif name in FLAGS:
            v = bool(v)
        values[name] = v
    return Settings(**values)


def _variants(model: ODEModel, s: Settings) -> dict[str, Settings]:
    step = (
        {"steps_per_period": 2 * s.steps_per_period}
        if model.period is not None
        else {"dt": s.dt / 2}
    )
    extra = s.observe_after + s.min_blocks
    transient = {
        "min_blocks": 2 * s.min_blocks,
        "observe_after": 2 * s.observe_after,
        "max_blocks": s.max_blocks + extra,
    }
    variants = {  # each named by what it changed, in the report's attrs
        "step": s.replace(**step, diagnose=False),
        "transient": s.replace(**transient, diagnose=False),
        "budget": s.replace(max_blocks=2 * s.max_blocks, diagnose=False),
    }
    if model.discrete:  # a map is iterated exactly: no step to halve
        del variants["step"]
    return variants


def _rerun(model: ODEModel, s: Settings, y0: np.ndarray, progress: bool) -> xr.Dataset:
    """The trials from `y0` as `basin_stability` runs them: the run, then its post-passes
    (proximity, features, rechecks), so that the re-run is judged as the result was."""
    from .._run.basin_stability import after_run

    out: Outcome = driver.run(model, s, lambda idx: y0[idx], len(y0), progress=progress,
                              description="convergence")  # fmt: skip
    with warnings.catch_warnings():  # the re-run's own hints: the report says what matters
        warnings.simplefilter("ignore", RuntimeWarning)
        return results.build(model, s, *after_run(model, s, out, len(y0), {}))


def _named_as(base: xr.Dataset, res: xr.Dataset, scale: np.ndarray):
    """Per trial of `res`, the name of the matching attractor of `base` (`new:<name>`
    where none matches; the failure labels as they are), and {base name: kind there}."""
    before, boxes_before = _extent(base, scale)
    after, boxes_after = _extent(res, scale)
    # Only attractors of one kind match: a step artefact (`irregular`) and the limit
    # cycle the finer step finds in the same place are not one attractor.
    kinds = sorted({str(k) for k in base.kind.values} | {str(k) for k in res.kind.values})

    def tagged(ds, names, boxes):
        kind = [str(ds.kind.sel(attractor=a).values) for a in names]
        return np.concatenate([boxes, np.eye(len(kinds))[[kinds.index(k) for k in kind]]
                               .reshape(len(names), -1)], axis=1)  # fmt: skip

    pairs = match(tagged(base, before, boxes_before), tagged(res, after, boxes_after),
                  defaults.MATCH_DISTANCE)  # fmt: skip
    rename = {a: before[pairs[j][0]] if j in pairs else f"new:{a}" for j, a in enumerate(after)}
    kinds = {rename[a]: str(res.kind.sel(attractor=a).values) for a in after}
    names = [rename.get(a, a) for a in res.attractor.values]
    return np.array(names, dtype=object)[res.label.values], kinds


def _mcnemar(base: np.ndarray, now: np.ndarray, name: str) -> tuple[float, float, float]:
    """(change of share, z, exact two-sided p) for category `name`, paired trials."""
    left = int(np.sum((base == name) & (now != name)))
    joined = int(np.sum((base != name) & (now == name)))
    m, d = len(base), left + joined
    if d == 0:
        return 0.0, 0.0, 1.0
    from scipy.stats import binomtest  # here: scipy.stats costs 1 s at `import basinjax`

    return (joined - left) / m, (joined - left) / np.sqrt(d), binomtest(left, d, 0.5).pvalue


def _checked_args(model, result, trials, seed) -> tuple[int, int]:
    from .._run.basin_stability import check_model

    check_model(model)
    if not isinstance(result, xr.Dataset) or "label" not in result or "trial" not in result.dims:
        raise ValueError(
            "`result` must be a basin_stability result with its trials (keep_trials=True)."
        )
    missing = [n for n in model.names if n not in result.coords]
    if missing:
        raise ValueError(f"`result` has no initial conditions for {missing} of `model`.")
    trials = check_positive_int(trials, "trials", minimum=2)
    return min(trials, result.sizes["trial"]), check_seed(seed)


@float64
def check_convergence(
    model: ODEModel,
    result: xr.Dataset,
    *,
    trials: int = defaults.CONVERGENCE_TRIALS,
    seed: int = 0,
    progress: bool = True,
    attach: bool = False,
) -> xr.Dataset:
    """Re-run `trials` of `result`'s trials with the step halved, the transient
    doubled and the budget doubled, and test each attractor's share (see the module).

    **Arguments:**

    - `model`: the model `result` was run with.
    - `result`: a `basin_stability` result with its trials; its settings are read
        from its attributes.
    - `trials`: the subsample re-run (default `defaults.CONVERGENCE_TRIALS`).
    - `seed`: which trials (a JAX key).
    - `attach`: return `result` carrying the report (as variables
        `convergence_*`, a `converged` column for `basinjax.table`) instead of the
        report alone.
    - `progress`: a progress bar.

    **Returns:** a Dataset over (`check`, `attractor`): `share` (on the subsample, as
    run), `share_check` (re-run), `change`, `z`, `p_value` (McNemar, exact),
    `kind_check` (the matched attractor's kind in the re-run, "" where none matched:
    attractors match only one of their kind, so a changed kind shows as the attractor
    gone and a new one); attrs
    `converged` (1/0), `alpha` (the Bonferroni level used), `new` (attractors a check
    found that the result lacks, with their trials) and `trials`.
    """
    trials, seed = _checked_args(model, result, trials, seed)
    if not isinstance(attach, bool):
        raise TypeError(f"`attach` must be True or False; got {attach!r}.")
    s = _settings_of(result)
    pick = np.sort(np.asarray(jr.permutation(jr.key(seed), result.sizes["trial"]))[:trials])
    y0 = np.stack([result[n].values[pick] for n in model.names], axis=1)
    base = result.attractor.values[result.label.values[pick]]
    span = np.array([float(result[n].max() - result[n].min()) for n in model.names])
    scale = np.where(span > 0, span, 1.0)
    names = list(result.attractor.values)
    table = {k: np.zeros((len(CHECKS), len(names))) for k in ("share_check", "change", "z")}
    p_value = np.ones((len(CHECKS), len(names)))
    kind_check = np.full((len(CHECKS), len(names)), "", dtype=object)
    new = []
    variants = _variants(model, s)
    for i, (check, s_v) in enumerate(variants.items()):
        now, kinds = _named_as(result, _rerun(model, s_v, y0, progress), scale)
        for j, name in enumerate(names):
            table["share_check"][i, j] = np.mean(now == name)
            table["change"][i, j], table["z"][i, j], p_value[i, j] = _mcnemar(base, now, name)
            kind_check[i, j] = kinds.get(name, "" if name not in FAILURES else name)
        new += [f"{check}: {a[4:]} ({int(np.sum(now == a))} trials)"
                for a in dict.fromkeys(now) if str(a).startswith("new:")]  # fmt: skip
    report = _report(result, names, base=base, table=table, p_value=p_value,
                     kind_check=kind_check, new=new, trials=trials)  # fmt: skip
    changed = {c: {k: v for k, v in v_s.flat().items() if v != s.flat()[k]}
               for c, v_s in variants.items()}  # fmt: skip
    report = report.assign_attrs(
        seed=seed, **{f"check_{c}": ", ".join(f"{k}={v}" for k, v in d.items() if k != "diagnose")
                      for c, d in changed.items()}
    )  # fmt: skip
    return _attach(result, report) if attach else report


def _report(result, names, *, base, table, p_value, kind_check, new, trials):
    alpha = 0.05 / (len(CHECKS) * len(names))
    # Attractors pair only with one of their kind: a kind that changed shows as the
    # attractor gone (its share) and a new one (`new`).
    converged = not (np.any(p_value < alpha) or new)
    dims = ("check", "attractor")
    share = np.array([np.mean(base == n) for n in names])
    return xr.Dataset(
        {
            "share": ("attractor", share, {"long_name": "share of the subsample, as run"}),
            "share_check": (dims, table["share_check"], {"long_name": "share, re-run"}),
            "change": (dims, table["change"], {"long_name": "share_check - share"}),
            "z": (dims, table["z"], {"long_name": "(joined - left) / sqrt(joined + left)"}),
            "p_value": (dims, p_value, {"long_name": "McNemar's exact two-sided p"}),
            "kind_check": (dims, kind_check, {"long_name": "kind in the re-run"}),
        },
        coords={"check": list(CHECKS), "attractor": np.array(names, dtype=object)},
        attrs={"converged": int(converged), "alpha": alpha, "new": "; ".join(new),
               "trials": trials, "method": "check_convergence"},
    )  # fmt: skip


def _attach(result: xr.Dataset, report: xr.Dataset) -> xr.Dataset:
    """`result` with `report` (a `check_convergence` Dataset) as its variables
    `convergence_<name>` over (`check`, `attractor`), and `converged` over `attractor`:
    "yes", "no" (a share changed at the report's level, or the attractor was gone in a
    re-run) or "-" (no trial of the subsample reached it: untested). `bj.table` shows
    `converged` as a column; the attrs say which settings each check changed."""
    here = report.reindex(attractor=result.attractor.values)
    share = here.share.fillna(0.0).values
    changed = (here.p_value.fillna(1.0) < report.attrs["alpha"]).any("check").values
    gone = ((here.kind_check.fillna("") == "").any("check").values) & (share > 0)
    verdict = np.where(share == 0, "-", np.where(changed | gone, "no", "yes"))
    variables = {f"convergence_{v}": here[v] for v in CHECKED}
    variables["converged"] = ("attractor", verdict.astype(object), {
        "long_name": "survives dt / 2, twice the transient and twice the budget"})  # fmt: skip
    out = result.assign(variables)
    extra = {k: v for k, v in report.attrs.items() if k.startswith("check_")}
    return out.assign_attrs(
        convergence=int(report.attrs["converged"]),
        convergence_alpha=report.attrs["alpha"],
        convergence_trials=report.attrs["trials"],
        convergence_new=report.attrs["new"],
        **{f"convergence_{k}": v for k, v in extra.items()},
    )
