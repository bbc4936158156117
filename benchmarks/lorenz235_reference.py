#!/usr/bin/env python
"""Independent brute-force reference: lifetime of transient chaos in the Lorenz
system at r = 23.5 (below the attractor-merging / boundary crisis r_c ~ 24.06,
where the chaotic set is a chaotic saddle and C+- are stable foci).

numpy only, self-contained.

    x' = sigma (y - x),  y' = x (r - z) - y,  z' = x y - b z
    sigma = 10, r = 23.5, b = 8/3

Method
------
* n = 2000 initial conditions, numpy.random.default_rng(235):
  x = U(-20,20), y = U(-20,20), z = U(0,40)  (drawn as three successive
  rng.uniform calls of size n, in that order).
* Classic RK4, fixed dt, all trials integrated side by side (vectorised);
  escaped trials are removed from the working arrays as they are confirmed.
* Escape time T of a trial: the first time after which the state stays within
  Euclidean distance R = 1.0 of C+ or C-.  Operationally: we record the time of
  the most recent outside->inside transition (step index * dt; 0 if the trial
  starts inside); a trial is confirmed escaped once it has stayed inside
  continuously for HOLD time units, and T = that last entry time.  If it leaves
  the ball before HOLD has elapsed, the entry is discarded and the trial goes on.
* Verification: every confirmed-escaped trial is integrated VERIFY = 100 more
  time units from its state at confirmation, checking it never leaves the ball.
* Trials still not escaped at t_end = 40000 are right-censored.
* Convergence: the first 500 trials are rerun at dt = dt/2.
"""

import json
import time

import numpy as np

SIGMA = 10.0
R = 23.5
B = 8.0 / 3.0
A = np.sqrt(B * (R - 1.0))  # C+- = (+-A, +-A, R-1)
ZC = R - 1.0
RADIUS = 1.0
HOLD = 20.0
VERIFY = 100.0
T_END = 40000.0
SEED = 235
N = 2000
N_CONV = 500


def rhs(x, y, z):
    return SIGMA * (y - x), x * (R - z) - y, x * y - B * z


def rk4_step(x, y, z, dt):
    h2 = 0.5 * dt
    k1x, k1y, k1z = rhs(x, y, z)
    k2x, k2y, k2z = rhs(x + h2 * k1x, y + h2 * k1y, z + h2 * k1z)
    k3x, k3y, k3z = rhs(x + h2 * k2x, y + h2 * k2y, z + h2 * k2z)
    k4x, k4y, k4z = rhs(x + dt * k3x, y + dt * k3y, z + dt * k3z)
    h6 = dt / 6.0
    return (
        x + h6 * (k1x + 2.0 * (k2x + k3x) + k4x),
        y + h6 * (k1y + 2.0 * (k2y + k3y) + k4y),
        z + h6 * (k1z + 2.0 * (k2z + k3z) + k4z),
    )


def dist2_nearest(x, y, z):
    """Squared distance to the nearer of C+ and C-."""
    return x * x + y * y + 2.0 * A * A - 2.0 * A * np.abs(x + y) + (z - ZC) ** 2


def initial_conditions(n=N, seed=SEED):
    rng = np.random.default_rng(seed=seed)
    x = rng.uniform(-20.0, 20.0, n)
    y = rng.uniform(-20.0, 20.0, n)
    z = rng.uniform(0.0, 40.0, n)
    return x, y, z


def simulate(x0, y0, z0, dt, t_end=T_END, hold=HOLD, compress_every=200, verbose=True):
    n = len(x0)
    x, y, z = x0.copy(), y0.copy(), z0.copy()
    idx = np.arange(n)
    r2 = RADIUS * RADIUS
    inside = dist2_nearest(x, y, z) < r2
    entry = np.where(inside, 0, -1).astype(np.int64)  # step of last entry
    T = np.full(n, np.nan)
    censored = np.zeros(n, bool)
    fx, fy, fz = np.full(n, np.nan), np.full(n, np.nan), np.full(n, np.nan)
    n_reentries = 0  # times a trial left the ball within HOLD of entry
    max_dwell_steps = 0  # longest stay inside the ball that ended in an exit
    hold_steps = int(round(hold / dt))
    n_steps = int(round(t_end / dt))
    t0 = time.time()
    step = 0
    while step < n_steps and len(idx) > 0:
        nblk = min(compress_every, n_steps - step)
        for _ in range(nblk):
            x, y, z = rk4_step(x, y, z, dt)
            step += 1
            now_in = dist2_nearest(x, y, z) < r2
            ent = now_in & ~inside
            if ent.any():
                entry[ent] = step
            left = inside & ~now_in
            if left.any():
                n_reentries += int(left.sum())
                max_dwell_steps = max(max_dwell_steps, int((step - entry[left]).max()))
                entry[left] = -1
            inside = now_in
        done = inside & (entry >= 0) & (step - entry >= hold_steps)
        if done.any():
            g = idx[done]
            T[g] = entry[done] * dt
            fx[g], fy[g], fz[g] = x[done], y[done], z[done]
            keep = ~done
            idx, x, y, z = idx[keep], x[keep], y[keep], z[keep]
            inside, entry = inside[keep], entry[keep]
        if verbose and step % 100000 == 0:
            print(
                f"  dt={dt} t={step * dt:.0f} alive={len(idx)} wall={time.time() - t0:.1f}s",
                flush=True,
            )
    censored[idx] = True
    T[idx] = step * dt  # censoring time
    if verbose:
        print(
            f"  dt={dt} finished at t={step * dt:.1f}, censored={len(idx)}, "
            f"wall={time.time() - t0:.1f}s",
            flush=True,
        )
    return dict(
        T=T,
        censored=censored,
        final=(fx, fy, fz),
        n_exits_within_hold=n_reentries,
        max_dwell_before_exit=max_dwell_steps * dt,
        t_stop=step * dt,
    )


def verify(final, dt, duration=VERIFY):
    fx, fy, fz = final
    ok = ~np.isnan(fx)
    x, y, z = fx[ok].copy(), fy[ok].copy(), fz[ok].copy()
    r2 = RADIUS * RADIUS
    maxd2 = dist2_nearest(x, y, z)
    for _ in range(int(round(duration / dt))):
        x, y, z = rk4_step(x, y, z, dt)
        np.maximum(maxd2, dist2_nearest(x, y, z), out=maxd2)
    return dict(
        n_checked=int(ok.sum()),
        n_left_ball=int((maxd2 >= r2).sum()),
        max_distance=float(np.sqrt(maxd2.max())),
        final_mean_distance=float(np.sqrt(dist2_nearest(x, y, z)).mean()),
    )


def stats(res):
    T, cens = res["T"], res["censored"]
    n = len(T)
    esc = ~cens
    out = {}
    out["n"] = int(n)
    out["n_censored"] = int(cens.sum())
    q = (
        np.percentile(T[esc], [10, 25, 50, 75, 90])
        if esc.all()
        else np.percentile(T, [10, 25, 50, 75, 90])
    )  # censored ones sit at the top
    out["quantiles_10_25_50_75_90"] = [float(v) for v in q]
    out["mean_T"] = float(T.mean())
    out["se_mean_T"] = float(T.std(ddof=1) / np.sqrt(n))
    # censored-aware estimate of the mean (exponential MLE: total time / escapes)
    out["mean_T_total_time_over_escapes"] = float(T.sum() / esc.sum())
    out["fraction_T_lt_50"] = float(np.mean(esc & (T < 50.0)))
    out["n_T_lt_50"] = int(np.sum(esc & (T < 50.0)))
    long_ = T > 50.0
    TL = T[long_]
    nl = int(long_.sum())
    out["n_T_gt_50"] = nl
    out["mean_T_given_T_gt_50"] = float(TL.mean())
    out["se_mean_T_given_T_gt_50"] = float(TL.std(ddof=1) / np.sqrt(nl))
    out["mean_T_given_T_gt_50_total_time_over_escapes"] = float(TL.sum() / (esc & long_).sum())
    ex = TL - 50.0
    out["mean_excess_T_minus_50_given_T_gt_50"] = float(ex.mean())
    out["se_mean_excess"] = float(ex.std(ddof=1) / np.sqrt(nl))
    out["std_T_given_T_gt_50"] = float(TL.std(ddof=1))
    surv_t = [100, 200, 500, 1000, 2000, 4000, 5000, 10000, 20000]
    out["survivors_at"] = {str(t): int(np.sum(T > t)) for t in surv_t}
    S = out["survivors_at"]

    def ratio(a, b):
        return float(S[a] / S[b]) if S[b] > 0 else None

    out["ratio_S2000_over_S1000"] = ratio("2000", "1000")
    out["ratio_S4000_over_S2000"] = ratio("4000", "2000")
    out["ratio_S1000_over_S500"] = ratio("1000", "500")
    # exponential expectation for those ratios using tau = mean excess
    tau = out["mean_excess_T_minus_50_given_T_gt_50"]
    out["exp_expected_ratio_per_1000"] = float(np.exp(-1000.0 / tau))
    out["exp_expected_ratio_per_2000"] = float(np.exp(-2000.0 / tau))
    # log-survival slope fit over the T>50 population (Kaplan-Meier-free:
    # all trials observed), fit log S(t) on t in [100, t where S>=20]
    ts = np.sort(TL)
    Ssurv = nl - np.arange(nl)  # survivors just before each escape
    m = (ts > 100.0) & (Ssurv >= 20)
    if m.sum() > 10:
        slope, icpt = np.polyfit(ts[m], np.log(Ssurv[m]), 1)
        out["fit_tau_from_log_survival"] = float(-1.0 / slope)
    # coefficient of variation (1 for exponential)
    out["cv_excess"] = float(ex.std(ddof=1) / ex.mean())
    # KS distance of excess vs exponential with fitted mean
    e = np.sort(ex)
    F = 1.0 - np.exp(-e / tau)
    i = np.arange(1, nl + 1)
    out["ks_D_excess_vs_exponential"] = float(max(np.max(i / nl - F), np.max(F - (i - 1) / nl)))
    out["ks_D_5pct_critical_approx"] = float(1.36 / np.sqrt(nl))
    # asymptotic escape rate: exponential MLE of the excess beyond t0
    out["tail_exponential_fits"] = {}
    for t0 in (200.0, 500.0, 1000.0, 2000.0):
        mt = T > t0
        k = int(mt.sum())
        if k < 20:
            continue
        ext = T[mt] - t0
        tau_t = ext.sum() / (esc & mt).sum()
        e = np.sort(ext)
        F = 1.0 - np.exp(-e / tau_t)
        i = np.arange(1, k + 1)
        D = float(max(np.max(i / k - F), np.max(F - (i - 1) / k)))
        out["tail_exponential_fits"][str(int(t0))] = dict(
            n=k,
            tau=float(tau_t),
            se_tau=float(tau_t / np.sqrt(k)),
            cv=float(ext.std(ddof=1) / ext.mean()),
            ks_D=D,
            ks_D_5pct_critical_approx=float(1.36 / np.sqrt(k)),
        )
    return out


def main():
    dt = 0.01
    x0, y0, z0 = initial_conditions()
    t0 = time.time()
    print("main run dt=0.01", flush=True)
    res = simulate(x0, y0, z0, dt)
    s_main = stats(res)
    v_main = verify(res["final"], dt)
    s_main["n_exits_within_hold"] = res["n_exits_within_hold"]
    s_main["max_dwell_before_exit"] = res["max_dwell_before_exit"]
    s_main["verification_100tu"] = v_main
    print(json.dumps(s_main, indent=1), flush=True)

    print("convergence run dt=0.005 on first 500", flush=True)
    res2 = simulate(x0[:N_CONV], y0[:N_CONV], z0[:N_CONV], dt / 2)
    s_half = stats(res2)
    v_half = verify(res2["final"], dt / 2)
    s_half["n_exits_within_hold"] = res2["n_exits_within_hold"]
    s_half["max_dwell_before_exit"] = res2["max_dwell_before_exit"]
    s_half["verification_100tu"] = v_half
    s_first500 = stats(dict(T=res["T"][:N_CONV], censored=res["censored"][:N_CONV]))
    dT = res2["T"] - res["T"][:N_CONV]
    comp = dict(
        n_identical_within_0p1=int(np.sum(np.abs(dT) < 0.1)),
        n_identical_T_lt_50_both=int(np.sum((res2["T"] < 50) & (res["T"][:N_CONV] < 50))),
        frac_T_lt_50_dt01=float(np.mean(res["T"][:N_CONV] < 50)),
        frac_T_lt_50_dt005=float(np.mean(res2["T"] < 50)),
    )
    print(json.dumps(dict(half=s_half, first500_dt01=s_first500, comp=comp), indent=1), flush=True)

    out = dict(
        description="Brute-force reference: transient-chaos lifetime, Lorenz "
        "r=23.5 (chaotic saddle below crisis r_c~24.06)",
        system=dict(sigma=SIGMA, r=R, b=B, C_plus=[A, A, ZC], C_minus=[-A, -A, ZC]),
        method=dict(
            integrator="classic RK4, fixed step, vectorised over trials (numpy)",
            dt=dt,
            dt_convergence=dt / 2,
            t_end=T_END,
            initial_conditions="numpy.random.default_rng(seed=235); x=uniform(-20,20,n), "
            "y=uniform(-20,20,n), z=uniform(0,40,n) drawn in that order",
            seed=SEED,
            n=N,
            n_convergence=N_CONV,
            escape_definition="T = last outside->inside entry time (step*dt) into the "
            "ball |state - C+-| < 1.0 after which the trial stays "
            "inside; confirmed once inside continuously for HOLD "
            "time units, then verified by integrating VERIFY more",
            ball_radius=RADIUS,
            hold=HOLD,
            verify=VERIFY,
            censoring="trials not escaped at t_end get T=t_end; mean "
            "also given as total time / number of escapes",
        ),
        main_dt_0p01=s_main,
        first500_dt_0p01=s_first500,
        first500_dt_0p005=s_half,
        dt_comparison_first500=comp,
        escape_times_dt_0p01=[float(v) for v in res["T"]],
        escape_times_first500_dt_0p005=[float(v) for v in res2["T"]],
        wall_seconds=time.time() - t0,
    )
    with open("/work/refs/lorenz235/lorenz235_reference.json", "w") as f:
        json.dump(out, f, indent=1)
    print("wall", time.time() - t0)


if __name__ == "__main__":
    main()
