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

JUDGE_EVERY = 8
"""Blocks between two settle tests of a trial (its block count is tested when it is a
multiple of this). Judging costs as much as integrating a block of Case 1 (measured:
the pool ran 1.75x faster per block with no judge); every 4th block costs a trial
1.5 blocks more on average (~0.7% of Case 1's ~207). Must divide `OBSERVE_AFTER` and
`OBSERVE_BLOCKS`; 1 judges every block."""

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

# --- irregular attractors (chaotic, quasi-periodic) ------------------------------------

OBSERVE_AFTER = 600
"""Blocks before a trial that has not settled is observed for irregular motion. The
Duffing-pendulum cases' slowest regular trials settle within ~600 periods (light
pendulum damping): starting later keeps a slow transient from being taken for chaos.
The convergence test (`tests/test_chaos.py`) checks that the shares do not move
when it is doubled."""

OBSERVE_BLOCKS = 800
"""Length of one observation span, in blocks. Long enough that the mean and mean
square of a chaotic attractor's samples (correlation times of a few blocks for the
test systems) have standard errors of a few percent of their spread; a trial may
need up to (MAX_BLOCKS - OBSERVE_AFTER) / OBSERVE_BLOCKS = 3 spans to pass."""

OBSERVE_BATCHES = 16
"""Batches of a span (batch means give the standard errors: 15 degrees of freedom,
so an estimated error is within ~30% of the true one)."""

STAT_Z = 6.0
"""Standard errors within which two irregular trials' statistics must agree to share
an attractor (and the two halves of a span to count as stationary). Large, because
the errors are themselves estimated from 16 batches and some 10-20 statistics are
compared at once: at 6, a false split of one attractor needs a ~1-in-10^5 event even
when an error is underestimated by 30%; distinct attractors (mirror images included)
differ by tens of errors."""

LYAPUNOV_BLOCKS = 2000
"""Blocks over which the Lyapunov exponents of an irregular attractor are averaged
(tangent vectors through the integrator's own steps, re-orthonormalised each block).
At 2000 the Lorenz exponent (r = 28, 1 time unit a block) has a standard error of
~0.005, half the published precision."""

LYAPUNOV_BATCHES = 20
"""Batches of the Lyapunov average: its standard error comes from their spread."""

LYAPUNOV_ZERO_TOL = 5e-3
"""A Lyapunov exponent within this of 0 *per block* (a forcing period, or
`sample_dt`: the model's own time scale, as the user chose it), beyond its own
standard errors, counts as zero: a torus (quasi-periodic) rather than chaos. Per
block, so that rescaling a model's time (with its `sample_dt`) changes nothing but
the units of the exponents: Lorenz slowed 200x is as chaotic as Lorenz. Finite-time
exponents of a torus decay like 1/T, ~1e-4 per block at the default averaging time.
For an autonomous model at the default `sample_dt` (1) this is 5e-3 per time unit,
the value before it was made per block."""

LYAPUNOV_Z = 4.0
"""Standard errors beyond which an exponent counts as non-zero."""

LYAPUNOV_KIND_EXPONENTS = 8
"""Leading Lyapunov exponents computed to decide an irregular entry's kind (2 + the
symmetries' zeros where that is more: the kind reads no further). One tangent vector
per exponent through every step: a 100-node swing grid's whole spectrum (200) took
174 s an entry, its 8 leading 11 s. Models of up to 8 coordinates (the paper's, the
bell, Lorenz) still get their whole spectrum, bit for bit as before."""

# --- linear stability ---------------------------------------------------------------------

NEWTON_TOL = 1e-11
"""Residual at which Newton's method on a fixed point or periodic orbit stops (the
attractors' representatives are within `settle_tol` of the orbit to begin with)."""

NEWTON_ITERATIONS = 30
"""Newton steps before `refine_orbit` gives up (it converges in ~3-6 from a settled
trial; a guess farther off may need more, or may not converge)."""

SYMMETRY_TOL = 1e-9
"""Relative tolerance of a shift symmetry (`_identify.symmetry`): a singular value of
the stacked Jacobians below it (times the largest) is a kernel direction, and a
shifted field must equal the field to it (times 1 + its size). float64 Jacobians of
an exactly symmetric field give ~1e-16; a field whose symmetry is broken by a term
of relative size 1e-9 or more is not treated as symmetric (its family is not one
attractor then, and its members are grouped as separate fixed points)."""

NEUTRAL_TOL = 1e-8
"""Relative tolerance within which an eigenvalue's real part counts as zero, or a
Floquet multiplier's modulus as 1: the attractor is then *neutral* (`stable` 0.5),
neither stable nor a saddle, instead of one or the other by the sign of a rounding
error (+-1e-16 on an exact zero). It is relative to the matrix's (Frobenius) norm:
eigenvalues of a float64 matrix are known to ~1e-16 of its norm times their
condition number, ~1.5e-8 for a double zero (a 2x2 Jordan block); a monodromy matrix
through P x 64 RK4 steps carries ~1e-13. To it is added 2 sqrt(norm x Newton
residual): at a root where an eigenvalue passes through zero (f ~ a y^2), Newton
stopping at |f| = r leaves an eigenvalue of ~2 sqrt(a r), ~6e-6 at the default
`newton_tol` and a unit norm. A decay rate that small (an e-folding time of ~1e5
time units) is beyond what any run's `max_blocks` can see anyway. A constant, not a
setting: it only tells rounding from a verdict."""

ORBIT_BLOCKS = 96
"""Blocks over which an attractor of an autonomous model with a Poincare `section` is
traced, step by step, to find its period and events per period (`_linear/orbit.py`):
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

LANE_STATE = 32768
"""On a CPU, at most this many state numbers side by side (lanes x dim) in a lane pool:
a power of two of lanes below it, never more than the `lanes` setting nor fewer than
`LANES_MIN` (on a GPU, or on a Dask cluster whose workers may be GPUs, the setting
alone). The pool's
working set grows with both; past the CPU's caches each step waits on memory. One
core, trajectory-steps/s of the engine at 64 / 128 / 256 / 512 lanes (2-core AVX-512
VM): the 100-node swing grid (dim 200) 1.38e5 / 1.46e5 / 1.13e5 / 0.82e5; a ring of
200 Kuramoto oscillators 1.07e5 at 128 against 0.98e5 at 512; ring of 50 3.8e5 at 256
and 3.7e5 at 512; ring of 10 2.57e6 / 2.63e6 at 256 / 512. Models up to dim 64 keep
512 lanes."""

LANE_STATE_SHARED = 2
"""Where a model's pool is cache-bound already (`LANE_STATE` cuts its lanes) and several
pools run side by side (`workers` > 1), each gets this many times fewer lanes: the
pools share the CPU's last-level cache and memory. The 100-node swing grid (dim 200),
single-node basin stability of 4 nodes x 500 (second call, 2-core AVX2 EPYC, 512 KB L2
a core, 32 MB L3), wall seconds in alternated fresh processes: two workers 81.7, 91.6,
94.8, 81.0 at 128 lanes against 70.7, 80.7, 77.8, 71.9 at 64 (~13% faster every
time; 32 lanes 74.8, 82.0, 72.6, no better); one worker 52.7, 57.5 at 128 against
56.8, 59.0 at 64 (2 nodes), so one pool keeps `LANE_STATE`. Identical results (a
trial's result does not depend on the lanes)."""

LANES_MIN = 64
"""The fewest lanes the dimension rule (`LANE_STATE`) leaves a pool: below it the
per-call work of the pool (judging, refilling) is spread over too few trials."""

CHUNK_SIZE = 8192
"""Trials handed to one compiled call. Memory is O(chunk) whatever `n` is; 16 x LANES
keeps the idle tail of the lane pool (the last trials finishing alone) small."""

CALL_BLOCKS = 64
"""Blocks one compiled call integrates before it returns to the host, which then calls
again where it stopped (no result changes). Short calls let Ctrl-C stop a run within
about a second (Case 1: 64 blocks of 512 lanes ~0.5 s on one core) and let the
progress bar and the store follow the run; longer ones would save only the host's
per-call work (~1% here)."""

MAX_ATTRACTORS = 64
"""Capacity of the attractor table. Settled trials beyond it are `unresolved` (and a
warning is issued): a model with more distinct attractors needs a larger table."""

MAX_ATTRACTORS_PER_NODE = 4
"""`single_node_basin_stability` without a `max_attractors` of the user's: a table of
`MAX_ATTRACTORS` plus this many entries per node perturbed. Every node's perturbations
can end on attractors of their own (a solitary state at that node, rotating either
way; a node of a multistable network pushed into another well), so one table of 64
for a whole grid would fill at 16-32 nodes and count the rest as unresolved. Four: a
test network whose nodes each have four wells besides the reference state's."""

TABLE_BYTES = 2**28
"""The most memory (bytes, 256 MiB) the grouping's comparison of one batch of trials
against the attractor table may take where basinjax chooses the table's size (a
single-node run): the comparison holds batch x entries x dimension float64 values,
76 MB for a 64-entry table of a 100-node grid and 528 MB at 464 entries (measured at
512 lanes, batches of 1,024), so a table growing with the nodes is capped here: at
dimension 200 the pool has 128 lanes (`LANE_STATE`), batches of 256, 655 entries."""

SADDLE_SHARE = 0.05
"""A linearly unstable orbit (a saddle) attracts no open set of initial conditions:
trials only shadow it, along its stable manifold, and settle on it rarely. One that
more than this share of a run's trials settled on is a contradiction (a step too
coarse for the orbit, as at a switch of the vector field), and is reported with
`stable` unknown and the reason, not as a saddle."""

FAILED_SHARE = 0.05
"""Above this share of unresolved (or diverged) trials a run says why, in a warning,
the result's `hint` attribute and its table: a few percent is the slow tail of many
models; more usually means a setting does not suit the model."""

PROBE_TRIALS = 32
"""Unresolved trials run again (with a finer step, and with a longer budget) to tell
which setting to change: enough for a majority to be clear, few enough to cost
seconds."""

PROBE_FIRST = 8
"""Probes of each entry that the finer-step recheck runs first (`_run/recheck.py`):
where all of them settle on a regular attractor at the finer step, or none does, the
majority of `PROBE_TRIALS` is taken as decided and the rest are not run. A verdict of
"none" where in truth at least half would settle has probability <= 0.5**8 = 0.4%
(and the same for "all" against fewer than half), the first 8 being a random sample of
the entry's trials. The 100-node grid's nine quasi-periodic entries (181 probes at a
4x finer step, 1,648 blocks each on average: all of that run's 477 s of rechecks) all
stay irregular: the first stage runs 60 of the probes and decides every entry."""

TRANSIENT_ESCAPES = 2
"""Probe trials of a chaotic entry that must leave it for a regular attractor, observed
4x longer, for it to be reported as a chaotic transient (`_run/recheck.py`). A trial
on a chaotic attractor never leaves it; two, not one, so that a single trial judged
on the set while it was still on its way elsewhere does not decide."""

COMPILATION_CACHE_BYTES = 4 * 2**30
"""Size bound of the compilation cache `enable_compilation_cache` turns on (oldest
entries evicted first). ~115 MB held every compilation of a full test-suite run; the
bound matters less than what it switches on: JAX's file lock, which keeps concurrent
processes from reading half-written entries."""

XLA_CPU_FLAGS = ("--xla_cpu_prefer_vector_width=512",)
"""XLA flags basinjax adds where the CPU backend has not started (`_xla_flags`). XLA's
CPU code prefers 256-bit vectors; at 512 (AVX-512, where the CPU has it; capped at the
CPU's width elsewhere) Case 1 ran 1.19x faster warm (2,180 against 1,834 trials/s,
medians of 3 alternated) and every golden run stayed identical bit for bit."""

HISTOGRAM_OVERLAY_MAX = 3
"""`plot.histograms` overlays up to this many attractors in one panel per coordinate;
with more, each attractor gets its own row (six series of 0.05-0.12 overlaid cannot
be told apart)."""

LIGHT_COMPILE = {"xla_backend_optimization_level": 1}
"""XLA options for the small programs a run compiles beside its engine (drawing the
initial conditions, grouping trials into attractors), whose running time is a few
milliseconds a call: at LLVM's level 1 rather than XLA's default they compiled in 0.28-0.33
s against 0.64-0.66 s (the draw) and 0.56-0.81 s against 1.01-1.07 s (the grouping),
Case 1's first call, and gave the same values bit for bit (elementwise arithmetic and
boolean reductions only). The grouping then runs 1.6 ms a call against 1.0 ms (1,024
trials): ~1% of a long run. Level 0 is not used: its draws differed in the last bit
(no fused multiply-add). The engine, the linear analyses and the rejection sampling
of constrained models (which runs the user's constraint) keep XLA's default. On a GPU
the option sets the level of the GPU code: bit-identity there is not measured (no GPU
was lent)."""

XLA_CPU_FLAGS_SINCE = (0, 10)
"""The oldest jaxlib (major, minor) the flags are added for: the one they were measured
on (0.10.2). XLA aborts the process on a flag it does not know, and older versions
were not checked."""

# --- statistics ------------------------------------------------------------------------

CONFIDENCE = 0.95
"""Confidence level of the intervals reported with every probability."""

INTERVAL = "exact"
"""The intervals reported with every probability: Clopper-Pearson ("exact"), whose
coverage is at least the confidence level for every n and p. Wilson's score interval
("wilson", the default before the ninth session) is narrower but under-covers where
n p < 1: for p = 1.4e-4 at n = 1,000 it covers 87% (a single trial of the rare
attractor puts its low end above p), Clopper-Pearson 100% (`tests/test_intervals.py`)."""

DEFAULT_N = 2000
"""Trials for `basinjax run` when `-n` is not given: ~1 standard error of 1.1
percentage points, and a run of about a minute on two CPU cores."""

PRECISION_FIRST = 1000
"""Trials at the first look of `basin_stability(..., precision=...)`; each later look
doubles them. 1,000 gives half-widths of ~0.03 at the first look's 97.5% level: a
coarse target stops there, finer ones after a few doublings."""

# --- conditional probabilities and plots -------------------------------------------------

HISTOGRAM_BINS = 42
"""Bins of a 1-D histogram: the paper's 42 equal steps (Section 3.1.1)."""

DENSITY_BINS = 30
"""Most bins per axis of a 2-D density plot: 900 cells, ~28 trials a cell at n = 25,000.
Fewer trials get fewer bins (`DENSITY_TRIALS_PER_CELL`)."""

DENSITY_TRIALS_PER_CELL = 25
"""Trials a density cell holds on average when its bins are chosen from n: at 25 a
cell's probability has a standard error of at most 0.1, and cells that the uniform
draw leaves below `MIN_CELL_TRIALS` are rare (the default n = 2,000 gives 8 x 8 cells).
At least 4 bins per axis are used whatever n."""

MIN_CELL_TRIALS = 10
"""Density-plot cells with fewer trials are masked (shown blank): below ~10 a cell's
probability has a standard error above 0.15 and only adds noise to the picture."""

# --- basin structure (`basinjax.structure`, `basinjax.uncertainty`) ------------------------

ENTROPY_BOX = 5
"""Side of a box, in grid points, for the basin entropy: Daza et al. (2016) use 5 x 5
boxes. Large enough that a box on a boundary holds both basins in proportions other
than 0 or 1, small enough that a 200 x 200 grid gives 1,600 boxes."""

FRACTAL_RADIUS = 5
"""Radius, in grid points, of the balls of the fractal test (Puy et al. 2021 test with
radii 5-20); their pixelation bias 0.224 r^-1.006 is ~0.04 at 5."""

FRACTAL_BALLS = 1000
"""Boundary balls of the fractal test (Puy et al. 2021): the standard error of their
mean entropy is then ~0.005, below the gap between smooth and fractal values."""

WADA_MAX_RADIUS = 10
"""Neighbourhood radius, in grid points, at which the merged boundaries of the Wada
test are compared: measured on the Newton fractal of z^3 - 1 (Wada), 3% of its
boundary points see fewer than three basins within 10 points, at 256 to 1024 points
a side; three basins meeting at a junction leave 98%. 10 points is 4% of a 256-point
side: still local."""

WADA_MISMATCH = 0.05
"""Largest share of boundary points that may miss a basin within `WADA_MAX_RADIUS`
for the basins to be called Wada: above the Newton fractal's 3%, far below the 98%
of basins that meet only at a junction."""

WADA_MAX_STEPS = 16
"""Most refinement steps of `wada_refinement`: the last samples a box's segment every
grid step / 2^16. What it costs: on Wada basins the boxes still short of a basin fall
by about half a step while the points per box double, so each step costs about the
same, a few points per boundary box (the Newton fractal of z^3 - 1, 100^2 to 400^2
points: 17-37 points a box in all, the verdict at step 9 to 13); a box that never
sees all basins costs 2^(q-1) points at step q, which `WADA_MAX_POINTS` bounds. It
is a budget, not a threshold: a run that ends still falling says "undecided"."""

WADA_SETTLE_SE = 3.0
"""Binomial standard errors in the verdict rule of `wada_refinement`. The share u of
boundary boxes that see fewer than all basins is measured on n boxes, with standard
error se = sqrt(u (1 - u) / n): u within 3 se of 0 (about 9 boxes short or fewer) is
no share at all (Wada), and a u that changed by at most 3 se over the last two steps
(a fourfold refinement) has stopped changing, at a value then read as the share of
the boundary that is not Wada. A smaller change is below the resolution of u itself,
so no verdict could rest on it. Why two steps and 3: a box on a Wada boundary finds
its missing basin with some chance per step (on the Newton fractal about 40%), so
the short boxes fall geometrically, by a factor r a step; over two steps they fall
by c (1/r^2 - 1) boxes of c, which stays above 3 sqrt(c) down to c ~ 8 for any r up
to 0.7. Slower tails (r ~ 0.75 and above) can read as settled with ~10-15 boxes
left: the verdict is then "partially wada" with `wada_fraction` near 1, and
`fraction` shows the tail. 3 standard errors is the tolerance of this package's tests."""

WADA_MAX_POINTS = 2**22
"""Most points `wada_refinement` labels in one step (one call of the system): a share
s of n boxes that never sees all basins costs s n 2^(q-1) points at step q. The
refinement stops ("undecided", with a warning) before a step of more than ~4.2
million points, 32 MiB per coordinate in float64: seconds for a map in numpy, hours
for an ODE model on a CPU, so pass a smaller `max_points` there."""

UNCERTAINTY_EPSILONS = (1e-4, 3e-4, 1e-3, 3e-3, 1e-2, 3e-2)
"""Perturbation sizes of the random-pair uncertainty exponent, as shares of each
coordinate's range: two and a half decades, wide enough for a slope to 0.05 with
~2,000 pairs a size, and small enough that a smooth boundary looks straight."""

UNCERTAINTY_PAIRS = 2000
"""Random pairs per perturbation size: the uncertain share f is then known to
~sqrt(f/2000), ~5% relative at f = 0.2."""

# --- continuation (`basinjax.continuation`) -----------------------------------------------

CONTINUATION_SEEDS = 16
"""Trials per parameter value started on the previous value's attractors (taken in
turn): 16 covers every attractor of the paper's cases several times over, and costs
< 1% of a run at the default n."""

MATCH_DISTANCE = 0.25
"""Largest Chebyshev distance between an attractor's extents at two consecutive
values, in shares of each coordinate's range, for the two to be one attractor. An
attractor moves little between close values; one that jumps by a quarter of the
sampled region has been replaced by another (Attractors.jl's default is no limit,
which can join a dying attractor to an unrelated newborn)."""

SPLIT_TOLERANCE = 0.2
"""An attractor has split when a second newborn is within this share of the distance
to its nearest match (e.g. the mirror pair of a symmetry-breaking pitchfork, exactly
equidistant from their parent): matching one of them would break the symmetry by
chance. 20% is above the few percent by which sampled extents of mirror images
differ, and below the gap between an attractor's own step and a newborn elsewhere."""

# --- minimal fatal shock (`basinjax.shock`) ----------------------------------------------

SHOCK_DIRECTIONS = 256
"""Directions searched at once (the coordinate axes both ways, the rest random): in
2-D neighbours are 0.025 rad apart, and a run holds 256 x 16 = 4,096 kicked states,
enough to fill the engine's lanes on a CPU."""

SHOCK_TOLERANCE = 1e-4
"""Width, in state units, of the bracket the fatal kick is narrowed to: 10x finer
than the 1e-3 the issue asks of the search."""

# --- moved here from the modules that use them (issue #20) ------------------------------

SHOCK_RADII = 16
"""Kicks tested per direction and round: one run of `directions * 16` states narrows
every direction's bracket 16-fold."""

SHOCK_REFINED_POINTS = 4
"""Points of an attractor (`minimal_fatal_shock(along=...)`) whose best directions are
refined after the first scan: the first scan shares the directions among all points,
so its ranking of close points is coarse; refining the best four keeps the search's
cost at about four single-point searches whatever `along` is."""

SHOCK_SPREADS = (0.3, 0.1, 0.03, 0.01)
"""Angular spreads (radians) of the directions drawn around the best one, one round
each: 0.01 rad leaves a radial error of ~5e-5 of the shock on a smooth boundary."""

MATCH_OPPOSED = 1e6
"""Distance between attractors that rotate in opposite senses: beyond any match."""

BOOTSTRAP_BLOCKS = 8
"""Blocks per grid axis of the block bootstrap of `uncertainty_exponent_grid`: a block
is 1/8 of the side, twice the largest default step (1/16), so pairs in different
blocks are nearly independent, and 8^2 = 64 blocks in 2-D are enough resamples' worth
for a covariance of ~6 sizes."""

BOOTSTRAP_RESAMPLES = 400
"""Resamples of the block bootstrap: the standard errors of log f come to ~4%
(1/sqrt(2 * 400)) of their value, ample for chi^2 and the error of alpha."""

FIT_PVALUE = 0.01
"""p-value of chi^2 below which the summary of an uncertainty exponent says that one
power law does not fit: a true power law is called curved 1% of the time."""

UNCERTAIN_MIN_PAIRS = 5
"""Sizes with fewer uncertain pairs are left out of the fit (log f is then too noisy
for the delta-method weights)."""

SAMPLING_MAX_ATTEMPTS = 10_000
"""Draws per trial before a constraint is declared unsatisfiable (an acceptance below
~1e-3 would make a run mostly rejection work anyway)."""

EVENT_BATCH_SHARE = 16
"""Lanes that cross an event surface within one step are located in batches of
`lanes // EVENT_BATCH_SHARE` (all lanes when there are fewer than `EVENT_MIN_LANES`):
the locating code then runs on a small batch instead of the whole pool (measured 2.5x
faster for the bell at 512 lanes, bit-for-bit the same result)."""

EVENT_MIN_LANES = 64
"""Below this many lanes, crossings are located for the whole pool at once."""


PROXIMITY_BLOCKS = 2000
"""Blocks of an irregular attractor's representative trajectory whose ends make the
point cloud unresolved trials are compared with (`_run/proximity.py`): enough for the
cloud to cover a low-dimensional chaotic attractor, few enough to cost a second or
two. 1,000 left 5 of Lorenz's 54 unconverged trials (r = 28, max_blocks = 1,500)
outside a cloud that had missed part of the attractor; 2,000 and 4,000 place all 54."""


MAP_SHARE = 0.5
"""Share of the kernel's memory-map limit (`vm.max_map_count`) past which basinjax
clears JAX's compiled programs before a run (`_run/memory.py`): half leaves room for
the run's own compilations and for the user's other work. A distinct model's programs
took ~242 maps (measured, 2-core VM, n = 16 with linear stability), so this is reached
after ~135 distinct models at the default limit of 65,530."""


STORE_COMPACT_BYTES = 2**28
"""A store merges its small parts (one per finished batch) into one part once they
hold this many bytes, and at the end of a run (`_io/store.py`): 256 MiB keeps a
paper-scale run (2.5e6 trials of Case 1, ~1 GB) to a few files, while the merge reads
at most this much into memory at once."""


SETTLE_ULPS = 64
"""The settle test's tolerance for a coordinate is `settle_tol`, or this many units in
the last place of the run's dtype at the coordinate's magnitude where that is larger
(`_identify/settle.py`): round-off then cannot keep a large state from settling. In
float32 it takes over above |x| ~ 1.3 (64 ulps = 7.6e-6 relative); van der Pol scaled
to amplitude 600 settles on its limit cycle with it (8% of trials without, all
with). In float64 it takes over only above |x| ~ 7e8, so float64 runs are unchanged."""

CONVERGENCE_TRIALS = 200
"""Trials `check_convergence` runs again per check. Paired, a share moves only by
trials that change attractor: with 4 categories and 3 checks (Bonferroni level
0.05 / 12 = 0.0042), McNemar's exact test flags a one-way move of 9 of 200 trials
(4.5%, p = 0.0039); three checks of 200 trials cost about as much as a run of 600."""


# --- networks (`models/network.py`, `_analysis/single_node.py`)

NETWORK_DAMPING = 0.1
"""Damping alpha of the swing equation when none is given: the value used for the
swing-equation grids of Menck et al. (2013, Nature Physics 9, 89; 2014, Nature
Communications 5, 3969) as cited in issue #24 (not re-read from the papers here), and
by the grid of `tests/test_families.py`; light damping, as in real grids."""

NETWORK_DENSE_MAX_NODES = 64
"""Up to this many nodes the coupling is two dense matrix-vector products (N^2
multiply-adds, vectorised well, no per-edge gathers); beyond it a sparse graph is
coupled over its edge list (`NETWORK_SPARSE_DENSITY`)."""

NETWORK_SPARSE_DENSITY = 0.1
"""Share of the N^2 entries that are edges below which a large graph is coupled over
its edge list: each edge costs a gather, a sine and a scatter, estimated (not
measured) at ~10 multiply-adds, so the edge list should win where fewer than about a
tenth of the entries are edges."""

# --- adaptive steps (`stepsize_controller=`) -------------------------------------------

ADAPTIVE_STEP_FACTOR = 64
"""Most steps a lane may take in one block at adaptive steps, as a multiple of the
block's fixed steps: 64x the default step (dt = 0.02 -> 3e-4 on average) covers the
stick-slip oscillator's sticking phase, and bounds the cost of a block, which under
`vmap` is its slowest lane's, to 64 fixed-step blocks."""

ADAPTIVE_RTOL = 1e-6
"""Relative tolerance of the adaptive steps the docs and tests use
(`diffrax.PIDController(rtol=ADAPTIVE_RTOL, atol=ADAPTIVE_ATOL)`): the settle test
compares block records to `SETTLE_TOL` = 1e-5, so the local error must stay well
below it; 1e-6 with `ADAPTIVE_ATOL` puts the stick-slip cycle's extremes within 1e-4
of a Radau reference at 1e-10 (tests/test_adaptive.py)."""

ADAPTIVE_ATOL = 1e-8
"""Absolute tolerance of the adaptive steps (see `ADAPTIVE_RTOL`): for states of
order 1 to 10, below the relative one."""


CAPTURE = True
"""`single_node_basin_stability` settles trials that enter a verified region around
the reference state on it (`_engine/capture.py`, `_linear/capture.py`): the 100-node
grid's returning trials then finish after 95 blocks on average instead of 266 (2 x 64
trials, seed 5; the settle test waits until the decay e^(-alpha t / 2) is below
`SETTLE_TOL`)."""

CAPTURE_ORBITS = True
"""`basin_stability` (and every run of at least `CAPTURE_MIN_TRIALS` trials) on a forced
model settles trials that enter a verified region around a stable periodic orbit its
first trials found (`_run/pilot.py`, `_linear/orbit_capture.py`): Case 1's period-1
orbit (multiplier 0.964 a period) otherwise takes ~290 blocks a trial to pass the
settle test. Every trial keeps the label the settle test gives it (tests compare
them trial by trial); `blocks` then counts the blocks to capture."""

CAPTURE_PILOT = 1024
"""Trials of a run integrated first, without capture, to find the orbits to capture:
two full pools of the default lanes (the pilot lasts as long as its slowest trial, at
most `CAPTURE_PILOT_BLOCKS`, so half-empty pools cost as much as full ones). Fixed (not the
lanes or the workers), so a run's result does not depend on how it is run. An orbit
less frequent than ~1/1000 may be missed: its trials then settle by the test."""

CAPTURE_PILOT_BLOCKS = 96
"""Blocks a pilot's trial runs at most (at least twice `min_blocks`): those not finished
by then are integrated again from their start with the capture, and their last states
give the orbits they approach (Newton from them). Without the limit the run waited for
the pilot's slowest trial: Case 1's orbit I settles by the test in 248-312 blocks,
a chaotic model's trials are observed for 1,400. At 96 the orbits whose trials settle
fast have settled (the features of a real trial), and a trial on a slow one (Case 1's
orbit I, multiplier 0.964 a period) is at ~0.03 of its starting distance from it."""

CAPTURE_RETURN = 1e-2
"""A pilot's stopped trial whose state comes back within this (max over coordinates,
angles wrapped) after P forcing periods is near a period-P orbit: Newton is tried from
it. Chaotic and transient trials do not come back, and cost no Newton."""

CAPTURE_NEAR = 0.1
"""The farthest a pilot's stopped trial may be from an orbit found already and count
as approaching it without a Newton of its own (`_linear/orbit_capture._approaching`:
twice the distance the orbit's linearisation gives from the trial's return, at most
this). Uncapped, a trial coming back within 1e-2 near an orbit of multiplier 0.977
reached ~0.9, and Case 2's two symmetric period-1 orbits were counted as one. A
trial beyond it that finds the known orbit again costs one Newton."""

CAPTURE_MIN_TRIALS = 8 * CAPTURE_PILOT
"""The fewest trials of a run with a pilot (and orbit capture). Its cost is fixed: the
pilot's stopped trials are integrated twice (at most `CAPTURE_PILOT_BLOCKS` blocks
more each), and checking the regions takes 0.4 s for Case 1's three and 2.7 s for
Case 2's thirteen. Measured (warm, same process, two runs each, capture against
`capture_orbits=False`): n = 4,096: Case 1 1.55 s against 2.0, Case 2 4.9 against 4.0,
a chaotic forced Duffing (x'' + 0.25x' - x + x^3 = 0.3 cos 1.2t) 3.5 against 3.2;
n = 10,000: Case 2 6.5-7.0 against 8.3, the chaotic one 6.9-7.1 against 6.8-6.9."""

CAPTURE_ORBIT_SAMPLES = 2048
"""Points at which the map is evaluated at once when an orbit's region is checked: a
quarter on each shell (random, and both ends of each axis), and as many near the
worst of them in each search round. Half of `CAPTURE_SAMPLES`: each point costs P
forcing periods of integration (Case 2's 13 regions took 4 s at 4 x 4,096)."""

CAPTURE_MAP_PERIODS = 8
"""A period-P orbit's regions may be checked on Phi^L for L up to the least multiple
of P from this on, rather than on Phi^P (`CAPTURE_CONTRACTION` picks L): a captured
trial must converge, not come closer every period. Over 8 periods Case 1's orbit I
(multiplier 0.964) contracts by 0.75 rather than 0.964, so the nonlinear terms may be
larger: its region verified was ~5x wider, and a trial took 58.6 blocks on average
against 91.5 (n = 10,000, every label the same as without capture). Each period of L
is a period of integration in every map evaluation of the check."""

CAPTURE_CONTRACTION = 0.75
"""The linear contraction over L periods (the slowest multiplier's modulus) the check
asks for, where `CAPTURE_MAP_PERIODS` allows: an orbit that contracts this much in P
periods (Case 1's orbit II: 0.749 in 2) is checked on Phi^P, the cheapest."""

CAPTURE_REGIONS = 16
"""Regions (points of orbits on the stroboscopic section: a period-P orbit takes P) a
run captures into, the most visited orbits first. Each costs one quadratic form a
lane on judged blocks; 16 covers Case 2's attractors (periods 1 to 4) with room."""

CAPTURE_SAME = 1e-2
"""A settled trial's last state within this (max over coordinates, angles wrapped) of
a known orbit's point is on that orbit (the attractor table's `CLUSTER_TOL`); the
Newton-refined orbit must also be this close to the trial it was refined from."""

CAPTURE_SEARCH_ROUNDS = 2
"""Rounds of the random search near the worst points of each shell of an orbit's
candidate region (each of its `CAPTURE_ASCENT_STARTS` worst points perturbed by
`CAPTURE_ASCENT_STEP` of its size, and the worst of those searched around in the next
round): the map has no cheap gradient, and the sampled points may miss where it
contracts least."""

CAPTURE_RETRIES = 4
"""Halvings of an orbit's level tried after the first look (a few random points on
each of 32 halving levels at once) picked one that the full check then refuses."""

CAPTURE_EXTENT = 1.5707963267948966  # pi / 2
"""The largest extent of a capture region along any quotient coordinate: half of pi,
so that a phase difference inside it is never wrapped to another branch, and a scale
of order one for the other coordinates (the region is shrunk from there until
verified)."""

CAPTURE_SAMPLES = 4096
"""Random points per shell of a candidate capture region at which the field must point
inward (dV/dt < 0), besides both ends of each of its axes (the ends of the longest
axes are where the decay is slowest) and a gradient ascent from the worst of them
(`CAPTURE_ASCENT_STARTS`). A few thousand points cost milliseconds even for a
200-dimensional grid."""

CAPTURE_SHELLS = (1.0, 0.5, 0.25, 0.125)
"""The sublevels, as shares of the candidate level, whose boundaries are sampled: the
boundary makes the region invariant, the inner shells check that V keeps falling
inside it."""

CAPTURE_MARGIN = 10.0
"""The level used is the verified one divided by this: the check samples the region's
boundary, it does not prove it, so a trial is captured only well inside. It costs
ln(10) / (V's decay rate, twice the slowest eigenvalue's): ~23 time units of a power
grid with damping 0.1."""

ENERGY_CAPTURE_MARGIN = 2.0
"""A swing network's energy region (`_linear/energy.py`) is proved, not sampled: its
barrier is a lower bound on the energy wherever the exact flow would leave. The level
used is U* + barrier / this, for the RK4 trajectory, which follows the exact one only
to its step's error (a margin chosen, not derived). At 2, on the 100-node grid (node
7, 200 trials, single-node defaults) the returning trials finished in 48 blocks on
average, against 96 with the quadratic region alone."""

ENERGY_GAMMAS = 512
"""Bounds on the edge differences tried, evenly between the largest one of the
reference state and pi/2, for the energy region's barrier (the largest is kept)."""

CAPTURE_HALVINGS = 40
"""Candidate levels tried, each half the one before, from the one `CAPTURE_EXTENT`
allows; past that (2^-40 of it) no region is used."""

CAPTURE_REST_TOL = 1e-8
"""The reference state is a fixed point when every component of the field there is
below this: a state Newton solved (`fixed_point`, `synchronous_state`) is at ~1e-14; a
state that rotates or drifts is not captured."""

CAPTURE_ASCENT_STARTS = 32
"""Points of each shell, those where dV/dt / V is highest, from which a gradient ascent
looks for where the field points least inward: in 199 dimensions 4,096 random points
cover a shell thinly, the ascent goes where they may have missed."""

CAPTURE_ASCENT_STEPS = 25
"""Steps of that ascent, each moving a point by `CAPTURE_ASCENT_STEP` of its norm
along the gradient and back onto the shell."""

CAPTURE_ASCENT_STEP = 0.05
"""The ascent's step, a share of the point's norm: small enough to follow the rate's
landscape on the shell, 25 of them reach ~1.25 norms away."""
