"""Mixed-integer N-RoSy fields (Bommes, Zimmer and Kobbelt 2009, "Mixed-integer
quadrangulation", section 4).

Every face f has an angle ``theta_f`` and every adjacency a = (f, g) an integer period
jump ``p_a``; the smoothness energy is

    E = sum_a w_a (theta_g - theta_f - gamma_a - 2 pi p_a / N)^2,

gamma the connection's angle and w the harmonic weights. Hard constraints fix the angles
of their faces. Period jumps on a spanning forest whose trees each hold one fixed face
are set to zero (the subtree below a tree edge can turn by whole periods instead). The
other jumps are rounded greedily: solve the relaxed (real) problem, round the jumps that
are nearest to an integer, fix them, solve again, until every jump is an integer.

Example: the mixed-integer field's singularities obey Poincare-Hopf

>>> import numpy as np
>>> import core
>>> torus = core.read_mesh("../shared/data/torus.obj")
>>> mesh = core.TriMesh(torus.V, torus.F)
>>> bundle = core.FaceTangentBundle(mesh)
>>> result = core.mixed_integer_field(bundle, 4)
>>> int(result.field.sing_indices.sum()) == 4 * mesh.euler_characteristic
True
"""

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ._trees import spanning_forest
from .errors import FieldError
from .field import CartesianField, constraint_vectors
from .linear_solvers import factorize
from .matching import principal_matching


@dataclass(frozen=True, eq=False)
class MixedIntegerField:
    """Result of :func:`mixed_integer_field`.

    Attributes
    ----------
    field : CartesianField, raw unit N-RoSy with its principal matching.
    angles : (n_spaces,) float64, ``theta``.
    period_jumps : (nA,) int64, ``p``.
    energy : float, E at the integer solution.
    n_solves : int, linear solves used by the greedy rounding.
    """

    field: CartesianField
    angles: np.ndarray
    period_jumps: np.ndarray
    energy: float
    n_solves: int


def _forest_with_roots(n, adjacency, roots, component):
    """Spanning forest of the adjacency graph with a tree for every root (and one for
    every component without a root, rooted at its first space). Returns (nA,) bool of
    tree adjacencies and the roots used."""
    has_root = np.zeros(component.max() + 1, dtype=bool)
    has_root[component[roots]] = True
    first = np.full(component.max() + 1, n, dtype=np.int64)
    np.minimum.at(first, component, np.arange(n))
    all_roots = np.r_[roots, first[~has_root]].astype(np.int64)
    hub = n
    edges = np.r_[adjacency, np.stack([np.full(all_roots.size, hub), all_roots], axis=1)]
    _, parent_edge = spanning_forest(n + 1, edges, roots=[hub])
    tree = np.zeros(len(adjacency), dtype=bool)
    used = parent_edge[parent_edge >= 0]
    tree[used[used < len(adjacency)]] = True
    return tree, all_roots


def mixed_integer_field(bundle, N=4, spaces=(), vectors=None, batch=0.05, progress=None):
    """Smoothest N-RoSy in the angle / period-jump formulation, by greedy rounding.

    Parameters
    ----------
    bundle : TangentBundle
    N : int
    spaces : (k,) int64
        Hard-constrained spaces. Without constraints the first space of every component has
        angle 0 (the energy does not change under a global rotation, so nothing is lost).
    vectors : (k,) complex128 or (k, 3) float64
        Their directions.
    batch : float in (0, 1]
        Fraction of the still-real jumps rounded per solve (the nearest to an integer
        first); a single jump per solve is Bommes et al.'s original greedy order.
    progress : callable(fraction, text), optional
        Called before every solve; an exception it raises stops the rounding.

    Returns
    -------
    MixedIntegerField
    """
    N = int(N)
    if N < 1:
        raise FieldError(f"N must be at least 1, got {N}.")
    if not 0 < batch <= 1:
        raise FieldError("batch must be in (0, 1].")
    n, nA = bundle.n_spaces, len(bundle.adjacency)
    spaces, vectors = constraint_vectors(bundle, spaces, vectors, distinct=True)
    component = np.maximum(bundle.space_component, 0)
    tree, roots = _forest_with_roots(n, bundle.adjacency, spaces, component)
    theta_fixed = np.zeros(roots.size)
    theta_fixed[: spaces.size] = np.angle(vectors) if spaces.size else 0.0

    # unknowns: theta (n) then p (nA); residual D x - gamma
    f, g = bundle.adjacency[:, 0], bundle.adjacency[:, 1]
    rows = np.arange(nA)
    D = sp.coo_matrix(
        (np.r_[-np.ones(nA), np.ones(nA), np.full(nA, -2 * np.pi / N)],
         (np.r_[rows, rows, rows], np.r_[f, g, n + rows])),
        shape=(nA, n + nA),
    ).tocsr()
    w = bundle.connection_weights
    gamma = np.angle(bundle.connection)
    A = (D.T @ sp.diags(w) @ D).tocsr()
    rhs = D.T @ (w * gamma)

    value = np.zeros(n + nA)
    known = np.zeros(n + nA, dtype=bool)
    value[roots], known[roots] = theta_fixed, True
    known[n + np.flatnonzero(tree)] = True  # zero jumps on the forest
    integer = n + np.flatnonzero(~tree)
    n_solves = 0
    while True:
        if progress is not None:
            done = 1.0 - np.count_nonzero(~known[integer]) / max(integer.size, 1)
            progress(done, f"rounding period jumps ({n_solves} solves)")
        free = np.flatnonzero(~known)
        x = value.copy()
        if free.size:
            kn = np.flatnonzero(known)
            b = rhs[free] - A[free][:, kn] @ value[kn]
            x[free] = factorize(A[free][:, free].tocsc()).solve(b)
            n_solves += 1
        open_ints = integer[~known[integer]]
        if open_ints.size == 0:
            value = x
            break
        distance = np.abs(x[open_ints] - np.rint(x[open_ints]))
        count = max(1, int(np.ceil(batch * open_ints.size)))
        pick = open_ints[np.argsort(distance, kind="stable")[:count]]
        value[pick], known[pick] = np.rint(x[pick]), True
    theta, p = value[:n], np.rint(value[n:]).astype(np.int64)
    residual = D @ np.r_[theta, p] - gamma
    energy = float(np.sum(w * residual ** 2))
    raw = np.exp(1j * (theta[:, None] + 2 * np.pi * np.arange(N)[None, :] / N))
    field = principal_matching(CartesianField.from_raw(bundle, raw))
    return MixedIntegerField(field, theta, p, energy, n_solves)


def rosy_smoothness(field):
    """Angle smoothness ``sum_a w_a (effort_a / N)^2`` of an N-RoSy under its principal
    matching: the energy :func:`mixed_integer_field` minimises, for any N-RoSy.

    Parameters
    ----------
    field : CartesianField

    Returns
    -------
    float
    """
    if field.matching is None:
        field = principal_matching(field)
    return float(np.sum(field.bundle.connection_weights * (field.effort / field.N) ** 2))
