"""The typed attractor description (issue #20): an immutable record that templates
read as they read the dict it replaced, with the same keys present and absent."""

import dataclasses
import json
import math
import pickle

import jax.numpy as jnp
import numpy as np
import pytest

import basinjax as bj
from basinjax._identify.attractor import Attractor, Kind
from basinjax.models import pendulum


def _record(**more) -> Attractor:
    return Attractor(
        kind="periodic", period=2, winding={"phi": 0.5}, lo={"x": -1.0, "phi": 0.0},
        hi={"x": 1.0, "phi": 0.0}, **more,
    )  # fmt: skip


def test_kind_values_are_the_strings_templates_compare_with():
    assert [k.value for k in Kind] == [
        "fixed_point", "periodic", "rotation", "limit_cycle", "chaotic", "quasiperiodic",
        "irregular", "transient",
    ]  # fmt: skip
    d = _record()
    assert d.kind is Kind.PERIODIC and d["kind"] == "periodic"
    assert d["kind"] in ("periodic", "fixed_point") and f"{d['kind']}" == "periodic"
    assert json.dumps(d["kind"]) == '"periodic"'
    with pytest.raises(ValueError):
        _record().replace(kind="spiral")


def test_absent_fields_are_absent_keys():
    d = _record(mean={"cos(phi)": 0.5}, stable=math.nan, events=[1.0, 0.0])
    assert "mean" in d and "std" not in d and "lyapunov" not in d
    assert "stable" in d and math.isnan(d["stable"])  # NaN is a value: present
    assert d.get("period_time", math.nan) != d.get("period_time", math.nan)  # NaN default
    assert d.get("std") is None and d.get("std", 7) == 7 and d.std is None
    with pytest.raises(KeyError):
        d["lyapunov_max"]
    with pytest.raises(KeyError):
        d["no such key"]
    assert list(d) == ["kind", "period", "winding", "lo", "hi", "mean", "events", "stable"]
    assert dict(d)["lo"] == {"x": -1.0, "phi": 0.0} and len(d) == 8
    assert d["events"] == [1.0, 0.0] and tuple(d["events"]) == (1.0, 0.0)


def test_record_is_immutable():
    d = _record(events=[1.0, 0.0], event_min=[{"x": 0.1}])
    with pytest.raises(dataclasses.FrozenInstanceError):
        d.kind = Kind.ROTATION
    with pytest.raises(TypeError):
        d["kind"] = "rotation"
    with pytest.raises(TypeError):
        d.lo["x"] = 5.0
    with pytest.raises(TypeError):
        d["winding"].update(phi=1.0)
    with pytest.raises(TypeError):
        d.events.append(2.0)
    with pytest.raises(TypeError):
        d.event_min[0]["x"] = 0.0
    e = d.replace(kind="rotation", lyapunov_max=-0.1)
    assert e.kind is Kind.ROTATION and e["lyapunov_max"] == -0.1
    assert d.kind is Kind.PERIODIC and "lyapunov_max" not in d  # the original is unchanged
    assert dataclasses.replace(e, lyapunov_max=None).get("lyapunov_max") is None
    copy = dict(d.lo)
    copy["x"] = 5.0  # a copy is an ordinary dict
    assert d.lo["x"] == -1.0
    assert pickle.loads(pickle.dumps(d)) == d
    assert json.loads(json.dumps(dict(d)))["events"] == [1.0, 0.0]


def test_templates_see_what_the_result_reports():
    """Template predicates, written against dicts, get the record: the values they
    see are those the result Dataset reports, and the keys that apply to an
    autonomous rotation and fixed point are there, the others absent."""
    seen = []

    def record(name, kind):
        def predicate(d):
            seen.append(d)
            return d["kind"] == kind and d.get("winding_rate") is not None and "lo" in d

        return bj.AttractorTemplate(name, predicate)

    base = pendulum.driven_pendulum()
    templates = (record("rest", "fixed_point"), record("spin", "rotation"))
    model = bj.ODEModel(
        base.vector_field, base.names, args=base.args, angles=base.angles,
        settings=base.settings, templates=templates,
    )  # fmt: skip
    res = bj.basin_stability(model, pendulum.PAPER_RANGES, 150, seed=3, progress=False)
    assert set(res.attractor.values) == {"rest", "spin", "unresolved", "diverged"}
    for name, kind in (("rest", "fixed_point"), ("spin", "rotation")):
        d = next(d for d in seen if d["kind"] == kind)
        r = res.sel(attractor=name)
        assert str(r.kind.values) == d["kind"] and int(r.period) == d["period"]
        np.testing.assert_array_equal(r.orbit_min.values, list(d["lo"].values()))
        np.testing.assert_array_equal(r.orbit_max.values, list(d["hi"].values()))
        assert float(r.lyapunov_max) == d.get("lyapunov_max", math.nan)
        assert float(r.stable) == d["stable"] == 1.0
        assert float(r.winding_theta) == d["winding"]["theta"]
        assert int(r.family_dim) == d["family_dim"] == 0  # no symmetry: isolated
        present = {"kind", "period", "winding", "winding_rate", "lo", "hi", "lyapunov_max",
                   "lyapunov_error", "stable", "multipliers", "eigenvalues", "multiplier_max",
                   "newton_residual", "family_dim", "refined_state", "features"}  # fmt: skip
        if name == "spin":
            present.add("period_time")  # refined by Newton: its period in time units
        assert set(d) == present
        for absent in ("min", "mean", "max", "std", "events", "lyapunov", "event_min"):
            assert absent not in d and d.get(absent, "no") == "no"
        # The settle test's features by name, as the table matched them.
        assert set(d["features"]) == {"lo", "hi", "rate", "phase_lo", "phase_hi"}
        assert d["features"]["lo"] == list(d["lo"].values()) or d["kind"] == "rotation"


def test_forced_description_has_the_sample_statistics():
    """A forced model's periodic orbit: `min`, `mean`, `max` of the stroboscopic
    samples, no `winding_rate`, `period_time` or irregular statistics."""
    seen = []

    def f(t, y, a):
        return jnp.stack([y[1], -0.5 * y[1] - y[0] + jnp.cos(t)])

    def predicate(d):
        seen.append(d)
        return d["kind"] == "periodic" and d["period"] == 1

    model = bj.ODEModel(
        f, ("x", "v"), period=2 * math.pi, templates=(bj.AttractorTemplate("P", predicate),)
    )
    res = bj.basin_stability(model, {"x": (-1, 1), "v": (-1, 1)}, 40, seed=0, progress=False)
    assert list(res.attractor.values) == ["P", "unresolved", "diverged"]
    (d,) = seen
    assert {"min", "mean", "max"} <= set(d) and set(d["mean"]) == {"x", "v"}
    assert not {"winding_rate", "period_time", "std", "lyapunov", "events"} & set(d)
    assert d["min"]["x"] <= d["mean"]["x"] <= d["max"]["x"]
    assert float(res.sel(attractor="P").multiplier_max) == d["multiplier_max"] < 1


def test_a_saddle_that_many_trials_settled_on_is_flagged_not_reported():
    """Issue #21: trials only shadow a saddle; one holding more than SADDLE_SHARE of a
    run's trials is a contradiction, reported with `stable` unknown and the reason."""
    from basinjax import defaults
    from basinjax._run.finish import _contradicted_saddles

    def fp(stable):
        return Attractor(kind=Kind.FIXED_POINT, period=0, winding={}, lo={"x": 0.0},
                         hi={"x": 0.0}, stable=stable)  # fmt: skip

    n = 1000
    held = int(defaults.SADDLE_SHARE * n) + 1  # just above the share
    descs = [fp(0.0), fp(0.0), fp(1.0), None, None]
    counts = np.array([held, 3, n - held - 3, 0, 0])
    out = _contradicted_saddles(descs, counts)
    assert math.isnan(out[0]["stable"]) and "cannot do on a saddle" in out[0]["stability_note"]
    assert out[1]["stable"] == 0.0 and "stability_note" not in out[1]  # a few: shadowing
    assert out[2] is descs[2] and out[3] is None
