"""Resumable runs: a run killed with SIGKILL resumes to exactly the uninterrupted result."""

import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest
import xarray as xr

import basinjax as bj
from basinjax.models.pendulum import PAPER_RANGES
from basinjax.store import StoreMismatch

N, SEED = 1500, 21
SMALL_BATCHES = {"chunk_size": 64, "lanes": 16}

SCRIPT = textwrap.dedent(
    f"""
    import sys
    import basinjax as bj
    from basinjax.models.pendulum import PAPER_RANGES
    bj.basin_stability(bj.models.driven_pendulum(), PAPER_RANGES, {N}, seed={SEED},
                       progress=False, store=sys.argv[1], **{SMALL_BATCHES!r})
    """
)


def _parts(path):
    return (
        sorted(p for p in os.listdir(path) if p.startswith("part-") and p.endswith(".nc"))
        if path.exists()
        else []
    )


def test_sigkill_then_resume_equals_uninterrupted(tmp_path):
    store = tmp_path / "run.store"
    proc = subprocess.Popen([sys.executable, "-c", SCRIPT, str(store)])
    deadline = time.time() + 300
    while len(_parts(store)) < 3 and time.time() < deadline and proc.poll() is None:
        time.sleep(0.05)
    assert proc.poll() is None, "the run finished before it could be killed"
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    written = _parts(store)
    assert len(written) >= 3
    model = bj.models.driven_pendulum()
    resumed = bj.basin_stability(
        model, PAPER_RANGES, N, seed=SEED, progress=False, store=store, **SMALL_BATCHES
    )
    assert len(_parts(store)) > len(written)  # it integrated the rest, not everything
    fresh = bj.basin_stability(model, PAPER_RANGES, N, seed=SEED, progress=False, **SMALL_BATCHES)
    xr.testing.assert_identical(resumed, fresh)
    # And a run of the complete store integrates nothing and gives the same again.
    before = _parts(store)
    again = bj.basin_stability(
        model, PAPER_RANGES, N, seed=SEED, progress=False, store=store, **SMALL_BATCHES
    )
    assert _parts(store) == before
    xr.testing.assert_identical(again, fresh)


def _snapshot(path):
    return {p: (path / p).read_bytes() for p in sorted(os.listdir(path))}


def test_store_of_another_run_is_refused_untouched(tmp_path):
    store = tmp_path / "s"
    model = bj.models.driven_pendulum()
    bj.basin_stability(model, PAPER_RANGES, 100, seed=1, progress=False, store=store)
    before = _snapshot(store)
    with pytest.raises(StoreMismatch, match="seed: store has 1, this call 2"):
        bj.basin_stability(model, PAPER_RANGES, 100, seed=2, progress=False, store=store)
    with pytest.raises(StoreMismatch, match="param_T"):
        bj.basin_stability(
            bj.models.driven_pendulum(T=0.4), PAPER_RANGES, 100, seed=1, progress=False, store=store
        )
    with pytest.raises(StoreMismatch, match="setting_max_blocks"):
        bj.basin_stability(
            model, PAPER_RANGES, 100, seed=1, progress=False, store=store, max_blocks=100
        )
    assert _snapshot(store) == before


def test_damaged_or_foreign_store_is_refused_untouched(tmp_path):
    store = tmp_path / "s"
    model = bj.models.driven_pendulum()
    bj.basin_stability(model, PAPER_RANGES, 100, seed=1, progress=False, store=store)
    part = store / _parts(store)[0]
    part.write_bytes(part.read_bytes()[:200])  # truncated, as by a failing disk
    before = _snapshot(store)
    with pytest.raises(StoreMismatch, match="damaged"):
        bj.basin_stability(model, PAPER_RANGES, 100, seed=1, progress=False, store=store)
    assert _snapshot(store) == before
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("mine")
    with pytest.raises(StoreMismatch, match="not a basinjax store"):
        bj.basin_stability(model, PAPER_RANGES, 100, seed=1, progress=False, store=foreign)
    assert _snapshot(foreign) == {"notes.txt": b"mine"}
