"""Editing a power field constraint by constraint, without refactorizing at each edit.

A :class:`FieldEditSession` holds the constraints of a power field (hard: the field's
direction is prescribed in a tangent space; soft: it is pulled there with a weight) and
gives the same field as :func:`power_field` with those constraints after any sequence of
edits. Its linear system is factorized once, for the constraints it had then (the base);
every later edit borders that factorization with one column and costs one solve:

- a constraint in a space the base leaves free: the column ``e_j`` (a Lagrange
  multiplier for a hard one; for a soft one of weight w, the diagonal entry ``-1/w``,
  which adds ``w e_j e_j^T`` to the system);
- a base constraint removed or made soft: the space becomes an unknown again, bordered
  by its column of the connection Laplacian.

A solve is then one solve with the base factorization (none when only constraints off
the base changed) and a dense system of the border's size. The base is factorized again (counted in ``factorizations``) only when the border
grows past ``MOST_BORDER`` columns, or when a component of the mesh gains its first
constraint or loses its last (components without constraints take their globally optimal
field, as in :func:`power_field`).

:class:`SingularityEditSession` does the same for a field with prescribed singularities
(a trivial connection, :func:`index_prescription`): moving, adding or removing one
changes only the right-hand side of a system factorized once.

Example: a constraint added and removed again leaves the field as it was

>>> import numpy as np
>>> import core
>>> bumpy = core.read_mesh("../shared/data/bumpy.off")
>>> session = core.FieldEditSession(core.FaceTangentBundle(core.TriMesh(bumpy.V, bumpy.F)), 4)
>>> session.set(10, 1.0)
>>> before = session.field().data
>>> session.set(700, 1j)
>>> session.remove(700)
>>> bool(np.allclose(session.field().data, before, atol=1e-9)), session.factorizations
(True, 1)
"""

import numpy as np
import scipy.sparse as sp
from scipy.linalg import LinAlgError, lu_factor, lu_solve

from .errors import FieldError
from .field import CartesianField
from .index_prescription import IndexPrescriptionSolver, singularity_cycle_indices
from .linear_solvers import factorize
from .power_field import _smallest_eigenvector, connection_laplacian, edge_power

MOST_BORDER = 64  # columns bordering the base factorization before it is made anew


class FieldEditSession:
    """An N-RoSy power field whose constraints are edited one at a time.

    Parameters
    ----------
    bundle : TangentBundle
    N : int

    Attributes
    ----------
    factorizations : int
        Sparse factorizations made so far (one per base).
    solves : int
        Solves with a sparse factorization so far.
    """

    def __init__(self, bundle, N):
        if int(N) < 1:
            raise FieldError(f"N must be at least 1, got {N}.")
        self.bundle, self.N = bundle, int(N)
        self._L = connection_laplacian(bundle, self.N).tocsc()
        self._component = bundle.space_component
        self._constraints = {}  # space -> (power target |t| = 1, weight; inf for a hard one)
        self._optimal = {}  # component -> its globally optimal field, computed when first needed
        self._base = None
        self.factorizations = 0
        self.solves = 0

    # ----------------------------------------------------------------- editing
    def set(self, space, direction, hard=True, weight=1.0):
        """Constrain (or constrain anew) the field in one tangent space.

        Parameters
        ----------
        space : int
        direction : complex (intrinsic) or (3,) float (extrinsic)
            One of the N directions wanted there (non-zero).
        hard : bool
            Met exactly; else pulled towards with ``weight`` against the smoothness.
        weight : float
            Of a soft constraint (> 0).
        """
        space = self._space(space)
        try:
            direction = np.asarray(direction)
            if direction.shape == (3,):
                direction = self.bundle.to_intrinsic(np.array([space]), direction[None].astype(np.float64))[0]
            z = complex(direction)
        except (TypeError, ValueError):
            raise FieldError(f"A constraint direction is a complex number or a 3D vector, not {direction!r}.") from None
        if not np.isfinite(z) or z == 0:
            raise FieldError("A constraint direction must be a finite, non-zero vector.")
        if not hard and not weight > 0:
            raise FieldError("A soft constraint's weight must be positive.")
        self._constraints[space] = ((z / abs(z)) ** self.N, np.inf if hard else float(weight))
        self._edited(space)

    def remove(self, space):
        """Remove the constraint of a tangent space."""
        space = self._space(space)
        if space not in self._constraints:
            raise FieldError(f"Tangent space {space} has no constraint to remove.")
        del self._constraints[space]
        self._edited(space)

    def move(self, space, to):
        """Move the constraint of ``space`` to the tangent space ``to``, with the same
        intrinsic direction (in ``to``'s basis) and weight."""
        target, weight = self._constraints.get(self._space(space), (None, None))
        if target is None:
            raise FieldError(f"Tangent space {space} has no constraint to move.")
        self.remove(space)
        self._constraints[self._space(to)] = (target, weight)
        self._edited(self._space(to))

    @property
    def constraints(self):
        """(spaces (k,) int64, power targets (k,) complex128, weights (k,) float64 with
        inf for hard constraints), in the order the spaces are numbered."""
        spaces = np.array(sorted(self._constraints), dtype=np.int64)
        values = [self._constraints[s] for s in spaces]
        return spaces, np.array([v[0] for v in values], dtype=np.complex128), np.array([v[1] for v in values])

    # ----------------------------------------------------------------- solving
    def field(self):
        """The power field (CartesianField) the constraints give now."""
        y = np.zeros(self.bundle.n_spaces, dtype=np.complex128)
        constrained = self._constrained_components()
        for c in np.flatnonzero(~constrained):
            ids = np.flatnonzero(self._component == c)
            y[ids] = self._optimal_field(c, ids)
        if constrained.any():
            if self._base is None or not np.array_equal(self._base.components, constrained):
                self._rebase(constrained)
            self._base.solve(self._constraints, y, self)
        return CartesianField(self.bundle, self.N, "power", y)

    # --------------------------------------------------------------- internals
    def _space(self, space):
        try:
            space = int(space)
        except (TypeError, ValueError):
            raise FieldError(f"A tangent space is given by its number, not {space!r}.") from None
        if not 0 <= space < self.bundle.n_spaces:
            raise FieldError(f"Tangent space {space} is not in 0..{self.bundle.n_spaces - 1}.")
        return space

    def _constrained_components(self):
        n = max(int(self._component.max()) + 1, 1)
        constrained = np.zeros(n, dtype=bool)
        if self._constraints:
            constrained[self._component[np.fromiter(self._constraints, dtype=np.int64)]] = True
        return constrained

    def _optimal_field(self, c, ids):
        if c not in self._optimal:
            align = self.bundle.masses * edge_power(self.bundle, self.N)
            self._optimal[c] = _smallest_eigenvector(self._L[ids][:, ids].tocsc(), self.bundle.masses[ids], align[ids])
        return self._optimal[c]

    def _edited(self, space):
        if self._base is not None:
            self._base.edited(space, self._constraints.get(space), self)
            if self._base.border_size > MOST_BORDER:
                self._base = None

    def _rebase(self, constrained):
        self._base = _Base(self._L, self._component, constrained, self._constraints)
        self.factorizations += 1


class _Base:
    """One factorization of the session's system and the border that follows the edits
    since (see the module).

    The base fixes the spaces that were hard-constrained when it was made (``fixed``) and
    adds the soft weights of then (``base_weight``) to the diagonal; the unknowns are the
    other spaces of the constrained components (``free``).
    """

    def __init__(self, L, component, constrained, constraints):
        n = L.shape[0]
        solved = constrained[np.maximum(component, 0)] & (component >= 0)
        hard = np.array([s for s, (_, w) in constraints.items() if np.isinf(w)], dtype=np.int64)
        is_fixed = np.zeros(n, dtype=bool)
        is_fixed[hard] = True
        self.components = constrained.copy()
        self.fixed = np.flatnonzero(is_fixed)
        self.free = np.flatnonzero(solved & ~is_fixed)
        self.position = np.full(n, -1, dtype=np.int64)
        self.position[self.free] = np.arange(self.free.size)
        self.base_weight = np.zeros(n)
        for s, (_, w) in constraints.items():
            if not np.isinf(w):
                self.base_weight[s] = w
        self.L = L
        self.coupling = L[self.free][:, self.fixed].tocsc()
        # the values the base rows are solved for: every base-fixed space's, a released
        # one's as it was last fixed (the border then takes its column back out)
        self.fixed_values = np.array([constraints[s][0] for s in self.fixed], dtype=np.complex128)
        A = L[self.free][:, self.free] + sp.diags(self.base_weight[self.free])
        self.lu = factorize(A.tocsc()) if self.free.size else None
        self.border = {}  # space -> its border column solved with the base, A^-1 w
        self.border_size = 0
        self._rhs = self._x0 = None  # the base rows' right-hand side and its solution

    def _kind(self, space, constraint):
        """How a space differs from the base now: None (as in the base), 'released' (a
        base-fixed space that is an unknown again) or 'bordered' (a base-free space with a
        constraint or weight other than the base's)."""
        base_fixed = self.position[space] < 0
        if base_fixed and not np.isin(space, self.fixed):  # in a component the base does not solve
            return None
        hard_now = constraint is not None and np.isinf(constraint[1])
        if base_fixed:
            return None if hard_now else "released"
        weight_now = 0.0 if constraint is None else constraint[1]
        return None if weight_now == self.base_weight[space] else "bordered"

    def edited(self, space, constraint, session):
        kind = self._kind(space, constraint)
        if self.lu is None and kind is not None:  # every space fixed: nothing to border
            self.border_size = MOST_BORDER + 1
            return
        if kind is None:
            self.border.pop(space, None)
        elif space not in self.border:
            if kind == "released":
                column = self.L[self.free, space].toarray().ravel()
            else:
                column = np.zeros(self.free.size, dtype=np.complex128)
                column[self.position[space]] = 1.0
            self.border[space] = (kind, self.lu.solve(column.astype(np.complex128)))
            session.solves += 1
        self.border_size = len(self.border)

    def solve(self, constraints, y, session):
        """Write the constrained components' field into ``y`` ((n,) complex128)."""
        n = self.L.shape[0]
        target = np.zeros(n, dtype=np.complex128)
        weight = np.zeros(n)
        for s, (t, w) in constraints.items():
            target[s], weight[s] = t, w
        spaces = sorted(self.border)
        released = [s for s in spaces if self.border[s][0] == "released"]
        bordered = [s for s in spaces if self.border[s][0] == "bordered"]
        is_released = np.isin(self.fixed, released)
        still_fixed = self.fixed[~is_released]
        self.fixed_values[~is_released] = target[still_fixed]
        # right-hand side of the base rows: the fixed values, and the base soft pulls
        rhs = -(self.coupling @ self.fixed_values) + self.base_weight[self.free] * target[self.free]
        if self._rhs is None or not np.array_equal(rhs, self._rhs):  # else edits off the base: no solve
            self._rhs = rhs
            self._x0 = self.lu.solve(rhs) if self.lu is not None else np.zeros(0, dtype=np.complex128)
            session.solves += self.lu is not None
        x0 = self._x0.copy()
        for s, value in zip(self.fixed[is_released], self.fixed_values[is_released]):
            x0 += value * self.border[s][1]  # its column back out of the right-hand side
        y[still_fixed] = target[still_fixed]
        if not spaces:
            y[self.free] = x0
            return
        order = released + bordered
        X = np.stack([self.border[s][1] for s in order], axis=1)  # A^-1 W
        k, r = len(order), len(released)
        # the border's own block: the Laplacian among released spaces (with their soft
        # weights now), -1/delta w for the bordered ones (0 where hard)
        D = np.zeros((k, k), dtype=np.complex128)
        if r:
            D[:r, :r] = self.L[released][:, released].toarray() + np.diag(weight[released])
        for i, s in enumerate(bordered, start=r):
            delta = weight[s] - self.base_weight[s]
            D[i, i] = 0.0 if np.isinf(weight[s]) else -1.0 / delta
        # W^H v for the base unknowns' vectors v: the released spaces' Laplacian rows, and
        # the bordered spaces' entries
        def border_rows(v):
            out = np.empty((k,) + v.shape[1:], dtype=np.complex128)
            if r:
                out[:r] = self.L[released][:, self.free] @ v
            out[r:] = v[self.position[bordered]]
            return out

        g = np.zeros(k, dtype=np.complex128)
        if r:
            g[:r] = -(self.L[released][:, still_fixed] @ target[still_fixed]) + weight[released] * target[released]
        g[r:] = target[bordered]
        S = D - border_rows(X)
        try:
            q = lu_solve(lu_factor(S), g - border_rows(x0))
        except (LinAlgError, ValueError) as error:
            raise FieldError("The constraints leave the field undetermined.") from error
        y[self.free] = x0 - X @ q
        if r:
            y[released] = q[:r]


class SingularityEditSession:
    """A field with prescribed singularities, moved, added or removed one at a time.

    The indices of boundary loops and around handles are chosen as
    :func:`index_prescription` chooses them; the system's factorizations (one for those
    choices, one for the field) are made once and kept.

    Parameters
    ----------
    bundle : TangentBundle
        A face bundle.
    N : int
    vertices, index_numerators : (k,) int, optional
        The singularities to start with.
    """

    def __init__(self, bundle, N, vertices=(), index_numerators=()):
        self.bundle, self.N = bundle, int(N)
        self.solver = IndexPrescriptionSolver(bundle, self.N)
        self._singularities = {}
        for v, k in zip(np.asarray(vertices, dtype=np.int64).ravel(), np.asarray(index_numerators).ravel()):
            self.set(int(v), int(k))

    @property
    def factorizations(self):
        """Sparse factorizations made so far."""
        return len(self.solver._cache)

    @property
    def singularities(self):
        """(vertices (k,) int64, index numerators (k,) int64), by vertex."""
        vertices = np.array(sorted(self._singularities), dtype=np.int64)
        return vertices, np.array([self._singularities[v] for v in vertices], dtype=np.int64)

    def set(self, vertex, index_numerator):
        """Put a singularity of index ``index_numerator / N`` at an inner vertex (0 removes it)."""
        try:
            vertex, index_numerator = int(vertex), int(index_numerator)
        except (TypeError, ValueError):
            raise FieldError(f"A singularity is a vertex number and a whole index numerator, not "
                             f"{vertex!r} and {index_numerator!r}.") from None
        singularity_cycle_indices(self.bundle, self.N, [vertex], [index_numerator])  # refuses what it cannot hold
        if index_numerator:
            self._singularities[int(vertex)] = int(index_numerator)
        else:
            self._singularities.pop(int(vertex), None)

    def move(self, vertex, to):
        """Move the singularity at ``vertex`` to the inner vertex ``to``."""
        if int(vertex) not in self._singularities:
            raise FieldError(f"Vertex {vertex} has no singularity to move.")
        if int(to) in self._singularities and int(to) != int(vertex):
            raise FieldError(f"Vertex {to} has a singularity already.")
        index = self._singularities.pop(int(vertex))
        try:
            self.set(to, index)
        except FieldError:
            self._singularities[int(vertex)] = index
            raise

    def field(self):
        """IndexPrescription of the singularities now (its field, rotations, indices)."""
        vertices, numerators = self.singularities
        k = singularity_cycle_indices(self.bundle, self.N, vertices, numerators)
        free = np.zeros(self.bundle.n_cycles, dtype=bool)
        free[self.bundle.boundary_cycle_rows] = True
        free[self.bundle.generator_cycle_rows] = True
        return self.solver.solve(k, free)
