#!/usr/bin/env python
"""Independent brute-force reference: single-node basin stability of node 0
in a 4-node second-order Kuramoto (swing-equation) grid.

numpy/scipy only. Self-contained.

    theta_i' = omega_i
    omega_i' = P_i - alpha*omega_i + K * sum_j A_ij sin(theta_j - theta_i)

Usage:
    python grid_reference.py                 # main run (dt=0.01, t=1500, n=4000) + t=1000 check
    python grid_reference.py --convergence [--conv-dts 0.005 0.0025] [--conv-n M] [--ivp-check]
        # additionally RK4 reruns at other step sizes, and a scipy DOP853 check of a subset
Writes grid_reference.json next to this script.
"""

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")
import argparse
import json
import time
from collections import Counter

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import fsolve

# ----------------------------------------------------------------------------
# Parameters
# ----------------------------------------------------------------------------
N = 4
P = np.array([1.0, 1.0, -1.0, -1.0])
ALPHA = 0.1
K = 4.0
EDGES = [(0, 1), (0, 2), (1, 3), (2, 3), (1, 2)]
A = np.zeros((N, N))
for a, b in EDGES:
    A[a, b] = A[b, a] = 1.0
EA = np.array([e[0] for e in EDGES])
EB = np.array([e[1] for e in EDGES])

SEED = 20261215
N_TRIALS = 4000
PERTURBED_NODE = 0
THETA_RANGE = (-np.pi, np.pi)
OMEGA_RANGE = (-10.0, 10.0)

SYNC_OMEGA_TOL = 1e-3
SYNC_PHASE_TOL = 1e-3
FREQ_WINDOW = 200.0  # time units used for mean frequencies


def wrap(x):
    """Wrap to (-pi, pi]."""
    y = np.mod(x + np.pi, 2 * np.pi) - np.pi  # [-pi, pi)
    return np.where(y == -np.pi, np.pi, y)


# ----------------------------------------------------------------------------
# Synchronous state
# ----------------------------------------------------------------------------
def power_flow(theta):
    return P + K * (A * np.sin(theta[None, :] - theta[:, None])).sum(axis=1)


def full_jacobian(theta):
    # d/dtheta_k of K sum_j A_ij sin(theta_j - theta_i)
    C = K * A * np.cos(theta[None, :] - theta[:, None])  # C_ij
    L = C - np.diag(C.sum(axis=1))
    J = np.zeros((2 * N, 2 * N))
    J[:N, N:] = np.eye(N)
    J[N:, :N] = L
    J[N:, N:] = -ALPHA * np.eye(N)
    return J


def find_sync():
    def f(x):  # unknowns theta_1..theta_{N-1}; theta_0 = 0
        th = np.concatenate([[0.0], x])
        return power_flow(th)[1:]

    x, info, ier, msg = fsolve(f, np.zeros(N - 1), xtol=1e-15, full_output=True)
    th = np.concatenate([[0.0], x])
    # Newton polish on the reduced system
    for _ in range(5):
        r = power_flow(th)[1:]
        Jr = full_jacobian(th)[N:, :N][1:, 1:]
        th[1:] -= np.linalg.solve(Jr, r)
    return th, ier, msg


# ----------------------------------------------------------------------------
# Vectorised RK4 (state stored as (8, n) internally: rows = coordinates)
# ----------------------------------------------------------------------------
# Edge incidence: d_e = theta_b - theta_a ;  acc_a += K sin(d_e), acc_b -= K sin(d_e)
D_INC = np.zeros((len(EDGES), N))
for _e, (_a, _b) in enumerate(EDGES):
    D_INC[_e, _b] = 1.0
    D_INC[_e, _a] = -1.0
B_INC = -K * D_INC.T  # (N, n_edges)
P_COL = P[:, None]


def rhs(y):
    """y: (2N, n). Returns dy/dt (2N, n)."""
    th = y[:N]
    om = y[N:]
    acc = B_INC @ np.sin(D_INC @ th)  # K * sum_j A_ij sin(theta_j - theta_i)
    acc += P_COL
    acc -= ALPHA * om
    return np.concatenate([om, acc], axis=0)


def rhs_check(y_rows):
    """Direct adjacency-matrix form, used once as a self-test of rhs()."""
    th = y_rows[:, :N]
    om = y_rows[:, N:]
    coup = K * (A[None] * np.sin(th[:, None, :] - th[:, :, None])).sum(axis=2)
    return np.concatenate([om, P - ALPHA * om + coup], axis=1)


def integrate(y0_rows, dt, t_end, snapshots):
    """Classic fixed-step RK4 on all trials at once.

    y0_rows: (n, 2N). Returns dict t -> (n, 2N) state at each t in snapshots.
    """
    y = np.ascontiguousarray(y0_rows.T)
    nsteps = int(round(t_end / dt))
    snap_steps = {int(round(t / dt)): t for t in snapshots}
    out = {}
    if 0 in snap_steps:
        out[snap_steps[0]] = y.T.copy()
    h2 = 0.5 * dt
    h6 = dt / 6.0
    for k in range(1, nsteps + 1):
        k1 = rhs(y)
        k2 = rhs(y + h2 * k1)
        k3 = rhs(y + h2 * k2)
        k4 = rhs(y + dt * k3)
        # y <- y + dt/6 (k1 + 2 k2 + 2 k3 + k4)
        k2 += k3
        k2 *= 2.0
        k2 += k1
        k2 += k4
        k2 *= h6
        y = y + k2
        if k in snap_steps:
            out[snap_steps[k]] = y.T.copy()
    return out


def _worker(job):
    y0, dt, t_end, snaps = job
    return integrate(y0, dt, t_end, snaps)


def integrate_parallel(y0_rows, dt, t_end, snapshots, chunk=1000, procs=None):
    """Split trials into chunks, integrate in a process pool, reassemble."""
    n = y0_rows.shape[0]
    bounds = list(range(0, n, chunk)) + [n]
    jobs = [
        (y0_rows[a:b], dt, t_end, snapshots) for a, b in zip(bounds[:-1], bounds[1:], strict=True)
    ]
    procs = procs or os.cpu_count() or 1
    if procs == 1 or len(jobs) == 1:
        parts = [_worker(j) for j in jobs]
    else:
        import multiprocessing as mp

        with mp.get_context("fork").Pool(min(procs, len(jobs))) as pool:
            parts = pool.map(_worker, jobs)
    return {t: np.concatenate([p[t] for p in parts], axis=0) for t in snapshots}


# ----------------------------------------------------------------------------
# Classification
# ----------------------------------------------------------------------------
def classify(y_end, y_mid1, y_mid2, theta_star, window):
    """y_mid1 at t_end - window, y_mid2 at t_end - window/2 (unwrapped thetas).

    Returns list of labels and mean-frequency arrays.
    """
    om_end = y_end[:, N:]
    dphi = wrap(y_end[:, :N] - y_end[:, [0]])
    dphi_star = wrap(theta_star - theta_star[0])
    phase_err = np.abs(wrap(dphi - dphi_star)).max(axis=1)
    is_sync = (np.abs(om_end).max(axis=1) < SYNC_OMEGA_TOL) & (phase_err < SYNC_PHASE_TOL)

    f_full = (y_end[:, :N] - y_mid1[:, :N]) / window
    f_a = (y_mid2[:, :N] - y_mid1[:, :N]) / (window / 2)
    f_b = (y_end[:, :N] - y_mid2[:, :N]) / (window / 2)
    labels = []
    for i in range(y_end.shape[0]):
        if is_sync[i]:
            labels.append("sync")
            continue
        # periodic / rotating: mean frequencies consistent over two half windows
        consistent = np.abs(f_a[i] - f_b[i]).max() < 1e-2
        if consistent:
            fr = np.round(f_full[i], 1) + 0.0
            labels.append("rot:" + ",".join(f"{v:+.1f}" for v in fr))
        else:
            labels.append("unclassified")
    return labels, f_full, is_sync


def run(theta_star, y0, dt, t_end, check_times=()):
    W = FREQ_WINDOW
    snaps = {t_end, t_end - W, t_end - W / 2}
    check_times = tuple(tc for tc in check_times if W <= tc < t_end)
    for tc in check_times:
        snaps |= {tc, tc - W, tc - W / 2}
    t0 = time.time()
    out = integrate_parallel(y0, dt, t_end, sorted(snaps))
    wall = time.time() - t0
    res = {}
    for tt in [t_end, *check_times]:
        labels, freqs, is_sync = classify(out[tt], out[tt - W], out[tt - W / 2], theta_star, W)
        res[tt] = dict(labels=labels, freqs=freqs, y=out[tt])
    return res, wall


def summarize(labels, freqs):
    n = len(labels)
    c = Counter(labels)
    outcomes = []
    for lab, cnt in sorted(c.items(), key=lambda kv: -kv[1]):
        idx = [i for i, x in enumerate(labels) if x == lab]
        mf = freqs[idx].mean(axis=0)
        if lab == "sync":
            desc = "synchronous fixed point (all omega -> 0, phases at theta*)"
        elif lab == "unclassified":
            desc = "neither settled sync nor a consistent rotating state"
        else:
            fr = freqs[idx[0]]
            rot = [j for j in range(N) if abs(fr[j]) > 0.05]
            desc = (
                f"rotating/solitary-type state: nodes {rot} have nonzero mean frequency; "
                f"mean frequencies (over last {FREQ_WINDOW:g} t.u.) = {np.round(mf, 4).tolist()}"
            )
        p = cnt / n
        outcomes.append(
            dict(
                label=lab,
                count=cnt,
                share=p,
                se=float(np.sqrt(p * (1 - p) / n)),
                mean_frequencies=np.round(mf, 6).tolist(),
                freq_min=np.round(freqs[idx].min(axis=0), 6).tolist(),
                freq_max=np.round(freqs[idx].max(axis=0), 6).tolist(),
                description=desc,
            )
        )
    return outcomes


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--dt", type=float, default=0.01)
    ap.add_argument("--t-end", type=float, default=1500.0)
    ap.add_argument("--n", type=int, default=N_TRIALS)
    ap.add_argument(
        "--convergence", action="store_true", help="also rerun with the --conv-dts step sizes"
    )
    ap.add_argument("--conv-dts", type=float, nargs="+", default=[0.005])
    ap.add_argument(
        "--conv-n", type=int, default=None, help="trials for the dt reruns (default all)"
    )
    ap.add_argument(
        "--ivp-check", action="store_true", help="also check a subset with scipy DOP853"
    )
    ap.add_argument("--ivp-sample", type=int, default=40)
    ap.add_argument("--ivp-tol", type=float, default=1e-10)
    ap.add_argument(
        "--out",
        default=os.path.join(os.path.dirname(os.path.abspath(__file__)), "grid_reference.json"),
    )
    args = ap.parse_args()

    theta_star, ier, msg = find_sync()
    resid = np.abs(power_flow(theta_star)).max()
    J = full_jacobian(theta_star)
    ev = np.linalg.eigvals(J)
    ev = ev[np.argsort(ev.real)[::-1]]
    print("theta* =", repr(theta_star.tolist()), "residual", resid, "fsolve ier", ier)
    print("eigenvalues:", ev)
    n_zero = int(np.sum(np.abs(ev) < 1e-9))
    others = ev[np.abs(ev) >= 1e-9]
    stable = bool(np.all(others.real < 0))
    print(
        "zero eigenvalues:",
        n_zero,
        " others all Re<0:",
        stable,
        " max Re(others):",
        others.real.max(),
    )

    rng = np.random.default_rng(seed=SEED)
    n = args.n
    dth = rng.uniform(THETA_RANGE[0], THETA_RANGE[1], size=n)
    om0 = rng.uniform(OMEGA_RANGE[0], OMEGA_RANGE[1], size=n)
    y0 = np.zeros((n, 2 * N))
    y0[:, :N] = theta_star
    y0[:, PERTURBED_NODE] = theta_star[PERTURBED_NODE] + dth
    y0[:, N + PERTURBED_NODE] = om0

    t_end = args.t_end
    tcheck = 1000.0
    # self-test of the vectorised right-hand side against the adjacency-matrix form
    ytest = np.random.default_rng(0).normal(size=(16, 2 * N)) * 3
    rhs_err = float(np.abs(rhs(ytest.T).T - rhs_check(ytest)).max())
    print("rhs self-test max abs diff:", rhs_err)
    assert rhs_err < 1e-12

    res, wall = run(theta_star, y0, args.dt, t_end, check_times=(tcheck,))
    labels = res[t_end]["labels"]
    freqs = res[t_end]["freqs"]
    print(f"main run dt={args.dt} t_end={t_end} n={n}: {wall:.1f} s")
    outcomes = summarize(labels, freqs)
    for o in outcomes:
        print(
            f"  {o['label']:40s} {o['count']:5d}  share={o['share']:.4f} "
            f"+- {o['se']:.4f}  {o['mean_frequencies']}"
        )
    n_sync = sum(x == "sync" for x in labels)
    p = n_sync / n

    conv = {}
    if tcheck in res:
        lab_tc = res[tcheck]["labels"]
        changed_t = [i for i in range(n) if lab_tc[i] != labels[i]]
        sync_tc = sum(x == "sync" for x in lab_tc)
        print(
            f"t={tcheck:g} vs t={t_end:g}: {len(changed_t)} labels differ; "
            f"sync at t={tcheck:g}: {sync_tc}"
        )
        conv["t_check"] = dict(
            t_compare=tcheck,
            t_end=t_end,
            n_label_changes=len(changed_t),
            sync_count_at_t_compare=sync_tc,
            changed_indices=changed_t[:50],
            changed_detail=[
                dict(i=i, t_compare=lab_tc[i], t_end=labels[i]) for i in changed_t[:50]
            ],
            outcomes_at_t_compare=summarize(lab_tc, res[tcheck]["freqs"]),
        )

    # residual distances for sync trials at the end (how settled they are)
    y_end = res[t_end]["y"]
    sm = np.array([x == "sync" for x in labels])
    max_om_sync = float(np.abs(y_end[sm, N:]).max()) if sm.any() else None

    all_labels = {args.dt: labels}
    if args.convergence:
        m = args.conv_n or n
        conv["dt_checks"] = []
        for dt2 in args.conv_dts:
            res2, wall2 = run(theta_star, y0[:m], dt2, t_end)
            lab2 = res2[t_end]["labels"]
            all_labels[dt2] = lab2
            changed_dt = [i for i in range(m) if lab2[i] != labels[i]]
            print(
                f"dt={dt2} rerun on first {m}: {wall2:.1f} s, "
                f"{len(changed_dt)} labels differ from dt={args.dt}"
            )
            for o in summarize(lab2, res2[t_end]["freqs"]):
                print(f"    {o['label']:40s} {o['count']:5d}")
            conv["dt_checks"].append(
                dict(
                    dt_compare=dt2,
                    n_trials=m,
                    t_end=t_end,
                    n_label_changes_vs_main=len(changed_dt),
                    changed_indices=changed_dt[:50],
                    changed_detail=[
                        dict(i=i, label_dt_main=labels[i], label_dt_compare=lab2[i])
                        for i in changed_dt[:50]
                    ],
                    sync_count=sum(x == "sync" for x in lab2),
                    sync_count_dt_main_same_trials=sum(x == "sync" for x in labels[:m]),
                    outcomes=summarize(lab2, res2[t_end]["freqs"]),
                    wall_s=wall2,
                )
            )
        dts = list(all_labels)
        pair = {}
        for ii in range(len(dts)):
            for jj in range(ii + 1, len(dts)):
                la, lb = all_labels[dts[ii]], all_labels[dts[jj]]
                pair[f"dt={dts[ii]} vs dt={dts[jj]}"] = sum(la[i] != lb[i] for i in range(m))
        conv["pairwise_label_changes"] = pair
        print("pairwise label changes:", pair)

    if args.ivp_check:
        # independent integrator: scipy DOP853, tight tolerances, on a subset:
        # every trial whose label differs between step sizes, every trial of a rare
        # outcome (< 20 trials), and a random sample.
        m = args.conv_n or n if args.convergence else n
        sel = set()
        for lab_d in all_labels.values():
            sel |= {i for i in range(min(m, len(lab_d))) if lab_d[i] != labels[i]}
        cnt = Counter(labels)
        sel |= {i for i, x in enumerate(labels) if cnt[x] < 20}
        sel |= set(np.random.default_rng(1).choice(n, size=args.ivp_sample, replace=False).tolist())
        sel = sorted(sel)
        msel = len(sel)
        W = FREQ_WINDOW
        t_eval = [t_end - W, t_end - W / 2, t_end]

        def f_ivp(t, yflat):
            return rhs(yflat.reshape(2 * N, msel)).ravel()

        t0 = time.time()
        sol = solve_ivp(
            f_ivp,
            (0.0, t_end),
            np.ascontiguousarray(y0[sel].T).ravel(),
            method="DOP853",
            rtol=args.ivp_tol,
            atol=args.ivp_tol,
            t_eval=t_eval,
        )
        wall_ivp = time.time() - t0
        Ys = [sol.y[:, k].reshape(2 * N, msel).T for k in range(3)]
        lab_ivp, fr_ivp, _ = classify(Ys[2], Ys[0], Ys[1], theta_star, W)
        detail = []
        for k, i in enumerate(sel):
            row = dict(i=i, dop853=lab_ivp[k], freqs_dop853=np.round(fr_ivp[k], 4).tolist())
            for d_, lab_d in all_labels.items():
                if i < len(lab_d):
                    row[f"rk4_dt={d_}"] = lab_d[i]
            detail.append(row)
        agree = {
            f"rk4_dt={d_}": sum(lab_d[i] == lab_ivp[k] for k, i in enumerate(sel) if i < len(lab_d))
            for d_, lab_d in all_labels.items()
        }
        print(
            f"DOP853 check on {msel} trials ({wall_ivp:.1f} s, status {sol.status}): "
            f"agreement {agree}"
        )
        for row in detail:
            if any(v != row["dop853"] for kk, v in row.items() if kk.startswith("rk4")):
                print("   disagreement:", row)
        conv["dop853_check"] = dict(
            method="scipy solve_ivp DOP853 (all selected trials as one system)",
            rtol=args.ivp_tol,
            atol=args.ivp_tol,
            n_trials=msel,
            selection="label changes across dt + all trials of outcomes with <20 "
            f"trials + random sample of {args.ivp_sample} (rng seed 1)",
            agreement_counts=agree,
            wall_s=wall_ivp,
            status=int(sol.status),
            detail=detail,
        )

    out = dict(
        description="Single-node basin stability of node 0, 4-node second-order Kuramoto grid; "
        "independent numpy/scipy brute-force reference (own vectorised RK4).",
        parameters=dict(
            N=N,
            P=P.tolist(),
            alpha=ALPHA,
            K=K,
            edges=EDGES,
            adjacency=A.tolist(),
            perturbed_node=PERTURBED_NODE,
            theta_perturbation_range=list(THETA_RANGE),
            omega_range=list(OMEGA_RANGE),
            sampling="rng=np.random.default_rng(seed); dtheta=rng.uniform(-pi,pi,n); "
            "omega0=rng.uniform(-10,10,n) (drawn in that order, full vectors)",
        ),
        theta_star=theta_star.tolist(),
        theta_star_residual_max=float(resid),
        eigenvalues_at_sync=[[float(e.real), float(e.imag)] for e in ev],
        rhs_selftest_max_abs_diff=rhs_err,
        eigenvalues_note=f"{n_zero} zero eigenvalue(s) (|ev|<1e-9); all others Re<0: {stable}",
        n=n,
        seed=SEED,
        dt=args.dt,
        t_end=t_end,
        integrator="classic RK4, fixed step",
        sync_criterion=(
            f"max|omega_i(t_end)| < {SYNC_OMEGA_TOL} and "
            f"|wrap(theta_i-theta_0) - (theta*_i-theta*_0)| < {SYNC_PHASE_TOL}"
        ),
        other_criterion=(
            f"mean frequency over last {FREQ_WINDOW:g} t.u. = "
            f"(theta(t_end)-theta(t_end-{FREQ_WINDOW:g}))/{FREQ_WINDOW:g}; "
            "'rot:' labels = mean freqs of nodes 0..3 rounded to 0.1, requires the two "
            "half-window means to agree within 1e-2; otherwise 'unclassified'"
        ),
        sync_count=n_sync,
        sync_share=p,
        sync_se=float(np.sqrt(p * (1 - p) / n)),
        max_abs_omega_sync_trials_at_t_end=max_om_sync,
        outcomes=outcomes,
        n_unclassified=sum(x == "unclassified" for x in labels),
        convergence=conv,
        wall_s_main=wall,
    )
    with open(args.out, "w") as fh:
        json.dump(out, fh, indent=2)
    print("wrote", args.out)


if __name__ == "__main__":
    main()
