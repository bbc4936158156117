"""The lane pool's parts alone (issue #20, point 6): `refill` and `write` against
plain-Python references written from their contracts."""

import jax
import jax.numpy as jnp
import numpy as np

import basinjax as bj
from basinjax._engine import pool


def _model():
    return bj.ODEModel(lambda t, y, a: -y, ("x", "v"), name="decay")


def test_refill_gives_idle_lanes_the_next_trials_in_lane_order():
    rng = np.random.default_rng(0)
    with jax.enable_x64(True):
        s = bj.Settings().engine
        p = pool.empty_pool(_model(), s, 16, np.float64)
        busy = rng.random(16) < 0.5
        p = p._replace(idx=np.where(busy, 100 + np.arange(16), -1).astype(np.int32))
        idx = np.arange(32, dtype=np.int32) + 1000
        queue = pool.Queue(idx, rng.normal(size=(32, 2)), 9, s.max_blocks)
        for qpos in (0, 5, 9):
            new, q1 = jax.jit(pool.refill)(p, queue, jnp.int32(qpos))
            # reference: walk the lanes, each idle one takes the next real trial
            want, nxt = p.idx.copy(), qpos
            for lane in range(16):
                if want[lane] < 0 and nxt < 9:
                    want[lane], nxt = 1000 + nxt, nxt + 1
            np.testing.assert_array_equal(np.asarray(new.idx), want)
            assert int(q1) == nxt
            took = (want >= 1000) & (p.idx < 0)
            np.testing.assert_array_equal(np.asarray(new.y)[took], queue.y0[want[took] - 1000])
            np.testing.assert_array_equal(np.asarray(new.k)[took], 0)
            assert np.isnan(np.asarray(new.ring.end)[took]).all()


def test_write_packs_the_finished_lanes_after_those_already_written():
    rng = np.random.default_rng(1)
    with jax.enable_x64(True):
        model, s = _model(), bj.Settings().engine
        p = pool.empty_pool(model, s, 8, np.float64)
        shapes = pool.feature_shapes(pool.Layout.of(model), s, p.ring, p.acc)
        out = pool._empty_finished(shapes, 20, 2, jnp.float64)
        expect = []
        for _ in range(3):
            done = rng.random(8) < 0.4
            idx = rng.integers(0, 10**6, 8).astype(np.int32)
            noise = lambda a: jnp.asarray(rng.normal(size=(8, *a.shape))).astype(a.dtype)  # noqa: E731
            feats = jax.tree.map(noise, shapes)
            status, blocks = jnp.full(8, 2, jnp.int32), jnp.arange(8, dtype=jnp.int32)
            final = jnp.asarray(rng.normal(size=(8, 2)))
            rows = pool.Finished(idx, status, blocks, feats, final, None)
            out = jax.jit(pool.write)(out, jnp.asarray(done), rows)
            expect += [(int(idx[i]), np.asarray(rows.final)[i]) for i in range(8) if done[i]]
        c = int(out.count)
        assert c == len(expect)
        np.testing.assert_array_equal(np.asarray(out.idx)[:c], [e[0] for e in expect])
        np.testing.assert_array_equal(np.asarray(out.final)[:c], np.stack([e[1] for e in expect]))
        assert (np.asarray(out.idx)[c:] == -1).all()
