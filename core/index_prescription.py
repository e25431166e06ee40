"""Index prescription by trivial connections (Crane, Desbrun and Schroeder 2010).

Rotation angles ``delta`` (nA,) - the deviation of the field from parallel transport
across every adjacency - are the smallest, in ``sum_a w_a delta_a^2`` with the bundle's
connection weights, that make every cycle hold its prescribed index:

    H delta = 2 pi k / N - K

(H the cycle matrix, K the cycle curvatures, k the index numerators). The local
cycles and boundary loops of a component are dependent (their rows add up to zero,
their indices to N chi), so one row per component is left out; the indices must
then satisfy Poincare-Hopf. Integrating the angles gives a field whose principal
matching recovers the prescribed singularities wherever the rotations stay below
pi / N per adjacency: an index of a whole turn (numerator N) around a one-ring of
six faces exceeds that, and principal matching then sees it spread over several
singularities (aliasing, as in Directional's tutorial example 202).

Example: the singularities prescribed on the torus are the field's

>>> import numpy as np
>>> import core
>>> torus = core.read_mesh("../shared/data/torus.obj")
>>> mesh = core.TriMesh(torus.V, torus.F)
>>> bundle = core.FaceTangentBundle(mesh)
>>> result = core.index_prescription(bundle, 4, [0, 300], [1, -1])
>>> matched = core.principal_matching(result.field)
>>> sorted(zip(matched.sing_local_cycles.tolist(), matched.sing_indices.tolist()))
[(0, 1), (300, -1)]
"""

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from .errors import FieldError
from .field import CartesianField
from .linear_solvers import factorize
from .representations import rotation_to_raw


@dataclass(frozen=True, eq=False)
class IndexPrescription:
    """Result of an index prescription.

    Attributes
    ----------
    field : CartesianField          raw N-RoSy integrated from the rotation angles.
    rotation_angles : (nA,) float64
    cycle_indices : (n_cycles,) int64  the indices held (prescribed or chosen).
    error : float                   L-infinity error of the cycle constraints (radians).
    """

    field: CartesianField
    rotation_angles: np.ndarray
    cycle_indices: np.ndarray
    error: float


class IndexPrescriptionSolver:
    """Factorizations of ``H W^-1 H^T`` kept for repeated prescriptions on one bundle.

    Parameters
    ----------
    bundle : TangentBundle
    N : int
    groups : PolygonGroups, optional
        Adjacencies inside a polygon keep zero rotation (the polygon's triangles move
        rigidly), so the field can be stored once per polygon.
    """

    def __init__(self, bundle, N, groups=None):
        if int(N) < 1:
            raise FieldError(f"N must be at least 1, got {N}.")
        self.bundle, self.N = bundle, int(N)
        H = bundle.cycles.tocsr()
        w = bundle.connection_weights
        # cotangent weights (vertex bundles) can be <= 0; keep the norm positive definite
        w = np.maximum(w, 1e-3 * np.abs(w).mean()) if w.size else w
        self._H = H
        self._w_inv = 1.0 / w
        if groups is not None:
            self._w_inv[groups.internal] = 0.0  # infinitely stiff: no rotation inside a polygon
        self._row_component = self._cycle_components()
        self._dependent = self._dependent_rows()
        self._cache = {}

    def _cycle_components(self):
        """(n_cycles,) component of every cycle (through any space it visits)."""
        H = self._H.tocoo()
        adjacency_component = self.bundle.space_component[self.bundle.adjacency[:, 0]]
        comp = np.full(self._H.shape[0], -1, dtype=np.int64)
        comp[H.row] = adjacency_component[H.col]
        return comp

    def _dependent_rows(self):
        """One local-or-boundary cycle per component, and every cycle that crosses no
        adjacency (the boundary of a lone triangle), left out of the system."""
        tb = self.bundle
        k = tb.n_local_cycles + tb.n_boundary_cycles
        comp = self._row_component[:k]
        valid = np.flatnonzero(comp >= 0)
        last = np.full(self.bundle.mesh.n_components, -1, dtype=np.int64)
        np.maximum.at(last, comp[valid], valid)
        empty = np.flatnonzero(np.diff(self._H.indptr) == 0)
        return np.union1d(last[last >= 0], empty)

    def _factor(self, rows):
        key = rows.tobytes()
        if key not in self._cache:
            Hr = self._H[rows]
            A = (Hr @ sp.diags(self._w_inv) @ Hr.T).tocsc()
            self._cache[key] = (Hr, factorize(A) if len(rows) else None)
        return self._cache[key]

    def _solve_rows(self, rows, target):
        Hr, lu = self._factor(rows)
        if lu is None:  # no cycle constrains any rotation
            return np.zeros(self._H.shape[1])
        y = lu.solve(target[rows])
        return self._w_inv * (Hr.T @ y)

    def _rotation_rows(self):
        keep = np.ones(self.bundle.n_cycles, dtype=bool)
        keep[self._dependent] = False
        return np.flatnonzero(keep)

    def prepare_rotations(self):
        """Factorize the system of :meth:`smallest_rotations` now (e.g. in a worker
        thread, while something else is computed); returns self."""
        self._factor(self._rotation_rows())
        return self

    def smallest_rotations(self, cycle_change):
        """(nA,) float64 rotation angles of least ``sum w delta^2`` whose sums around the
        cycles are ``cycle_change`` (n_cycles,) radians. The change of every component's
        local cycles and boundary loops must add up to 0 (the left-out row follows)."""
        return self._solve_rows(self._rotation_rows(), np.asarray(cycle_change, dtype=np.float64))

    def solve(self, cycle_indices, free=None):
        """Rotation angles and field holding the given cycle indices.

        Parameters
        ----------
        cycle_indices : (n_cycles,) int
            Index numerator of every cycle (local, boundary loops, generators).
        free : (n_cycles,) bool, optional
            Boundary or generator cycles whose index is to be chosen: the nearest
            integer to what the other constraints give on its own.

        Returns
        -------
        IndexPrescription

        Raises FieldError when the indices of a closed component do not add up to N chi.
        """
        tb, N = self.bundle, self.N
        k = np.asarray(cycle_indices, dtype=np.int64).ravel().copy()
        if k.shape != (tb.n_cycles,):
            raise FieldError(f"Expected {tb.n_cycles} cycle indices, got {k.size}.")
        free = np.zeros(tb.n_cycles, dtype=bool) if free is None else np.asarray(free, dtype=bool).ravel()
        if np.any(free[: tb.n_local_cycles]):
            raise FieldError("Only boundary loops and generators can be left free.")
        curvature = tb.cycle_curvature
        keep = np.ones(tb.n_cycles, dtype=bool)
        keep[self._dependent] = False
        if free.any():
            target = 2 * np.pi * k / N - curvature
            rows = np.flatnonzero(keep & ~free)
            delta = self._solve_rows(rows, target)
            chosen = np.rint((self._H @ delta + curvature) * N / (2 * np.pi)).astype(np.int64)
            k[free] = chosen[free]
            self._fix_boundary_sums(k, free)
        self._check_poincare_hopf(k)
        target = 2 * np.pi * k / N - curvature
        delta = self._solve_rows(np.flatnonzero(keep), target)
        error = float(np.abs(self._H @ delta - target).max()) if tb.n_cycles else 0.0
        raw = rotation_to_raw(tb, delta, N)
        return IndexPrescription(CartesianField.from_raw(tb, raw), delta, k, error)

    def _sums(self, k):
        tb = self.bundle
        n = tb.n_local_cycles + tb.n_boundary_cycles
        comp = self._row_component[:n]
        valid = comp >= 0
        n_comp = tb.mesh.n_components
        return np.bincount(comp[valid], weights=k[:n][valid], minlength=n_comp).astype(np.int64)

    def _fix_boundary_sums(self, k, free):
        """Free boundary loops were rounded one by one; shift the last free loop of each
        component so that the component's indices add up to N chi."""
        tb = self.bundle
        expected = self.N * tb.mesh.component_euler_characteristics()
        sums = self._sums(k)
        for r in tb.boundary_cycle_rows[::-1]:
            c = self._row_component[r]
            if free[r] and sums[c] != expected[c]:
                k[r] += expected[c] - sums[c]
                sums[c] = expected[c]

    def _check_poincare_hopf(self, k):
        expected = self.N * self.bundle.mesh.component_euler_characteristics()
        sums = self._sums(k)
        bad = np.flatnonzero(sums != expected)
        if bad.size:
            c = bad[0]
            raise FieldError(
                f"The indices of component {c} add up to {sums[c]}/{self.N}, but Poincare-Hopf requires "
                f"{expected[c]}/{self.N} (N times its Euler characteristic {expected[c] // self.N}); "
                "add or remove singularities so that they balance.")


def singularity_cycle_indices(bundle, N, elements, index_numerators):
    """Cycle indices with the given singular elements, zero elsewhere.

    Parameters
    ----------
    bundle : TangentBundle
    N : int
    elements : (k,) int64
        Mesh elements (vertices of a face bundle) whose local cycles get the numerators.
    index_numerators : (k,) int64

    Returns
    -------
    (n_cycles,) int64

    Raises
    ------
    FieldError
        Elements without a local cycle (boundary vertices of a face bundle), or repeated.
    """
    elements = np.asarray(elements, dtype=np.int64).ravel()
    nums = np.asarray(index_numerators, dtype=np.int64).ravel()
    if elements.shape != nums.shape:
        raise FieldError("Give one index per singular element.")
    if len(np.unique(elements)) != len(elements):
        raise FieldError("A singularity is given twice.")
    n_elements = len(bundle.element_to_local_cycle)
    if elements.size and (elements.min() < 0 or elements.max() >= n_elements):
        raise FieldError(f"Singular elements must be in 0..{n_elements - 1}.")
    rows = bundle.element_to_local_cycle[elements]
    if np.any(rows < 0):
        raise FieldError(f"Element {elements[rows < 0][0]} has no local cycle (it lies on the boundary).")
    k = np.zeros(bundle.n_cycles, dtype=np.int64)
    k[rows] = nums
    return k


def index_prescription(bundle, N, elements, index_numerators, boundary_indices=None, generator_indices=None,
                       groups=None):
    """Field with exactly the given singularities (trivial connection).

    Parameters
    ----------
    bundle : TangentBundle
    N : int
    elements, index_numerators : (k,) int
        Singular elements (vertices for face bundles) and their index numerators.
    boundary_indices : (n_boundary_cycles,) int, optional
        Indices of the boundary loops; chosen automatically where not given.
    generator_indices : (n_generator_cycles,) int, optional
        Indices around the homology generators; chosen automatically where not given.
    groups : PolygonGroups, optional
        Keep the triangles of each polygon rigid (see :class:`IndexPrescriptionSolver`).

    Returns
    -------
    IndexPrescription
    """
    k = singularity_cycle_indices(bundle, N, elements, index_numerators)
    free = np.zeros(bundle.n_cycles, dtype=bool)
    for rows, given in ((bundle.boundary_cycle_rows, boundary_indices),
                        (bundle.generator_cycle_rows, generator_indices)):
        if given is None:
            free[rows] = True
        else:
            given = np.asarray(given, dtype=np.int64).ravel()
            if given.shape != rows.shape:
                raise FieldError(f"Expected {rows.size} indices, got {given.size}.")
            k[rows] = given
    return IndexPrescriptionSolver(bundle, N, groups).solve(k, free)
