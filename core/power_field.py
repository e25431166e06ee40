"""Power fields (Knoeppel, Crane, Pinkall and Schroeder 2013, "Globally optimal direction
fields").

An N-RoSy is stored as ``y = u ** N`` per tangent space. Its smoothness energy is
``E(y) = sum_a w_a |y_g - c_a^N y_f|^2`` over the adjacencies ``a = (f, g)``, with ``w``
the bundle's connection weights and ``c`` its connection; ``E(y) = y^H L y`` with L the
N-th power connection Laplacian.

Example: the globally optimal field is normalised to sum(M |y|^2) = sum(M)

>>> import numpy as np
>>> import core
>>> bumpy = core.read_mesh("../shared/data/bumpy.off")
>>> mesh = core.TriMesh(bumpy.V, bumpy.F)
>>> bundle = core.FaceTangentBundle(mesh)
>>> y = core.power_field(bundle, 4).data
>>> bool(np.isclose(np.sum(bundle.masses * np.abs(y) ** 2), bundle.masses.sum()))
True
"""

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.linalg import eigh

from .errors import FieldError
from .field import CartesianField
from .linear_solvers import factorize

_DENSE_UP_TO = 64  # unknowns


def connection_laplacian(bundle, N):
    """The connection Laplacian of N-th powers of tangent vectors.

    Parameters
    ----------
    bundle : TangentBundle
    N : int

    Returns
    -------
    (n, n) complex128 sparse, Hermitian
        L such that ``y^H L y`` is the smoothness energy of a power field y.
    """
    f, g = bundle.adjacency[:, 0], bundle.adjacency[:, 1]
    nA = len(f)
    D = sp.coo_matrix(
        (np.r_[-(bundle.connection ** N), np.ones(nA)], (np.r_[0:nA, 0:nA], np.r_[f, g])),
        shape=(nA, bundle.n_spaces),
    ).tocsr()
    return (D.conj().T @ sp.diags(bundle.connection_weights) @ D).tocsc()


def smoothness_energy(bundle, power, N):
    """Smoothness energy ``y^H L y`` of a power field.

    To compare fields of different magnitudes, divide by ``sum(masses * |y|^2)`` (the
    Rayleigh quotient), which is what the unconstrained power field minimises.

    Parameters
    ----------
    bundle : TangentBundle
    power : (n,) complex128
    N : int

    Returns
    -------
    float
    """
    L = connection_laplacian(bundle, N)
    return float(np.real(np.vdot(power, L @ power)))


def rayleigh_quotient(bundle, power, N):
    """Smoothness energy per unit mass-weighted squared magnitude.

    Parameters
    ----------
    bundle : TangentBundle
    power : (n,) complex128
    N : int

    Returns
    -------
    float
    """
    y = np.asarray(power)
    return smoothness_energy(bundle, y, N) / float(np.sum(bundle.masses * np.abs(y) ** 2))


def edge_power(bundle, N):
    """(n_spaces,) complex128: the mesh's edges around every tangent space as one power
    field, sum over the edges of |e| (e / |e|)^N in the space's basis (the edges of a
    face; for vertex spaces, the edges at the vertex)."""
    mesh = bundle.mesh
    if bundle.element_kind == "face":
        spaces = np.repeat(np.arange(mesh.n_faces), 3)
        vectors = (mesh.V[np.roll(mesh.F, -1, axis=1)] - mesh.V[mesh.F]).reshape(-1, 3)
    else:
        spaces = mesh.EV.ravel()
        vectors = np.repeat(mesh.V[mesh.EV[:, 1]] - mesh.V[mesh.EV[:, 0]], 2, axis=0)
    z = bundle.to_intrinsic(spaces, vectors)
    power = z ** N / np.maximum(np.abs(z), 1e-300) ** (N - 1)  # |z| (z / |z|)^N
    return np.bincount(spaces, power.real, bundle.n_spaces) + 1j * np.bincount(spaces, power.imag, bundle.n_spaces)


def _smallest_eigenvector(L, masses, align=None):
    """Eigenvector of the smallest eigenvalue of L y = lambda M y (L complex Hermitian or
    real symmetric, M = diag(masses)), normalised to sum(masses |y|^2) = sum(masses).

    Its phase is free: with ``align`` ((n,) complex) it is the one that makes
    ``vdot(align, y)`` real and positive; else (or where that is 0) the first space's
    value is."""
    n = L.shape[0]
    dtype = np.complex128 if np.iscomplexobj(L.data) else np.float64
    if n == 1 or L.nnz == 0:
        return np.ones(n, dtype=dtype)
    if n <= _DENSE_UP_TO:  # ARPACK needs more unknowns than its basis; a dense solve is exact and quick
        _, vectors = eigh(L.toarray(), np.diag(masses), subset_by_index=[0, 0])
        y = vectors[:, 0]
        return _normalized(y, masses, align, dtype)
    M = sp.diags(masses).tocsc()
    shift = 1e-8 * abs(L.diagonal()).mean() / masses.mean()
    # Double precision and a tight tolerance: the unit-length flow downstream amplifies
    # differences in this vector some ten-thousandfold (at a tolerance of 1e-6 and
    # single-precision solves, renumbering bumpy's faces moved its cones). A short
    # Lanczos basis; a random start, since on a symmetric mesh a constant one can be
    # orthogonal to the smallest eigenvector.
    lu = factorize(L + shift * M, single_precision=False)
    op = spla.LinearOperator(L.shape, matvec=lu.solve, dtype=dtype)
    rng = np.random.default_rng(0)
    start = rng.normal(size=n) + (1j * rng.normal(size=n) if dtype == np.complex128 else 0.0)
    _, vec = spla.eigsh(L, k=1, M=M, sigma=-shift, OPinv=op, which="LM", v0=start, ncv=min(8, n - 1), tol=1e-10)
    return _normalized(vec[:, 0], masses, align, dtype)


def _normalized(y, masses, align, dtype):
    """The eigenvector ``y`` with its phase and length fixed (see :func:`_smallest_eigenvector`)."""
    if dtype == np.complex128:
        overlap = 0.0 if align is None else np.vdot(align, y)
        if align is not None and abs(overlap) > 1e-9 * np.abs(align).sum() * np.abs(y).max():
            y = y * (np.conj(overlap) / abs(overlap))
        else:  # the first space's power real and positive
            first = np.flatnonzero(np.abs(y) > 1e-8 * np.abs(y).max())[0]
            y = y * (np.conj(y[first]) / np.abs(y[first]))
    else:
        y = y * np.sign(y[np.argmax(np.abs(y) > 1e-8 * np.abs(y).max())])
    return y * np.sqrt(masses.sum() / np.real(np.vdot(y, masses * y)))


class PowerFieldSolver:
    """Power fields with a fixed set of constrained spaces, factorized once.

    Parameters
    ----------
    bundle : TangentBundle
    N : int
    spaces : (k,) int64
        Constrained tangent spaces (distinct); may be empty.
    hard : bool
        Hard constraints are met exactly; soft ones are traded against smoothness.
    weights : (k,) float, optional
        Soft-constraint weights (default 1).
    smoothness : float
        Weight of the smoothness energy against the soft constraints.
    groups : PolygonGroups, optional
        Triangles of one polygon share one field (related by parallel transport): the
        unknowns are per polygon. A polygon takes the first constraint among its triangles.

    Components of the mesh without a constrained space get their globally optimal field
    (see :func:`power_field`).
    """

    def __init__(self, bundle, N, spaces=(), hard=True, weights=None, smoothness=1.0, groups=None):
        if int(N) < 1:
            raise FieldError(f"N must be at least 1, got {N}.")
        self.bundle, self.N, self.hard, self.groups = bundle, int(N), bool(hard), groups
        n = bundle.n_spaces
        spaces = np.asarray(spaces, dtype=np.int64).ravel()
        if spaces.size and (spaces.min() < 0 or spaces.max() >= n):
            raise FieldError(f"Constrained spaces must be in 0..{n - 1}.")
        if len(np.unique(spaces)) != len(spaces):
            raise FieldError("Each tangent space can be constrained once in a power field.")
        if weights is None:
            weights = np.ones(spaces.size)
        weights = np.asarray(weights, dtype=np.float64).ravel()
        if weights.shape != spaces.shape or np.any(weights <= 0):
            raise FieldError("Soft-constraint weights must be positive, one per constraint.")
        if smoothness <= 0:
            raise FieldError("The smoothness weight must be positive.")
        self.spaces, self.weights, self.smoothness = spaces, weights, float(smoothness)
        self._given_spaces = spaces
        self._kept = np.arange(spaces.size)

        L = connection_laplacian(bundle, self.N)
        masses, component = bundle.masses, bundle.space_component
        self._unknown_of_constraint = spaces
        self._phase = np.ones(spaces.size, dtype=np.complex128)
        if groups is not None:
            P = groups.expansion(self.N)
            L = (P.conj().T @ L @ P).tocsc()
            masses = np.bincount(groups.triangle_polygon, weights=masses, minlength=groups.n_polygons)
            component = component[groups.reference]
            unknown = groups.triangle_polygon[spaces]
            _, first = np.unique(unknown, return_index=True)
            keep = np.sort(first)
            self._kept = keep
            self.spaces, self.weights = spaces[keep], weights[keep]
            self._unknown_of_constraint = unknown[keep]
            self._phase = np.conj(groups.transport[self.spaces] ** self.N)
        n_unknowns = L.shape[0]
        constrained_unknowns = self._unknown_of_constraint
        self._n_unknowns = n_unknowns
        constrained = np.zeros(max(component.max() + 1, 1), dtype=bool)
        constrained[component[constrained_unknowns]] = True
        self._free_optimal = []
        if not constrained.all():
            # the phase that lines the field up with the mesh's edges, so that it does
            # not depend on how the spaces are numbered
            align = bundle.masses * edge_power(bundle, self.N)
            if groups is not None:
                align = groups.expansion(self.N).conj().T @ align
        for c in np.flatnonzero(~constrained):
            ids = np.flatnonzero(component == c)
            self._free_optimal.append((ids, _smallest_eigenvector(L[ids][:, ids].tocsc(), masses[ids], align[ids])))
        solve_ids = np.flatnonzero(constrained[component])
        self._solve_ids = solve_ids
        if hard:
            free = np.setdiff1d(solve_ids, constrained_unknowns)
            self._free = free
            self._coupling = L[free][:, constrained_unknowns]
            self._lu = factorize(L[free][:, free]) if free.size else None
        else:
            position = np.full(n_unknowns, -1, dtype=np.int64)
            position[solve_ids] = np.arange(solve_ids.size)
            self._position = position[constrained_unknowns]
            C = sp.coo_matrix((self.weights, (self._position, self._position)), shape=(solve_ids.size,) * 2)
            self._lu = factorize(self.smoothness * L[solve_ids][:, solve_ids] + C)

    def solve(self, vectors=None):
        """Power field for the given constraint directions.

        vectors : (k,) complex (intrinsic) or (k, 3) float (extrinsic), one non-zero
        direction per constrained space given to the constructor. Returns a power
        CartesianField; its magnitudes are those of the solution (``|y| = 1`` on hard
        constraints).
        """
        y = np.zeros(self._n_unknowns, dtype=np.complex128)
        for ids, vec in self._free_optimal:
            y[ids] = vec
        if self.spaces.size:
            target = self._targets(vectors) * self._phase
            if self.hard:
                y[self._unknown_of_constraint] = target
                if self._lu is not None:
                    y[self._free] = self._lu.solve(-(self._coupling @ target))
            else:
                rhs = np.zeros(self._solve_ids.size, dtype=np.complex128)
                rhs[self._position] = self.weights * target
                y[self._solve_ids] = self._lu.solve(rhs)
        if self.groups is not None:
            y = self.groups.expansion(self.N) @ y
        return CartesianField(self.bundle, self.N, "power", y)

    def _targets(self, vectors):
        if vectors is None:
            raise FieldError("Constraint directions are needed for the constrained spaces.")
        vectors = np.asarray(vectors)
        if vectors.ndim == 2:
            vectors = self.bundle.to_intrinsic(self._given_spaces, vectors)
        vectors = vectors.astype(np.complex128).ravel()
        if vectors.shape != self._given_spaces.shape:
            raise FieldError(f"Expected {self._given_spaces.size} constraint directions, got {vectors.size}.")
        if np.any(np.abs(vectors) == 0) or not np.all(np.isfinite(vectors)):
            raise FieldError("Constraint directions must be finite, non-zero vectors.")
        return ((vectors / np.abs(vectors)) ** self.N)[self._kept]


def power_field(bundle, N, spaces=(), vectors=None, hard=True, weights=None, smoothness=1.0, groups=None):
    """Smoothest N-RoSy as a power field.

    Without constraints (on a component without constraints) the result is the globally
    optimal field of Knoeppel et al.: the eigenvector of the smallest eigenvalue of
    ``L y = lambda M y``, M the tangent-space masses, which minimises the smoothness energy
    per unit ``sum(M |y|^2)`` over all fields - not the interpolation from one arbitrarily
    fixed space. It is normalised to ``sum(M |y|^2) = sum(M)``.

    Parameters
    ----------
    bundle : TangentBundle
    N : int
    spaces : (k,) int64
        Constrained tangent spaces (distinct); may be empty.
    vectors : (k,) complex128 intrinsic or (k, 3) float64 extrinsic
        The constraints' directions.
    hard : bool
        Hard constraints are met exactly; soft ones are traded against smoothness.
    weights : (k,) float, optional
        Soft-constraint weights (default 1).
    smoothness : float
        Weight of the smoothness energy against the soft constraints.
    groups : PolygonGroups, optional
        Triangles of one polygon share one field (see :class:`PowerFieldSolver`).

    Returns
    -------
    CartesianField
        Of kind "power".
    """
    return PowerFieldSolver(bundle, N, spaces, hard, weights, smoothness, groups).solve(vectors)


def unit_power_field(field, time, iterations=40, spaces=(), vectors=None, weights=None):
    """The power field ``field`` relaxed towards a smooth field of unit length.

    The smallest eigenvector of :func:`power_field` minimises the energy per unit
    ``sum(M |y|^2)``, which lets its magnitude fade: its cones drift to where it is small
    (on a UV sphere with its triangles' diagonals all one way, the ring of six cones lies
    0.2 above the equator). Alternating a heat-flow step ``(M + time L) y' = M y`` with
    normalisation to ``|y| = 1`` (Merriman, Bence and Osher's scheme, as Viertel and
    Osting 2019 use it for cross fields) instead moves towards the smoothest field of
    unit length, whose cones spread out. ``time`` (a squared length) sets how far the
    flow reaches per step; about three squared grid spacings suit quad meshing.

    With soft constraints (as :func:`power_field` takes them) the flow is that of the
    smoothness energy plus ``sum w |y - c|^2``: ``(M + time (L + W)) y' = M y + time W c``.
    A field that follows features keeps following them, while its magnitude, which fades
    where features disagree, is evened out.

    Parameters
    ----------
    field : CartesianField of kind "power" on its bundle
    time : float
    iterations : int
    spaces : (k,) int64, optional; vectors : (k,) complex or (k, 3) float; weights : (k,) float
        Soft constraints: directions in those tangent spaces, and their weights (default 1).

    Returns
    -------
    CartesianField of kind "power", |y| = 1.
    """
    bundle = field.bundle
    masses = bundle.masses
    spaces = np.asarray(spaces, dtype=np.int64).ravel()
    stiffness = np.zeros(bundle.n_spaces)
    pull = np.zeros(bundle.n_spaces, dtype=np.complex128)
    if spaces.size:
        vectors = np.asarray(vectors)
        if vectors.ndim == 2:
            vectors = bundle.to_intrinsic(spaces, vectors)
        weights = np.ones(spaces.size) if weights is None else np.asarray(weights, dtype=np.float64).ravel()
        if vectors.shape != spaces.shape or weights.shape != spaces.shape or np.any(np.abs(vectors) == 0):
            raise FieldError("Soft constraints need one non-zero direction and one weight per space.")
        np.add.at(stiffness, spaces, weights)
        np.add.at(pull, spaces, weights * (vectors / np.abs(vectors)) ** field.N)
    L = connection_laplacian(bundle, field.N)
    solver = factorize((sp.diags(masses) + time * (L + sp.diags(stiffness))).tocsc())
    y = np.asarray(field.data, dtype=np.complex128)
    for _ in range(iterations):
        y = solver.solve(masses * y / np.maximum(np.abs(y), 1e-300) + time * pull)
    return CartesianField(bundle, field.N, "power", y / np.maximum(np.abs(y), 1e-300))
