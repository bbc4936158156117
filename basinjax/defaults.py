"""Every numerical default of basinjax, in one place, each with the reason for its value.

Signatures refer to these constants; docstrings state the values. Change a value
here only together with the convergence test in `tests/test_convergence.py`, which
is what justifies the integration and settling settings.
"""

# --- integration -----------------------------------------------------------------

STEPS_PER_PERIOD = 64
"""Fixed RK4 steps per forcing period (forced models).

RK4's error scales as (T/64)^4: for a fast Duffing-pendulum trial (phidot ~ 2) it
is ~5e-5 per period at 64 steps and ~3.5e-6 at 128 (measured against an rtol=1e-13
Dopri8 solve). What matters is the probabilities, not single orbits: the convergence
test (`tests/test_convergence.py`) shows that doubling the steps changes no
probability by more than one binomial standard error. Fixed steps (rather than
adaptive ones) keep every lane of a vectorised batch doing the same work, which is
what makes `vmap` fast.
"""

SAMPLE_DT = 1.0
"""Observation interval, in model time units, for autonomous models (no period).

Each interval is one "block": the state is recorded at its end, together with the
running minimum and maximum over the interval. One time unit is short against the
settling time of typical damped oscillators and long enough that the settle test
is not run needlessly often.
"""

DT_AUTONOMOUS = 0.02
"""Fixed RK4 step for autonomous models, in model time units (50 steps per
`SAMPLE_DT`). Suits vector fields whose fastest time scale is ~0.1-1 time unit, such
as the damped driven pendulum (rotation period ~1.25); pass `dt=` for others."""

# --- settling ----------------------------------------------------------------------

WINDOW = 24
"""Number of most recent blocks (periods, or sample intervals) the settle test looks
at. 24 holds three full repeats of a period-8 orbit and six of period 4, so a trial is
called periodic only after its orbit has visibly repeated itself."""

MAX_PERIOD = 8
"""Largest stroboscopic period (in forcing periods) detected. Case 2 of the paper
needs 4; longer orbits, quasi-periodic and chaotic trials end as `unresolved`."""

MIN_BLOCKS = 48
"""Blocks integrated before a trial may be declared settled (two windows). Guards
against calling a trial settled while it passes slowly near a saddle orbit."""

MAX_BLOCKS = 3000
"""Blocks after which a trial that has not settled is labelled `unresolved`. For the
Duffing-pendulum cases almost all trials settle within ~600 periods (the pendulum's
damping h=0.013 makes transients long); the rare slow ones get 5x that."""

SETTLE_TOL = 1e-5
"""Absolute tolerance of the settle test, on the embedded state (angles as cos/sin).

A trial is settled when its samples repeat to within this over the whole window. It
must be small: a trial contracting slowly (factor ~0.96 per period for the pendulum)
is ~25x farther from the attractor than its one-period residual."""

PERIOD_TOL = 1e-3
"""The reported period of a settled forced trial is the smallest P whose samples repeat
to within this (coarser than `SETTLE_TOL`). Without it a trial on the period-1 orbit
whose pendulum still swings at amplitude 1e-5 (decaying at the pendulum's own
frequency, near 5/3 of the forcing in Case 1) passes the settle test as period 3."""

CLUSTER_TOL = 1e-2
"""Absolute tolerance for two settled trials to be on the same attractor, per feature
(extremes and means of each embedded coordinate over the orbit). Distinct attractors of
the paper's systems differ by O(0.1-1) in these features; settled trials of one
attractor agree to ~1e-4."""

REST_TOL = 1e-3
"""An angle whose cos/sin vary by less than this over the orbit is "at rest"; used by
templates such as the Duffing-pendulum's solution I (pendulum hanging still)."""

ORBIT_BLOCKS = 96
"""Blocks over which an attractor of an autonomous model with a Poincare `section` is
traced, step by step, to find its period and events per period (`basinjax.orbit`):
four windows, so that an orbit returning to the section every ~2.7 blocks (the bell)
shows 2 x `MAX_PERIOD` returns and more."""

DIVERGENCE_BOUND = 1e6
"""A trial whose non-angle state exceeds this in absolute value, or becomes non-finite,
is labelled `diverged` and stops being integrated."""

# --- ensemble ------------------------------------------------------------------------

LANES = 512
"""Trials integrated side by side in one vectorised batch. A lane whose trial settles
is refilled with the next trial of the chunk. ~500-1000 keeps the working set in the
CPU's L2 cache (measured: chunks of ~1,000 beat one huge vmap by 20-25%)."""

CHUNK_SIZE = 8192
"""Trials handed to one compiled call. Memory is O(chunk) whatever `n` is; 16 x LANES
keeps the idle tail of the lane pool (the last trials finishing alone) small."""

MAX_ATTRACTORS = 64
"""Capacity of the attractor table. Settled trials beyond it are `unresolved` (and a
warning is issued): a model with more distinct attractors needs a larger table."""

# --- statistics ------------------------------------------------------------------------

CONFIDENCE = 0.95
"""Confidence level of the Wilson score intervals reported with every probability."""

DEFAULT_N = 2000
"""Trials for `basinjax run` when `-n` is not given: ~1 standard error of 1.1
percentage points, and a run of about a minute on two CPU cores."""

# --- conditional probabilities and plots -------------------------------------------------

HISTOGRAM_BINS = 42
"""Bins of a 1-D histogram: the paper's 42 equal steps (Section 3.1.1)."""

DENSITY_BINS = 30
"""Bins per axis of a 2-D density plot: 900 cells, ~30 trials a cell at n = 25,000."""

MIN_CELL_TRIALS = 10
"""Density-plot cells with fewer trials are masked (shown blank): below ~10 a cell's
probability has a standard error above 0.15 and only adds noise to the picture."""
