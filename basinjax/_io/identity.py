"""What decides a run's result, as short hashes: the model's code and its parameters.

A store (`_io/store.py`) records these and refuses a run whose model differs. The
code of each model function is identified by its jaxpr, traced for one abstract state
with the model's `args` closed over: the same computation gives the same jaxpr
whatever its source looks like, and a different one (another coefficient, another
term, another array captured from outside) gives another. Arrays captured as
constants are hashed by value.
"""

import functools as ft
import hashlib
import importlib.resources
import re
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from .._model import batch_field

# Object addresses can appear in printed jaxprs (e.g. a custom_jvp rule's repr) and
# differ between processes: they carry no meaning for the computation.
_ADDRESS = re.compile(r" at 0x[0-9a-fA-F]+")


def _hash(parts) -> str:
    h = hashlib.sha256()
    for p in parts:
        h.update(p if isinstance(p, bytes) else str(p).encode())
        h.update(b"\0")
    return h.hexdigest()[:16]


def _array_bytes(leaf) -> list:
    arr = np.asarray(leaf)
    if arr.dtype == object:  # not an array (a string, a function): its repr
        return [repr(leaf)]
    return [arr.dtype.str, arr.shape, np.ascontiguousarray(arr).tobytes()]


def tree_hash(tree) -> str:
    """Hash of a pytree's structure and of every leaf by value."""
    leaves, treedef = jax.tree_util.tree_flatten(tree)
    parts = [str(treedef)]
    for leaf in leaves:
        parts += _array_bytes(leaf)
    return _hash(parts)


def _code_hash(fn, *abstract) -> str:
    closed = jax.make_jaxpr(fn)(*abstract)
    parts = [_ADDRESS.sub("", str(closed.jaxpr))]
    for c in closed.consts:
        parts += _array_bytes(c)
    return _hash(parts)


_PRESENTATION = ("plot.py", "_plot", "_cli.py", "_cli_args.py", "models")
"""The parts of basinjax left out of `code_identity`: they draw, parse and name, and
decide nothing a store holds (a built-in model's code is identified by its own
jaxpr, `model_identity`)."""


def _sources(node, prefix: str = ""):
    """(path, file) of every .py file under `node` (a Path or importlib Traversable)
    outside `_PRESENTATION`."""
    for child in node.iterdir():
        rel = prefix + child.name
        if rel in _PRESENTATION or child.name == "__pycache__":
            continue
        if child.is_dir():
            yield from _sources(child, rel + "/")
        elif child.name.endswith(".py"):
            yield rel, child


@ft.cache
def code_identity(root: Path | None = None) -> str:
    """Hash of basinjax's source outside `_PRESENTATION` (in the package at `root`,
    default this one), file by file in a fixed order: a store written by other code
    is not resumed, even where the version string is the same (a development install
    between releases). "unknown" where the source cannot be read (an install of
    compiled files only): the version string alone then tells the code apart."""
    try:
        files = sorted(_sources(root or importlib.resources.files("basinjax")))
        return _hash(p for rel, f in files for p in (rel, f.read_bytes())) if files else "unknown"
    except OSError:
        return "unknown"


def model_identity(model, dtype) -> dict[str, str]:
    """`{"code_<function>": hash, "args": hash}` for every function the model has."""
    y = jax.ShapeDtypeStruct((model.dim,), dtype)
    t = jax.ShapeDtypeStruct((), dtype)
    a = model.args
    out = {
        "args": tree_hash(a),
        "code_vector_field": _code_hash(lambda t, y: model.vector_field(t, y, a), t, y),
    }
    batched = batch_field(model)
    if batched is not None:  # what the engine steps instead of the vmapped field
        Y = jax.ShapeDtypeStruct((model.dim, 2), dtype)
        out["code_batch_field"] = _code_hash(lambda t, Y: batched(t, Y, a), t, Y)
    if model.events is not None:
        j = jax.ShapeDtypeStruct((), jnp.int32)
        out["code_events"] = _code_hash(lambda y: model.events(y, a), y)
        out["code_reset"] = _code_hash(lambda y, j: model.reset(y, j, a), y, j)
    if model.constraint is not None:
        out["code_constraint"] = _code_hash(lambda y: model.constraint(y, a), y)
    if model.section is not None:
        out["code_section"] = _code_hash(lambda y: model.section(y, a), y)
    return out
