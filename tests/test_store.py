"""Resumable runs: a store never mixes runs, loses trials or hangs (issue 11, points 1-5).

Every interrupted run here resumes to exactly the uninterrupted result
(`xarray.testing.assert_identical`): labels, counts and the attractor table.
"""

import json
import pathlib
import re
import signal
import subprocess
import sys
import textwrap
import time
import warnings

import jax.numpy as jnp
import numpy as np
import pytest
import xarray as xr
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import basinjax as bj
from basinjax._io.store import INDEX, Store, StoreInUse, StoreMismatch
from basinjax.models.pendulum import PAPER_RANGES

N, SEED = 3000, 21
SMALL_BATCHES = {"chunk_size": 64, "lanes": 16}

# A child process running the call under test; `slow_writes` makes every part write
# take 0.3 s (a slow disk), so that a signal can be sent while one is in progress.
SCRIPT = textwrap.dedent(
    f"""
    import sys, time
    import numpy as np
    import basinjax as bj
    from basinjax.models.pendulum import PAPER_RANGES
    if sys.argv[2] == "slow_writes":
        savez = np.savez
        np.savez = lambda *a, **k: (time.sleep(0.3), savez(*a, **k))[1]
    bj.basin_stability(bj.models.driven_pendulum(), PAPER_RANGES, {N}, seed={SEED},
                       progress=False, store=sys.argv[1], **{SMALL_BATCHES!r})
    """
)


def _spawn(store, mode="plain"):
    return subprocess.Popen([sys.executable, "-c", SCRIPT, str(store), mode])


def _parts(path):
    return sorted(p.name for p in path.glob("part-*.npz")) if path.exists() else []


def _is_merged(name: str) -> bool:
    """A merged part, `part-<run>-c<seq>.npz`: tested on the sequence field alone (the
    run id is random hex and may itself begin with "c": one run in 16 did)."""
    return re.fullmatch(r"part-[0-9a-f]+-c\d+\.npz", name) is not None


def _listed(path):
    f = path / INDEX
    if not f.exists():
        return []
    return sorted(json.loads(line)["name"] for line in f.read_text().splitlines())


def _merged_from(part):
    with np.load(part) as z:
        return z["merged_from"].tolist()


def _resume(store):
    return bj.basin_stability(
        bj.models.driven_pendulum(),
        PAPER_RANGES,
        N,
        seed=SEED,
        progress=False,
        store=store,
        **SMALL_BATCHES,
    )


@pytest.fixture(scope="module")
def fresh():
    return bj.basin_stability(
        bj.models.driven_pendulum(), PAPER_RANGES, N, seed=SEED, progress=False, **SMALL_BATCHES
    )


def _wait_for(cond, proc, timeout=300):
    deadline = time.time() + timeout
    while not cond() and time.time() < deadline and proc.poll() is None:
        time.sleep(0.01)


def test_sigkill_then_resume_equals_uninterrupted_and_a_second_writer_is_refused(tmp_path, fresh):
    store = tmp_path / "run.store"
    proc = _spawn(store)
    _wait_for(lambda: len(_parts(store)) >= 3, proc)
    assert proc.poll() is None, "the run finished before it could be interrupted"
    # Issue 11.2: a second process on the same store is refused, not interleaved.
    with pytest.raises(StoreInUse, match="in use by another process"):
        _resume(store)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    written = _parts(store)
    resumed = _resume(store)  # the dead process's lock is gone with it
    # It read the dead process's parts back and integrated only the rest; at its end
    # every small part was merged into one (issue 22.13).
    (merged,) = _parts(store)
    assert set(written) < set(_merged_from(store / merged))
    xr.testing.assert_identical(resumed, fresh)
    # A complete store integrates nothing and gives the same again.
    before = _parts(store)
    xr.testing.assert_identical(_resume(store), fresh)
    assert _parts(store) == before == _listed(store)


def test_ctrl_c_during_a_part_write_exits_promptly_and_resumes(tmp_path, fresh):
    """Issue 11.4: SIGINT while a part is being written (a `.tmp` file present)."""
    store = tmp_path / "run.store"
    proc = _spawn(store, "slow_writes")
    _wait_for(lambda: len(_parts(store)) >= 2 and any(store.glob("*.tmp")), proc)
    assert proc.poll() is None and any(store.glob("*.tmp"))
    sent = time.time()
    proc.send_signal(signal.SIGINT)
    rc = proc.wait(timeout=60)  # a hang fails here, not the whole suite
    assert time.time() - sent < 20 and rc != 0
    assert not list(store.glob("*.tmp"))  # the write finished before the interrupt
    assert _parts(store) == _listed(store)  # every part listed, every listed part there
    xr.testing.assert_identical(_resume(store), fresh)


def _snapshot(path):
    return {p.name: p.read_bytes() for p in sorted(path.iterdir()) if p.name != ".lock"}


def _oscillator(damping, stiffness, **extra):
    def vf(t, y, a):
        return jnp.stack([y[1], -damping * y[1] + stiffness * y[0] - y[0] ** 3])

    return bj.ODEModel(vf, ("x", "v"), **extra)


RANGES = {"x": (-2.0, 2.0), "v": (-2.0, 2.0)}


def test_a_store_identifies_the_models_code_and_array_args(tmp_path):
    """Issue 11.1: a store of one vector field refuses another, even half-written."""
    store = tmp_path / "s"
    vf_a = _oscillator(0.3, 1.0)
    res_a = bj.basin_stability(vf_a, RANGES, 200, progress=False, store=store, **SMALL_BATCHES)
    assert res_a.sizes["attractor"] == 4  # two wells, then unresolved and diverged
    for part in _parts(store)[::2]:  # an interrupted run: half the parts gone
        (store / part).unlink()
    before = _snapshot(store)
    vf_b = _oscillator(0.6, 4.0)
    with pytest.raises(StoreMismatch, match="code_vector_field"):
        bj.basin_stability(vf_b, RANGES, 200, progress=False, store=store, **SMALL_BATCHES)
    assert _snapshot(store) == before
    # Array-valued args, and arrays captured from outside, are compared by value.
    arr = tmp_path / "a"

    def with_c(c):
        vf = lambda t, y, a: jnp.stack([y[1], -a["c"][0] * y[1] + y[0] - y[0] ** 3])  # noqa: E731
        return bj.ODEModel(vf, ("x", "v"), args={"c": jnp.array(c)})

    bj.basin_stability(
        with_c([0.3, 1.0]), RANGES, 16, progress=False, store=arr, max_blocks=48, diagnose=False
    )
    with pytest.raises(StoreMismatch, match="args"):
        bj.basin_stability(
            with_c([0.3, 2.0]), RANGES, 16, progress=False, store=arr, max_blocks=48, diagnose=False
        )
    closed = tmp_path / "c"

    def capturing(c):
        k = jnp.array(c)
        return bj.ODEModel(lambda t, y, a: jnp.stack([y[1], -k[0] * y[1] - y[0]]), ("x", "v"))

    short = {"progress": False, "store": closed, "max_blocks": 48, "diagnose": False}
    bj.basin_stability(capturing([0.3]), RANGES, 16, **short)
    with pytest.raises(StoreMismatch, match="code_vector_field"):
        bj.basin_stability(capturing([0.4]), RANGES, 16, **short)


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


def _small(store, **kw):
    return bj.basin_stability(
        bj.models.driven_pendulum(), PAPER_RANGES, 300, seed=3, progress=False, store=store,
        **SMALL_BATCHES, **kw,
    )  # fmt: skip


@pytest.fixture
def unmerged(monkeypatch):
    """Runs that leave their small parts unmerged, as a stopped run does."""
    monkeypatch.setattr(Store, "compact", lambda self: None)


def test_a_missing_part_is_found_and_its_trials_integrated_again(tmp_path, unmerged):
    """Issue 11.3: deleting a part from the middle; names never collide."""
    store = tmp_path / "s"
    full = _small(store)
    names = _parts(store)
    assert len(names) >= 4
    (store / names[len(names) // 2]).unlink()
    kept = _snapshot(store)
    with pytest.warns(UserWarning, match=r"lacks 1 part\(s\) it lists .* will be integrated again"):
        resumed = _small(store)
    xr.testing.assert_identical(resumed, full)
    after = _snapshot(store)
    assert all(after[k] == v for k, v in kept.items() if k.startswith("part-"))  # none replaced
    assert _parts(store) == _listed(store)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # complete again: no warning, nothing integrated
        xr.testing.assert_identical(_small(store), full)
    assert _snapshot(store) == after


def test_a_part_written_but_not_listed_is_kept(tmp_path):
    """A crash between a part's rename and its index line: the part is verified, kept."""
    store = tmp_path / "s"
    full = _small(store)
    lines = (store / INDEX).read_text().splitlines(keepends=True)
    (store / INDEX).write_text("".join(lines[:-1]) + lines[-1][:10])  # torn last line
    parts = _parts(store)
    xr.testing.assert_identical(_small(store), full)
    assert _parts(store) == parts == _listed(store)


def test_values_changed_inside_a_valid_part_are_refused(tmp_path):
    """Issue 11.5: two trials' features swapped in a readable part."""
    store = tmp_path / "s"
    _small(store)
    part = store / _parts(store)[0]
    with np.load(part) as z:
        arrays = dict(z)
    key = "features.regular.lo"  # features are stored leaf by leaf, by name
    assert not np.array_equal(arrays[key][0], arrays[key][1])
    arrays[key][[0, 1]] = arrays[key][[1, 0]]
    with open(part, "wb") as fh:
        np.savez(fh, **arrays)
    before = _snapshot(store)
    with pytest.raises(StoreMismatch, match="do not match its checksum"):
        _small(store)
    part.write_bytes(part.read_bytes()[:200])  # truncated, as by a failing disk
    with pytest.raises(StoreMismatch, match="damaged"):
        _small(store)
    assert set(_snapshot(store)) == set(before)


def test_counts_only_with_a_store_keeps_the_trials_on_disk(tmp_path):
    """Issue 11.10: keep_trials=False holds counts only; the store has every trial,
    and the same call with keep_trials=True reads them back without integrating."""
    store = tmp_path / "s"
    counts = _small(store, keep_trials=False)
    assert "trial" not in counts.dims
    with pytest.raises(ValueError, match="holds counts only"):
        bj.histogram_1d(counts, "theta")
    parts = _snapshot(store)
    full = _small(store)
    assert _snapshot(store) == parts  # nothing integrated
    xr.testing.assert_identical(full, _small(tmp_path / "other"))
    xr.testing.assert_identical(counts, full.drop_dims("trial"))


def test_foreign_directory_is_refused_untouched(tmp_path):
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("mine")
    with pytest.raises(StoreMismatch, match="not a basinjax store"):
        _small(foreign)
    assert _snapshot(foreign) == {"notes.txt": b"mine"}


@settings(
    max_examples=4,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)
@given(
    st.lists(
        st.tuples(
            st.sampled_from([signal.SIGKILL, signal.SIGINT]),
            st.integers(0, 20),  # parts written by this process before the signal
            st.floats(0.0, 0.05),  # and then a moment more
        ),
        min_size=1,
        max_size=3,
    )
)
def test_interrupted_at_random_moments_resumes_identically(tmp_path_factory, fresh, plan):
    """SIGKILL or SIGINT at random moments of a run (after a random number of parts
    and a random fraction of the next), resumed each time in a new process, then
    finished here: always the uninterrupted result."""
    store = tmp_path_factory.mktemp("prop") / "run.store"
    for sig, parts, extra in plan:
        start = len(_parts(store))
        proc = _spawn(store)
        _wait_for(lambda: len(_parts(store)) >= start + parts, proc)  # noqa: B023
        time.sleep(extra)
        if proc.poll() is None:
            proc.send_signal(sig)
        proc.wait(timeout=60)
    xr.testing.assert_identical(_resume(store), fresh)


def test_a_store_written_before_the_features_were_named_is_refused_by_its_format(tmp_path):
    """Issue #20: stores of format 2 (features as one flat array) are refused with a
    StoreMismatch that names the format, not misread."""
    store = tmp_path / "s"
    _small(store)
    manifest = store / "manifest.json"
    saved = json.loads(manifest.read_text())
    assert saved["format"] == "basinjax-store-3"
    manifest.write_text(json.dumps({**saved, "format": "basinjax-store-2"}))
    with pytest.raises(StoreMismatch, match="format: store has 'basinjax-store-2'"):
        _small(store)


def test_a_store_written_by_other_engine_code_is_refused(tmp_path):
    """A store holds features as the engine computed them: one written by other code
    of the parts that decide them is refused even where the version string is the
    same (a development install), and code elsewhere does not matter."""
    import shutil

    from basinjax._io.identity import code_identity

    copy = tmp_path / "pkg"
    shutil.copytree(pathlib.Path(bj.__file__).parent, copy,
                    ignore=shutil.ignore_patterns("__pycache__"))  # fmt: skip
    assert code_identity(copy) == code_identity()
    (copy / "plot.py").write_text((copy / "plot.py").read_text() + "\n# elsewhere\n")
    assert code_identity.__wrapped__(copy) == code_identity()
    pool = copy / "_engine" / "pool.py"
    pool.write_text(pool.read_text() + "\n# a change to the engine\n")
    changed = code_identity.__wrapped__(copy)
    assert changed != code_identity()
    store = tmp_path / "s"
    _small(store)
    manifest = store / "manifest.json"
    saved = json.loads(manifest.read_text())
    assert saved["code_basinjax"] == code_identity()
    manifest.write_text(json.dumps({**saved, "code_basinjax": "0" * 16}))
    before = _snapshot(store)
    with pytest.raises(StoreMismatch, match="code_basinjax: store has '0000000000000000'.*"
                       "other basinjax code"):  # fmt: skip
        _small(store)
    assert _snapshot(store) == before
    for part in ("_maps.py", "_run/basin_stability.py"):  # beyond the engine, too
        f = copy / part
        f.write_text(f.read_text() + "\n# a change\n")
        assert code_identity.__wrapped__(copy) not in (code_identity(), changed)
        changed = code_identity.__wrapped__(copy)
    assert code_identity.__wrapped__(tmp_path / "no-source") == "unknown"
    (tmp_path / "no-source").mkdir()
    assert code_identity.__wrapped__(tmp_path / "no-source") == "unknown"


def _no_store(**kw):
    return bj.basin_stability(
        bj.models.driven_pendulum(), PAPER_RANGES, 300, seed=3, progress=False,
        **SMALL_BATCHES, **kw,
    )  # fmt: skip


def test_parts_are_merged_as_the_run_goes_and_at_its_end(tmp_path, monkeypatch):
    """Issue 22.13: small parts merged once they pass a size, the rest at the end; the
    merged parts hold every trial once, and the result is that of a run without a store."""
    monkeypatch.setattr(bj.defaults, "STORE_COMPACT_BYTES", 20_000)  # ~5 batches
    store = tmp_path / "s"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        res = _small(store)
    names = _parts(store)
    assert 2 <= len(names) < 10 and all(_is_merged(n) for n in names)
    assert names == _listed(store)
    idx = np.concatenate([np.load(store / n)["idx"] for n in names])
    np.testing.assert_array_equal(np.sort(idx), np.arange(300))
    xr.testing.assert_identical(res, _no_store())
    before = _snapshot(store)
    xr.testing.assert_identical(_small(store), res)  # complete: read back, nothing new
    assert _snapshot(store) == before


class _Crash(Exception):
    pass


@pytest.mark.parametrize("stage", ["before the index lists it", "before the sources go"])
def test_a_crash_during_a_merge_resumes_identically(tmp_path, monkeypatch, stage):
    """The merged part is whole before the index changes, and the index before the small
    parts are deleted: a crash between the steps loses nothing and mixes nothing."""
    import basinjax._io.store as store_module

    store = tmp_path / "s"
    if stage == "before the index lists it":
        atomic = store_module._atomic_write

        def write(path, text):
            if path.name == INDEX:
                raise _Crash
            atomic(path, text)

        monkeypatch.setattr(store_module, "_atomic_write", write)
    else:
        monkeypatch.setattr(Store, "_delete", lambda self, names: (_ for _ in ()).throw(_Crash()))
    with pytest.raises(_Crash):
        _small(store)
    monkeypatch.undo()
    small = [n for n in _parts(store) if not _is_merged(n)]
    assert len(small) > 1 and any(_is_merged(n) for n in _parts(store))  # both on disk
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # nothing reported missing or integrated again
        resumed = _small(store)
    xr.testing.assert_identical(resumed, _no_store())
    (merged,) = _parts(store)
    assert _listed(store) == [merged] and set(_merged_from(store / merged)) == set(small)


def test_the_trials_left_by_a_store_go_in_equal_queues_in_index_order():
    """A resumed run (or one after a pilot) splits what is left evenly: full queues,
    each worker the same share, not index windows with holes (one worker would wait
    for the other at the end)."""
    from basinjax._run.collect import Done
    from basinjax._run.workers import pending_queues

    done = Done(10_000)
    rng = np.random.default_rng(4)
    finished = np.union1d(np.arange(900), rng.choice(10_000, 3_000, replace=False))
    done.mark(finished)
    left = np.setdiff1d(np.arange(10_000), finished)
    size, queues = pending_queues(done, 4096, 2, 512)
    queues = list(queues)
    assert size == 3584  # 6,373 left, two workers: 3,187 each, up to a multiple of 512
    np.testing.assert_array_equal(np.concatenate(queues), left)
    assert [len(q) for q in queues[:-1]] == [size] * (len(queues) - 1)
    assert 0 < len(queues[-1]) <= size
