#!/usr/bin/env python
"""Independent brute-force reference: lifetime of transient chaos in the Lorenz
system at r = 23.9 (below the crisis r_c ~ 24.06), sigma = 10, b = 8/3.

numpy only.  Vectorised classic RK4 over all trials; trials that have escaped
are dropped from the arrays.

Escape time of a trial = the first time t after which the state stays within
Euclidean distance R_BALL = 1.0 of C+ or C- (i.e. the time of the *last* entry
into the ball).  Operationally: a trial is declared escaped once it has been
inside a ball continuously for T_CONFIRM = 100 time units; its escape time is
the time of that (final) entry.  Exits from the ball after an entry are counted
and their dwell times recorded, so the "does not leave again" property is
verified directly (and extra long-time checks are done on some escaped trials).

Usage:
    python lorenz239_reference.py            # full run (both parts in parallel, ~7.5 min
                                             # on 2 cores), writes the JSON
    python lorenz239_reference.py part main  # only the n=2000 dt=0.01 run (npz)
    python lorenz239_reference.py part conv  # only the 500-trial dt=0.005 run (npz)
    python lorenz239_reference.py combine    # combine the two npz parts -> JSON
"""

import json
import sys
import time

import numpy as np

SIGMA, R, B = 10.0, 23.9, 8.0 / 3.0
CF = np.sqrt(B * (R - 1.0))
CP = np.array([CF, CF, R - 1.0])
CM = np.array([-CF, -CF, R - 1.0])
R_BALL = 1.0
T_CONFIRM = 100.0
T_MAX = 20000.0
N = 2000
N_CONV = 500
SEED = 239
DT = 0.01
DT_CONV = 0.005
T0_TAIL = 100.0
SURV_TIMES = [50.0, 100.0, 500.0, 1000.0, 2000.0, 5000.0, 10000.0, 20000.0]
HERE = "/work/refs/lorenz239"


def initial_conditions(n=N, seed=SEED):
    rng = np.random.default_rng(seed=seed)
    x = rng.uniform(-20.0, 20.0, n)
    y = rng.uniform(-20.0, 20.0, n)
    z = rng.uniform(0.0, 40.0, n)
    return x, y, z


def rhs(x, y, z):
    return SIGMA * (y - x), x * (R - z) - y, x * y - B * z


def rk4_step(x, y, z, h):
    k1x, k1y, k1z = rhs(x, y, z)
    hh = 0.5 * h
    k2x, k2y, k2z = rhs(x + hh * k1x, y + hh * k1y, z + hh * k1z)
    k3x, k3y, k3z = rhs(x + hh * k2x, y + hh * k2y, z + hh * k2z)
    k4x, k4y, k4z = rhs(x + h * k3x, y + h * k3y, z + h * k3z)
    h6 = h / 6.0
    return (
        x + h6 * (k1x + 2.0 * (k2x + k3x) + k4x),
        y + h6 * (k1y + 2.0 * (k2y + k3y) + k4y),
        z + h6 * (k1z + 2.0 * (k2z + k3z) + k4z),
    )


def ball_state(x, y, z):
    """Return (inside, which) with which = +1 for C+, -1 for C-, 0 none."""
    dzc = z - (R - 1.0)
    dz2 = dzc * dzc
    dp = (x - CF) ** 2 + (y - CF) ** 2 + dz2
    dm = (x + CF) ** 2 + (y + CF) ** 2 + dz2
    r2 = R_BALL * R_BALL
    inp = dp < r2
    inm = dm < r2
    which = np.where(inp, 1, np.where(inm, -1, 0))
    return inp | inm, which


def run(x, y, z, dt, t_max=T_MAX, label="", n_keep_states=20, verbose=True):
    """Integrate all trials; return per-trial escape time (nan = censored at t_max),
    fixed point (+1/-1, 0 censored), and verification statistics."""
    n = x.size
    steps_max = int(round(t_max / dt))
    confirm_steps = int(round(T_CONFIRM / dt))
    check_every = max(1, int(round(1.0 / dt)))  # confirm/drop once per time unit

    idx = np.arange(n)
    x, y, z = x.copy(), y.copy(), z.copy()
    esc_step = np.full(n, -1, dtype=np.int64)
    esc_fp = np.zeros(n, dtype=np.int64)
    conf_state = {}  # trial -> state at confirmation (for long-time checks)

    inside, which = ball_state(x, y, z)
    entry_step = np.where(inside, 0, -1).astype(np.int64)
    entry_fp = which.copy()

    n_exits = 0
    trials_with_exit = np.zeros(n, dtype=bool)
    max_dwell_before_exit = 0.0
    exit_dwells = []

    t_wall = time.time()
    step = 0
    last_report = 0
    while idx.size > 0:
        step += 1
        x, y, z = rk4_step(x, y, z, dt)
        new_inside, which = ball_state(x, y, z)
        if step > steps_max:
            # beyond t_max only trials that entered before t_max may still be confirmed
            pass
        entered = new_inside & ~inside
        if entered.any():
            entry_step[entered] = step
            entry_fp[entered] = which[entered]
        left = inside & ~new_inside
        if left.any():
            dw = (step - entry_step[left]) * dt
            n_exits += int(left.sum())
            trials_with_exit[idx[left]] = True
            max_dwell_before_exit = max(max_dwell_before_exit, float(dw.max()))
            exit_dwells.extend(dw.tolist())
            entry_step[left] = -1
        inside = new_inside

        if step % check_every == 0 or step == steps_max:
            conf = inside & (step - entry_step >= confirm_steps)
            if step >= steps_max:
                # censor everything that had not entered (for its final stay) by t_max
                drop_cens = ~inside | (entry_step > steps_max)
            else:
                drop_cens = np.zeros(idx.size, dtype=bool)
            drop = conf | drop_cens
            if conf.any():
                gi = idx[conf]
                esc_step[gi] = entry_step[conf]
                esc_fp[gi] = entry_fp[conf]
                for k in np.nonzero(conf)[0]:
                    if len(conf_state) < n_keep_states:
                        conf_state[int(idx[k])] = (
                            float(x[k]),
                            float(y[k]),
                            float(z[k]),
                            int(entry_fp[k]),
                            step,
                        )
            if drop.any():
                keep = ~drop
                idx, x, y, z = idx[keep], x[keep], y[keep], z[keep]
                inside, entry_step, entry_fp = inside[keep], entry_step[keep], entry_fp[keep]
            if verbose and (step - last_report) * dt >= 1000.0:
                last_report = step
                print(
                    f"[{label}] t={step * dt:8.1f} active={idx.size:5d} "
                    f"wall={time.time() - t_wall:7.1f}s",
                    flush=True,
                )
    esc_t = np.where(esc_step >= 0, esc_step * dt, np.nan)
    return dict(
        esc_t=esc_t,
        esc_fp=esc_fp,
        n_exits=n_exits,
        n_trials_with_exit=int(trials_with_exit.sum()),
        max_dwell_before_exit=max_dwell_before_exit,
        exit_dwells=np.array(exit_dwells),
        conf_state=conf_state,
        wall_s=time.time() - t_wall,
        last_step=step,
    )


def long_time_check(conf_state, dt, t_extra=1000.0):
    """Continue some escaped trials for t_extra more time units; check they stay
    in the ball of their fixed point and approach it."""
    if not conf_state:
        return {}
    keys = sorted(conf_state)
    st = np.array([conf_state[k][:3] for k in keys]).T
    fp = np.array([conf_state[k][3] for k in keys])
    x, y, z = st[0].copy(), st[1].copy(), st[2].copy()
    c = np.where(fp[None, :] > 0, CP[:, None], CM[:, None])
    maxd = np.sqrt((x - c[0]) ** 2 + (y - c[1]) ** 2 + (z - c[2]) ** 2)
    for _ in range(int(round(t_extra / dt))):
        x, y, z = rk4_step(x, y, z, dt)
        d = np.sqrt((x - c[0]) ** 2 + (y - c[1]) ** 2 + (z - c[2]) ** 2)
        maxd = np.maximum(maxd, d)
    return dict(
        n_checked=len(keys),
        t_extra=t_extra,
        max_distance_during=float(maxd.max()),
        final_distance_max=float(d.max()),
        final_distance_median=float(np.median(d)),
        all_stayed_inside=bool((maxd < R_BALL).all()),
    )


def stats(esc_t, t_max=T_MAX, t0=T0_TAIL):
    n = esc_t.size
    escaped = ~np.isnan(esc_t)
    n_cens = int((~escaped).sum())
    T_obs = np.where(escaped, esc_t, t_max)  # censored at t_max
    out = dict(n=n, n_escaped=int(escaped.sum()), n_censored=n_cens)
    # quantiles of the empirical distribution (censored treated as +inf)
    Tq = np.where(escaped, esc_t, np.inf)
    qs = {}
    for q in (10, 25, 50, 75, 90):
        v = np.quantile(Tq, q / 100.0, method="inverted_cdf")
        qs[f"q{q}"] = float(v) if np.isfinite(v) else None
    out["quantiles"] = qs
    Te = esc_t[escaped]
    out["mean_escape_time"] = float(Te.mean()) if n_cens == 0 else None
    out["mean_escape_time_se"] = float(Te.std(ddof=1) / np.sqrt(Te.size)) if n_cens == 0 else None
    out["mean_escape_time_censored_at_tmax_lower_bound"] = float(T_obs.mean())
    out["std_escape_time"] = float(T_obs.std(ddof=1))
    out["min_escape_time"] = float(Te.min()) if Te.size else None
    out["max_escape_time"] = float(Te.max()) if Te.size else None
    # still on the chaotic set at t: not escaped by t (censored trials count at t <= t_max)
    out["survivors_at"] = {
        f"{t:g}": int(((escaped & (esc_t > t)) | (~escaped & (t <= t_max))).sum())
        for t in SURV_TIMES
    }
    # restricted mean E[min(T, t_max)] (well defined under censoring) and its SE
    out["restricted_mean_min_T_tmax"] = float(T_obs.mean())
    out["restricted_mean_min_T_tmax_se"] = float(T_obs.std(ddof=1) / np.sqrt(n))
    out["fraction_escape_before_50"] = float((escaped & (esc_t < 50.0)).sum() / n)
    # exponential tail MLE with censoring
    sel = T_obs > t0
    exposure = float((T_obs[sel] - t0).sum())
    n_ev = int((sel & escaped).sum())
    tau = exposure / n_ev if n_ev else None
    out["tail"] = dict(
        t0=t0,
        n_beyond_t0=int(sel.sum()),
        n_escapes_beyond_t0=n_ev,
        total_time_after_t0=exposure,
        tau_mle=tau,
        tau_se=(tau / np.sqrt(n_ev)) if n_ev else None,
    )
    # model-based mean escape time: empirical part up to t0 + exponential tail beyond t0
    #   E[T] = E[min(T, t0)] + S(t0) * tau ;  SE ~ S(t0) * tau_se (tail term dominates)
    if n_ev:
        s_t0 = float(sel.mean())
        out["mean_escape_time_model"] = dict(
            t0=t0,
            E_min_T_t0=float(np.minimum(T_obs, t0).mean()),
            S_t0=s_t0,
            mean=float(np.minimum(T_obs, t0).mean() + s_t0 * tau),
            se=float(np.hypot(s_t0 * tau / np.sqrt(n_ev), tau * np.sqrt(s_t0 * (1 - s_t0) / n))),
        )
    # tail fits from other t0 as a consistency check of exponentiality
    chk = {}
    for t0c in (300.0, 500.0, 1000.0, 2000.0, 5000.0):
        sel2 = T_obs > t0c
        n2 = int((sel2 & escaped).sum())
        e2 = float((T_obs[sel2] - t0c).sum())
        chk[f"{t0c:g}"] = dict(
            n_beyond=int(sel2.sum()),
            n_escapes=n2,
            tau_mle=e2 / n2 if n2 else None,
            tau_se=(e2 / n2 / np.sqrt(n2)) if n2 else None,
        )
    out["tail_other_t0_check"] = chk
    # escape rate in windows (escapes per unit exposure), piecewise-exponential
    edges = [0, 50, 100, 300, 1000, 2000, 5000, 10000, 20000]
    win = []
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        expo = float(np.clip(T_obs - a, 0, b - a).sum())
        nev = int((escaped & (esc_t > a) & (esc_t <= b)).sum())
        win.append(
            dict(
                window=[a, b],
                n_escapes=nev,
                exposure=expo,
                inverse_rate=(expo / nev) if nev else None,
            )
        )
    out["escape_rate_windows"] = win
    return out


def do_part(which):
    x, y, z = initial_conditions()
    if which == "main":
        res = run(x, y, z, DT, label="main dt=0.01")
    else:
        res = run(x[:N_CONV], y[:N_CONV], z[:N_CONV], DT_CONV, label="conv dt=0.005")
    dt = DT if which == "main" else DT_CONV
    ltc = long_time_check(res["conf_state"], dt)
    np.savez(
        f"{HERE}/part_{which}.npz",
        esc_t=res["esc_t"],
        esc_fp=res["esc_fp"],
        exit_dwells=res["exit_dwells"],
        meta=json.dumps(
            dict(
                n_exits=res["n_exits"],
                n_trials_with_exit=res["n_trials_with_exit"],
                max_dwell_before_exit=res["max_dwell_before_exit"],
                wall_s=res["wall_s"],
                long_time_check=ltc,
            )
        ),
    )
    print(f"[{which}] done in {res['wall_s']:.1f}s", flush=True)


def combine():
    out = dict(
        system="Lorenz: x'=10(y-x), y'=x(r-z)-y, z'=xy-(8/3)z",
        params=dict(sigma=SIGMA, r=R, b=B),
        fixed_points=dict(C_plus=CP.tolist(), C_minus=CM.tolist()),
        method=(
            "vectorised classic RK4 (numpy), fixed step; escape time = time of the last "
            "entry into the Euclidean ball of radius 1.0 around C+ or C- "
            "(sampled at every step); escape declared once inside continuously for "
            f"{T_CONFIRM} time units; escaped trials dropped; trials not inside their final "
            f"stay by t_max={T_MAX} are censored at t_max"
        ),
        seed=SEED,
        rng="numpy.random.default_rng(seed=239); x,y,z drawn in that order, "
        "each as rng.uniform(lo,hi,n)",
        ic_box=dict(x=[-20, 20], y=[-20, 20], z=[0, 40]),
        ball_radius=R_BALL,
        confirm_time=T_CONFIRM,
        t_max=T_MAX,
    )
    for which, dt, _n in (("main", DT, N), ("conv", DT_CONV, N_CONV)):
        d = np.load(f"{HERE}/part_{which}.npz")
        meta = json.loads(str(d["meta"]))
        esc_t, esc_fp = d["esc_t"], d["esc_fp"]
        s = stats(esc_t)
        s["dt"] = dt
        s["n_to_C_plus"] = int((esc_fp == 1).sum())
        s["n_to_C_minus"] = int((esc_fp == -1).sum())
        ed = d["exit_dwells"]
        s["ball_verification"] = dict(
            n_exits_after_entry=meta["n_exits"],
            n_trials_with_an_exit=meta["n_trials_with_exit"],
            max_dwell_inside_before_an_exit=meta["max_dwell_before_exit"],
            exit_dwell_quantiles_50_99=(np.quantile(ed, [0.5, 0.99]).tolist() if ed.size else None),
            note=(
                "every escaped trial stayed inside continuously for >= confirm_time; "
                "dwells before exits are the short chaotic visits/passes through the ball"
            ),
            long_time_check_after_confirmation=meta["long_time_check"],
        )
        s["wall_s"] = meta["wall_s"]
        key = "main_n2000_dt0.01" if which == "main" else "convergence_first500_dt0.005"
        out[key] = s
    # same first-500 subset at dt=0.01 for a paired comparison
    d = np.load(f"{HERE}/part_main.npz")
    s500 = stats(d["esc_t"][:N_CONV])
    out["convergence_first500_dt0.01"] = dict(
        mean_escape_time=s500["mean_escape_time"],
        mean_escape_time_se=s500["mean_escape_time_se"],
        restricted_mean_min_T_tmax=s500["restricted_mean_min_T_tmax"],
        restricted_mean_min_T_tmax_se=s500["restricted_mean_min_T_tmax_se"],
        mean_escape_time_model=s500.get("mean_escape_time_model"),
        n_escaped=s500["n_escaped"],
        n_censored=s500["n_censored"],
        tail_other_t0_check=s500["tail_other_t0_check"],
        quantiles=s500["quantiles"],
        tail=s500["tail"],
        survivors_at=s500["survivors_at"],
        fraction_escape_before_50=s500["fraction_escape_before_50"],
    )
    dc = np.load(f"{HERE}/part_conv.npz")
    a, b = d["esc_t"][:N_CONV], dc["esc_t"]
    both = ~np.isnan(a) & ~np.isnan(b)
    out["convergence_paired"] = dict(
        n_same_escape_time_within_1=int((np.abs(a - b)[both] < 1.0).sum()),
        n_same_fixed_point=int((d["esc_fp"][:N_CONV] == dc["esc_fp"]).sum()),
        note=(
            "individual trajectories decorrelate after a few Lyapunov times, so only "
            "short transients agree trial by trial; the mean is a statistical quantity"
        ),
    )
    with open(f"{HERE}/lorenz239_reference.json", "w") as f:
        json.dump(out, f, indent=2)
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    if len(sys.argv) >= 3 and sys.argv[1] == "part":
        do_part(sys.argv[2])
    elif len(sys.argv) >= 2 and sys.argv[1] == "combine":
        combine()
    else:
        # run the two integrations in parallel (2 cores), then combine
        import subprocess

        procs = [subprocess.Popen([sys.executable, __file__, "part", w]) for w in ("main", "conv")]
        rcs = [p.wait() for p in procs]
        if any(rcs):
            sys.exit(f"part runs failed: {rcs}")
        combine()
