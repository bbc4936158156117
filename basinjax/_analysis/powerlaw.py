"""The power law f(eps) ~ eps^alpha of the uncertainty exponent, fitted with its checks.

A referee asks three things of an exponent: over which window it was fitted, whether
one power law fits there at all, and an error bar that says so. The fit is generalised
least squares of log f on log eps with the covariance of log f:

- random pairs (`uncertainty_exponent`) are drawn afresh for every eps, so the sizes
  are independent and log f has the binomial (delta-method) variance (1 - f) / (n f);
- grid pairs (`uncertainty_exponent_grid`) share points and sit along one boundary, so
  neither sizes nor pairs are independent; the covariance comes from a block bootstrap
  over the grid (Kuensch 1989: blocks of `defaults.BOOTSTRAP_BLOCKS` per axis, each
  wider than the largest default step, resampled `defaults.BOOTSTRAP_RESAMPLES` times).

chi^2 per degree of freedom then tests the power law: its p-value is small when the
local slopes differ by more than their errors. The reported `alpha_stderr` includes
that model error, scaled by sqrt(chi^2 / dof) where chi^2 / dof > 1 (the scale factor
of the Particle Data Group's averages); `alpha_stderr_stat` is the statistical error
alone. The local slopes between neighbouring sizes are returned with their errors, so
a curved f shows where it bends.
"""

import jax.random as jr
import numpy as np
import xarray as xr
from scipy.special import chdtrc  # chi2.sf, without importing scipy.stats (1 s)

from .. import defaults


def fit_exponent(scale, f, cov) -> tuple[dict, dict]:
    """GLS fit of log f on log `scale` with `cov`, the covariance of log f (a vector:
    its diagonal): (data variables, attributes) of the fit and the local slopes."""
    lx, ly = np.log(np.asarray(scale, float)), np.log(np.asarray(f, float))
    c = np.diag(cov) if np.ndim(cov) == 1 else np.asarray(cov, float)
    x = np.stack([np.ones_like(lx), lx], axis=1)
    ci = np.linalg.pinv(c)
    information = x.T @ ci @ x
    beta = np.linalg.solve(information, x.T @ ci @ ly)
    r = ly - x @ beta
    dof = len(lx) - 2
    chi2 = float(r @ ci @ r)
    stat = float(np.sqrt(np.linalg.inv(information)[1, 1]))
    ratio = chi2 / dof if dof > 0 else np.nan
    se = stat * np.sqrt(max(1.0, ratio)) if dof > 0 else stat
    p = float(chdtrc(dof, chi2)) if dof > 0 else np.nan
    local = np.diff(ly) / np.diff(lx)
    var = np.diag(c)[1:] + np.diag(c)[:-1] - 2 * np.diag(c, 1)
    fit = {"alpha": float(beta[1]), "alpha_stderr": float(se), "alpha_stderr_stat": stat,
           "chi2_per_dof": ratio, "fit_pvalue": p, "fit_dof": dof}  # fmt: skip
    return fit, {"local": local, "local_se": np.sqrt(np.maximum(var, 0)) / np.diff(lx)}


def binomial_cov(uncertain, used) -> np.ndarray:
    """The delta-method variance of log f for independent pairs, (1 - f) / (n f), with
    1 - f floored at 1/n: a size where every pair is uncertain still has a variance."""
    f = uncertain / used
    return np.maximum(1 - f, 1 / np.maximum(used, 1)) / np.maximum(uncertain, 1)


def _block_ids(shape, blocks: int) -> np.ndarray:
    """The block, of `blocks` per axis, that each grid point lies in."""
    ids = np.zeros(shape, np.int64)
    for axis, n in enumerate(shape):
        along = (np.arange(n) * blocks) // n
        ids = ids * blocks + along.reshape([-1 if a == axis else 1 for a in range(len(shape))])
    return ids


def block_counts(labels: np.ndarray, steps, blocks: int) -> np.ndarray:
    """(blocks^d, len(steps), 2): pairs k apart in different basins, and pairs, whose
    first point lies in each block. Every step's pairs start at the same points (the
    first n - max(steps) along each axis), so the pair set does not shrink with k: a
    straight boundary then gives f exactly proportional to k, where pairs from all
    n - k starts would bend f by the factor n / (n - k)."""
    ids = _block_ids(labels.shape, blocks)
    out = np.zeros((blocks**labels.ndim, len(steps), 2))
    top = max(steps)
    for j, k in enumerate(steps):
        for axis in range(labels.ndim):
            n = labels.shape[axis]
            a = np.take(labels, range(0, n - top), axis=axis)
            b = np.take(labels, range(k, n - top + k), axis=axis)
            here = np.take(ids, range(0, n - top), axis=axis).ravel()
            ok = (a >= 0) & (b >= 0)
            out[:, j, 0] += np.bincount(here, ((a != b) & ok).ravel(), minlength=len(out))
            out[:, j, 1] += np.bincount(here, ok.ravel(), minlength=len(out))
    return out


def bootstrap_cov(counts: np.ndarray, seed: int = 0) -> np.ndarray | None:
    """The covariance of log f over the steps from resampling the blocks of `counts`,
    or None where under half the resamples hold a boundary pair at every step (a
    boundary in few blocks: the bootstrap cannot see its spread). Resamples with an
    f of 0 are left out: log 0 is no value. A floor of 1e-9 of the largest variance on
    the diagonal keeps the inverse finite where the blocks' profiles are proportional
    (a straight boundary: f proportional to k in every block, no spread at all)."""
    picks = jr.randint(jr.key(seed), (defaults.BOOTSTRAP_RESAMPLES, len(counts)), 0, len(counts))
    total = counts[np.asarray(picks)].sum(axis=1)  # (resamples, steps, 2)
    f = total[..., 0] / np.maximum(total[..., 1], 1)
    valid = (f > 0).all(axis=1)
    if valid.sum() < len(f) / 2:
        return None
    cov = np.atleast_2d(np.cov(np.log(f[valid]), rowvar=False))
    return cov + np.eye(len(cov)) * 1e-9 * max(float(np.diag(cov).max()), 1e-300)


def fit_variables(dim: str, scale, fitted, fit: dict, local: dict) -> dict:
    """The fit as Dataset variables: the local slopes over `<dim>_mid` (the geometric
    middle of each pair of neighbouring sizes fitted) and which sizes were fitted."""
    mid = f"{dim}_mid"
    used = np.asarray(scale, float)[fitted]
    names = {"alpha_stderr": "error of alpha, with the model error (sqrt(chi2/dof) > 1)",
             "alpha_stderr_stat": "statistical error of alpha", "chi2_per_dof":
             "chi^2 per degree of freedom of one power law", "fit_pvalue":
             "p-value of chi^2: small when one power law does not fit", "fit_dof":
             "degrees of freedom of the fit"}  # fmt: skip
    out = {k: ((), v, {"long_name": names[k]}) for k, v in fit.items() if k != "alpha"}
    coords = {mid: np.sqrt(used[1:] * used[:-1])}
    out["fitted"] = (dim, np.asarray(fitted), {"long_name": "size used in the fit"})
    out["local_alpha"] = xr.DataArray(local["local"], coords, mid, attrs={
        "long_name": "slope of log f between neighbouring sizes"})  # fmt: skip
    out["local_alpha_stderr"] = xr.DataArray(local["local_se"], coords, mid, attrs={
        "long_name": "error of the local slope"})  # fmt: skip
    return out


def summary(dim: str, scale, fitted, fit: dict) -> str:
    """alpha, its window and the fit's verdict in one line, as the result prints it."""
    used = np.asarray(scale, float)[fitted]
    p = fit["fit_pvalue"]
    verdict = (
        ""
        if not np.isfinite(p)
        else (": one power law does not fit" if p < defaults.FIT_PVALUE else ": one power law fits")
    )
    return (
        f"alpha = {fit['alpha']:.3f} +- {fit['alpha_stderr']:.3f} over {dim} "
        f"{used.min():g} to {used.max():g} ({len(used)} sizes; chi2/dof = "
        f"{fit['chi2_per_dof']:.2f}, p = {p:.2g}{verdict})"
    )
