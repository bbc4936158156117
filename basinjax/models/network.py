"""Networks of phase oscillators built from a graph: Kuramoto, swing equation, or a
node of your own, with the coupling vectorised over the graph.

    kuramoto:  theta_i' = omega_i + K sum_j A_ij sin(theta_j - theta_i)
    swing:     phi_i' = w_i,
               H_i w_i' = P_i - alpha_i w_i + K sum_j A_ij sin(phi_j - phi_i)

The swing equation (second-order Kuramoto model) is the power-grid model of Menck,
Heitzig, Marwan and Kurths (2013), "How basin stability complements the
linear-stability paradigm", Nature Physics 9, 89-92, and of Menck, Heitzig, Kurths
and Schellnhuber (2014), "How dead ends undermine power grid stability", Nature
Communications 5, 3969 (unit inertia H_i = 1 there). A_ij is the weight with which
node i feels node j (symmetric for an undirected graph).

The coupling sum_j A_ij sin(theta_j - theta_i) is computed either densely, as
cos(theta_i) (A sin theta)_i - sin(theta_i) (A cos theta)_i (two matrix-vector
products, no N x N sines), or over the edge list with `jax.ops.segment_sum` (sparse
graphs: work proportional to the edges). Parameters are arrays in `args`, so
`with_args`, `sweep` and `continuation` change them without rebuilding the graph.
"""

from collections.abc import Mapping

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .. import defaults
from .._model import ODEModel

NODES = ("kuramoto", "swing")
"""The built-in node dynamics."""

_COORDS = {"kuramoto": ("theta",), "swing": ("phi", "w")}
_TEX = {"theta": r"\theta", "phi": r"\varphi", "w": r"\omega"}
_PARAMS = {"kuramoto": ("frequency",), "swing": ("power", "damping", "inertia")}


class _Field(eqx.Module):
    """The network's vector field for one state (the graph's structure is static: two
    networks of the same structure share one compiled program)."""

    node: object = eqx.field(static=True)  # "kuramoto", "swing" or the user's function
    size: int = eqx.field(static=True)  # nodes
    dim: int = eqx.field(static=True)  # coordinates per node
    src: tuple[int, ...] | None = eqx.field(static=True, default=None)  # None: dense
    dst: tuple[int, ...] | None = eqx.field(static=True, default=None)
    params: tuple[str, ...] = eqx.field(static=True, default=())  # the user's node args

    def flow(self, phase, a):
        """K sum_j A_ij sin(phase_j - phase_i), for every node i: phases (node,), or
        (node, lane) for a batch, lanes last (the same sums lane by lane)."""
        if self.src is None:
            A = a["adjacency"]
            s, c = jnp.sin(phase), jnp.cos(phase)
            out = c * (A @ s) - s * (A @ c)
        else:
            src, dst = np.asarray(self.src), np.asarray(self.dst)
            weight = _over_lanes(a["weight"]) if phase.ndim == 2 else a["weight"]
            terms = weight * jnp.sin(phase[src] - phase[dst])
            out = jax.ops.segment_sum(terms, dst, num_segments=self.size)
        return a["coupling"] * out

    @property
    def basinjax_batch_field(self):
        """The field of a batch of states (state, lane), lanes last, which the engine's
        batch loop calls (`_engine.step._batch_field`), or None (a user's node
        function: vmapped there). Written for the batch rather than vmapped: under
        `vmap` the gathers and sums over the graph ran lane-major and every RK4 stage
        transposed its slopes back, 1.7-1.9x slower on a 100-node grid
        (benchmarks/README.md). On a CPU the values are the vmapped field's, bit for
        bit (`tests/test_network.py`). Built-in nodes are autonomous: `t` (one per
        lane) is not used."""
        return self._batched if self.node in NODES else None

    def adjacency(self, a) -> np.ndarray:
        """The weighted adjacency A (node, node), A_ij the weight with which node i
        feels node j, dense whichever way the coupling is computed."""
        if self.src is None:
            return np.asarray(a["adjacency"], np.float64)
        A = np.zeros((self.size, self.size))
        np.add.at(A, (np.asarray(self.dst), np.asarray(self.src)), np.asarray(a["weight"]))
        return A

    def basinjax_energy(self, a) -> dict | None:
        """What a swing network's energy function is made of, for the energy capture
        (`_linear/energy.py`): each undirected edge once (`src` < `dst`) with its
        weight K A_ij, and the nodes' power, damping and inertia; None for other
        nodes or a graph whose weights are not symmetric (then there is none)."""
        if self.node != "swing":
            return None
        n, A = self.size, self.adjacency(a)
        if not np.array_equal(A, A.T):
            return None
        src, dst = np.nonzero(np.triu(A, 1))
        node = lambda k: np.broadcast_to(np.asarray(a[k], np.float64), (n,))  # noqa: E731
        return {
            "src": src, "dst": dst, "weight": float(a["coupling"]) * A[src, dst],
            "power": node("power"), "damping": node("damping"), "inertia": node("inertia"),
        }  # fmt: skip

    def _batched(self, t, Y, a):
        n = self.size
        col = lambda k: _over_lanes(a[k])  # noqa: E731
        if self.node == "kuramoto":
            return col("frequency") + self.flow(Y, a)
        phi, w = Y[:n], Y[n:]
        dw = (col("power") - col("damping") * w + self.flow(phi, a)) / col("inertia")
        return jnp.concatenate([w, dw])

    def __call__(self, t, y, a):
        n = self.size
        if self.node == "kuramoto":
            return a["frequency"] + self.flow(y, a)
        if self.node == "swing":
            phi, w = y[:n], y[n:]
            dw = (a["power"] - a["damping"] * w + self.flow(phi, a)) / a["inertia"]
            return jnp.concatenate([w, dw])
        x = y.reshape(self.dim, n)
        p = {k: a[k] for k in self.params}
        out = jax.vmap(self.node, in_axes=(None, 1, 0, 0))(t, x, self.flow(x[0], a), p)
        return out.T.reshape(-1)


def _over_lanes(x):
    """A node parameter (node,) as a column over the lanes (a number as it is)."""
    x = jnp.asarray(x)
    return x[:, None] if x.ndim == 1 else x


def _as_matrix(adjacency):
    """(N, dense array or None, (dst, src, weight) of the nonzero off-diagonal
    entries): numpy arrays, scipy.sparse matrices and networkx graphs."""
    if type(adjacency).__module__.split(".")[0] == "networkx":
        import networkx as nx

        adjacency = nx.to_scipy_sparse_array(adjacency, weight="weight", format="coo")
    if hasattr(adjacency, "tocoo") and hasattr(adjacency, "nnz"):  # scipy.sparse
        m = adjacency.tocoo()
        shape, (dst, src, weight) = m.shape, (m.row, m.col, np.asarray(m.data))
        dense = None
    else:
        try:
            dense = np.asarray(adjacency, dtype=np.float64)
        except (TypeError, ValueError):
            raise TypeError(
                "`adjacency` must be a square array, a scipy.sparse matrix or a networkx "
                f"graph; got {type(adjacency).__name__}."
            ) from None
        shape = dense.shape
        dst, src = np.nonzero(dense) if dense.ndim == 2 else (None, None)
        weight = dense[dst, src] if dense.ndim == 2 else None
    if len(shape) != 2 or shape[0] != shape[1] or shape[0] < 2:
        raise ValueError(f"`adjacency` must be a square matrix of >= 2 nodes; got shape {shape}.")
    weight = np.asarray(weight, dtype=np.float64)
    if not np.isfinite(weight).all():
        raise ValueError("`adjacency` must be finite (no NaN or inf weights).")
    off = dst != src  # a self-loop adds sin(0) = 0: left out
    return int(shape[0]), dense, (dst[off], src[off], weight[off])


def _node_array(value, name: str, size: int, *, positive: bool = False) -> np.ndarray:
    """A node parameter as an array of `size` (a number is the same on every node)."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise TypeError(f"`{name}` must be a number or {size} numbers; got {value!r}.") from None
    if arr.ndim == 0:
        arr = np.full(size, float(arr))
    if arr.shape != (size,):
        raise ValueError(
            f"`{name}` must be a number or one value per node ({size}); got shape {arr.shape}."
        )
    if not np.isfinite(arr).all():
        raise ValueError(f"`{name}` must be finite; got {value!r}.")
    if positive and not (arr > 0).all():
        raise ValueError(f"`{name}` must be positive on every node; got {value!r}.")
    return arr


def _structure(adjacency, sparse):
    """(N, field keywords, args of the coupling) for the dense or the sparse path."""
    size, dense, (dst, src, weight) = _as_matrix(adjacency)
    if sparse is None:
        few = len(weight) <= defaults.NETWORK_SPARSE_DENSITY * size * size
        sparse = size > defaults.NETWORK_DENSE_MAX_NODES and few
    if not isinstance(sparse, bool):
        raise TypeError(f"`sparse` must be True, False or None (choose); got {sparse!r}.")
    if sparse:
        order = np.lexsort((src, dst))  # by receiving node: a stable, sorted edge list
        keys = {"src": tuple(int(i) for i in src[order]),
                "dst": tuple(int(i) for i in dst[order])}  # fmt: skip
        return size, keys, {"weight": weight[order]}
    if dense is None:
        dense = np.zeros((size, size))
        np.add.at(dense, (dst, src), weight)
    dense = dense.copy()
    np.fill_diagonal(dense, 0.0)
    return size, {}, {"adjacency": dense}


def _node_spec(node, coords, params, size: int):
    """(field node, coordinate prefixes, node-parameter args) of a user's node."""
    if not callable(node):
        raise ValueError(f"`node` must be one of {NODES} or a function; got {node!r}.")
    if coords is None or isinstance(coords, str) or not len(coords):
        raise ValueError(
            "a node function needs `coords`, its coordinates' names, the phase first "
            f"(e.g. coords=('phi', 'w')); got {coords!r}."
        )
    if not isinstance(params or {}, Mapping):
        raise TypeError(f"`params` must be a dict name -> per-node values; got {params!r}.")
    reserved = {"coupling", "adjacency", "weight"} & set(params or {})
    if reserved:
        raise ValueError(f"`params` must not use the reserved names {sorted(reserved)}.")
    args = {str(k): _node_array(v, f"params[{k!r}]", size) for k, v in (params or {}).items()}
    return node, tuple(str(c) for c in coords), args


def network(
    adjacency,
    node="swing",
    *,
    power=0.0,
    damping=defaults.NETWORK_DAMPING,
    inertia=1.0,
    frequency=0.0,
    coupling=1.0,
    coords=None,
    params=None,
    sparse: bool | None = None,
    name: str = "network",
    settings=None,
) -> ODEModel:
    """A network of oscillators on a graph, as an `ODEModel`.

    **Arguments:**

    - `adjacency`: the graph: a square numpy array (`A[i, j]`, the weight with which
        node i feels node j; symmetric for an undirected graph), a `scipy.sparse`
        matrix, or a networkx graph (its `"weight"` edge attribute, 1 where absent).
        The diagonal is ignored.
    - `node`: `"swing"` (state `phi0..phi{N-1}, w0..w{N-1}`), `"kuramoto"` (state
        `theta0..theta{N-1}`), or a function `node(t, x, flow, p) -> dx/dt` of one
        node: `x` its coordinates (named by `coords`, the phase first), `flow` =
        `coupling * sum_j A_ij sin(x_j[0] - x_i[0])`, `p` its entries of `params`.
    - `power`: P_i, the swing equation's power (a number is the same on every node,
        an array gives one value per node, as for the next three).
    - `damping`: alpha_i (default 0.1), the swing equation's.
    - `inertia`: H_i (default 1), the swing equation's.
    - `frequency`: omega_i, Kuramoto's natural frequencies.
    - `coupling`: K, a number multiplying every edge weight.
    - `coords`, `params`: a node function's coordinate names (e.g. `("phi", "w")`,
        the state is then `phi0..`, `w0..`) and its per-node parameters (a dict of
        numbers or arrays of N).
    - `sparse`: the coupling over the edge list (`True`) or by dense matrix products
        (`False`); `None` chooses: sparse above `NETWORK_DENSE_MAX_NODES` nodes when
        at most `NETWORK_SPARSE_DENSITY` of the entries are edges.
    - `name`, `settings`: as for `ODEModel`.

    **Returns:** an autonomous `ODEModel` whose phases are `angles`; `args` holds
    `coupling`, `adjacency` (dense) or `weight` (sparse, one per directed edge) and the
    node parameters as arrays, e.g. `model.with_args(power=P)`.

    **Raises:** `TypeError` / `ValueError` naming the argument: a non-square or
    non-finite `adjacency`, a node parameter of the wrong length, NaN, inertia <= 0.
    """
    size, keys, args = _structure(adjacency, sparse)
    if isinstance(coupling, bool) or np.ndim(coupling) != 0 or not np.isfinite(coupling):
        raise ValueError(f"`coupling` must be a finite number; got {coupling!r}.")
    args["coupling"] = np.asarray(float(coupling))
    if isinstance(node, str) and node in NODES:
        prefixes, fn, extra = _COORDS[node], node, ()
        given = {"power": power, "damping": damping, "inertia": inertia, "frequency": frequency}
        for key in _PARAMS[node]:
            args[key] = _node_array(given[key], key, size, positive=key == "inertia")
    else:
        fn, prefixes, user = _node_spec(node, coords, params, size)
        args |= user
        extra = tuple(user)
    field = _Field(fn, size, len(prefixes), params=extra, **keys)
    names = tuple(f"{c}{i}" for c in prefixes for i in range(size))
    return ODEModel(
        field,
        names,
        args=args,
        angles=names[:size],
        name=str(name),
        settings=settings,
        labels={f"{c}{i}": f"${_TEX.get(c, c)}_{{{i}}}$" for c in prefixes for i in range(size)},
    )


def laplacian(model: ODEModel) -> np.ndarray:
    """The weighted Laplacian L = diag(sum_j K A_ij) - K A of a `network` model."""
    A = _field_of(model).adjacency(model.args)
    return float(model.args["coupling"]) * (np.diag(A.sum(axis=1)) - A)


def _field_of(model) -> _Field:
    field = getattr(model, "vector_field", None)
    if not isinstance(field, _Field):
        raise TypeError(f"`model` must be built by `basinjax.models.network`; got {model!r}.")
    return field


def synchronous_state(model: ODEModel, guess=None, *, check: bool = True):
    """The synchronous state of a `network` model: its fixed point by Newton's method
    (`basinjax.fixed_point`) from the linearised power flow, and its stability.

    **Arguments:**

    - `model`: a `network` model (swing or Kuramoto; a node function needs `guess`).
    - `guess`: a state to start from. Default: the phases solving the linearised
        balance L theta = P (swing) or L theta = omega (Kuramoto), L the weighted
        Laplacian (`laplacian`), and zero frequencies.
    - `check`: raise unless Newton converged and the state is stable (the global
        phase shift, a neutral direction of every such network, left out).

    **Returns:** the `basinjax.Orbit` (`.state`, `.eigenvalues`, `.stable`), its
    phases wrapped to (-pi, pi].

    **Raises:** `ValueError` when `check` and there is no stable synchronous state
    near the guess (unbalanced power, coupling too weak for the load, ...).
    """
    import dataclasses

    from .. import fixed_point

    field = _field_of(model)
    if guess is None:
        if field.node not in NODES:
            raise ValueError("a network with a node function needs a `guess` of its state.")
        drive = model.args["power" if field.node == "swing" else "frequency"]
        theta = np.linalg.pinv(laplacian(model)) @ np.asarray(drive, float)
        guess = np.concatenate([theta, np.zeros(model.dim - field.size)])
    orbit = fixed_point(model, guess)
    if check and not (orbit.converged and orbit.stable):
        why = "did not converge" if not orbit.converged else "is not stable"
        raise ValueError(
            f"the synchronous state of {model.name} {why} (Newton residual "
            f"{orbit.residual:.3g}, largest eigenvalue real part "
            f"{float(np.max(orbit.eigenvalues.real)):.3g}): check that the power (or "
            "frequencies) sums to zero and that the coupling can carry it; or pass `guess`."
        )
    state = np.array(orbit.state, float)
    state[: field.size] = np.mod(state[: field.size] + np.pi, 2 * np.pi) - np.pi
    return dataclasses.replace(orbit, state=state)
