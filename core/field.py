"""Cartesian directional fields on a tangent bundle.

Example: A field's extrinsic vectors read back as the same field

>>> import numpy as np
>>> import core
>>> bumpy = core.read_mesh("../shared/data/bumpy.off")
>>> mesh = core.TriMesh(bumpy.V, bumpy.F)
>>> bundle = core.FaceTangentBundle(mesh)
>>> field = core.CartesianField.from_extrinsic(bundle, core.read_raw_field("../shared/data/bumpy.rawfield")[1])
>>> again = core.CartesianField.from_extrinsic(bundle, field.extrinsic())
>>> bool(np.allclose(again.raw, field.raw))
True
"""

from dataclasses import dataclass, replace
from typing import Optional

import numpy as np

from .errors import FieldError
from .representations import polyvector_to_raw, power_to_raw

FIELD_KINDS = ("raw", "power", "polyvector")


@dataclass(frozen=True, eq=False)
class CartesianField:
    """A directional field in one of the Cartesian representations.

    Attributes
    ----------
    bundle : TangentBundle
    N : int
        Number of vectors per tangent space.
    kind : {"raw", "power", "polyvector"}
    data : complex128 array
        (n_spaces, N) for raw and PolyVector fields, (n_spaces,) for power fields.
    matching : (nA,) int64 or None
        Vector k in ``adjacency[a, 0]`` maps to vector ``(k + matching[a]) % N`` in
        ``adjacency[a, 1]``.
    effort : (nA,) float64 or None
        Sum over the N vectors of the rotation angle from the transported vector to its match.
    cycle_indices : (n_cycles,) int64 or None
        Index numerator of every cycle of the bundle (index = numerator / N).
    sing_local_cycles : (k,) int64 or None
        Mesh elements (vertices for face bundles, faces for vertex bundles) of the local
        cycles with non-zero index.
    sing_indices : (k,) int64 or None
        Their index numerators.
    """

    bundle: object
    N: int
    kind: str
    data: np.ndarray
    matching: Optional[np.ndarray] = None
    effort: Optional[np.ndarray] = None
    cycle_indices: Optional[np.ndarray] = None
    sing_local_cycles: Optional[np.ndarray] = None
    sing_indices: Optional[np.ndarray] = None

    def __post_init__(self):
        if self.kind not in FIELD_KINDS:
            raise FieldError(f"Unknown field kind '{self.kind}'; expected one of {FIELD_KINDS}.")
        if int(self.N) < 1:
            raise FieldError(f"N must be at least 1, got {self.N}.")
        data = self.bundle.check_field_shape(np.array(self.data, dtype=np.complex128))  # a copy of the caller's
        expected = (self.bundle.n_spaces,) if self.kind == "power" else (self.bundle.n_spaces, self.N)
        if data.shape != expected:
            raise FieldError(f"A {self.kind} field with N={self.N} needs shape {expected}, got {data.shape}.")
        object.__setattr__(self, "data", data)
        object.__setattr__(self, "N", int(self.N))

    @classmethod
    def from_raw(cls, bundle, raw):
        """raw : (n_spaces, N) complex, the N vectors of every tangent space in its basis.

        Raises
        ------
        FieldError
            For another shape, or NaN or infinite vectors.
        """
        raw = np.asarray(raw, dtype=np.complex128)
        if raw.ndim != 2:
            raise FieldError(f"A raw field needs shape (n_spaces, N), got {raw.shape}.")
        _refuse_non_finite(raw.reshape(len(raw), -1))
        return cls(bundle, raw.shape[1], "raw", raw)

    @classmethod
    def from_extrinsic(cls, bundle, vectors):
        """vectors : (n_spaces, N, 3) float, e.g. from :func:`read_raw_field`.

        The N vectors of a space are counter-clockwise about its normal; a field given
        clockwise in every space (as some files are) is put in counter-clockwise order.

        Raises
        ------
        FieldError
            For NaN or infinite vectors, or (N >= 3) vectors clockwise in some spaces and
            counter-clockwise in others.
        """
        vectors = np.asarray(vectors, dtype=np.float64)
        if vectors.ndim != 3 or vectors.shape[2] != 3:
            raise FieldError(f"Extrinsic vectors need shape (n_spaces, N, 3), got {vectors.shape}.")
        bundle.check_field_shape(vectors)
        _refuse_non_finite(vectors.reshape(len(vectors), -1))
        return cls.from_raw(bundle, _counter_clockwise(bundle.to_intrinsic(np.arange(bundle.n_spaces), vectors)))

    @property
    def raw(self):
        """(n_spaces, N) complex128 raw vectors, converted if needed."""
        if self.kind == "raw":
            return self.data
        if self.kind == "power":
            return power_to_raw(self.data, self.N)
        return polyvector_to_raw(self.data)

    def to_raw(self):
        return replace(self, kind="raw", data=self.raw)

    def extrinsic(self):
        """(n_spaces, N, 3) float64 extrinsic vectors."""
        return self.bundle.to_extrinsic(np.arange(self.bundle.n_spaces), self.raw)

    @property
    def boundary_indices(self):
        """(n_boundary_cycles,) int64 index numerators of the boundary loops."""
        self._require_matching()
        return self.cycle_indices[self.bundle.boundary_cycle_rows]

    @property
    def generator_indices(self):
        self._require_matching()
        return self.cycle_indices[self.bundle.generator_cycle_rows]

    def _require_matching(self):
        if self.cycle_indices is None:
            raise FieldError("The field has no matching yet; call principal_matching first.")


def _counter_clockwise(raw):
    """(n, N) complex128 raw vectors in counter-clockwise order: as given, or reversed
    (after the first) where every space with N >= 3 nonzero vectors has them clockwise."""
    N = raw.shape[1]
    if N < 3:
        return raw
    nonzero = np.all(raw != 0, axis=1)
    turn = np.angle(raw[nonzero][:, np.r_[1:N, 0]] / raw[nonzero])
    clockwise = np.all(turn < 0, axis=1)
    if not clockwise.any():
        return raw
    if clockwise.all():
        return raw[:, np.r_[0, N - 1:0:-1]]
    spaces = np.flatnonzero(nonzero)[clockwise]
    raise FieldError(f"The vectors run clockwise in {spaces.size} tangent spaces (e.g. {spaces[:5].tolist()}) and "
                     "counter-clockwise in the others: every space must list them counter-clockwise.")


def constraint_vectors(bundle, spaces, vectors, what="Constraint", distinct=False):
    """Constrained spaces and their vectors, checked and made intrinsic.

    spaces : (k,) int; vectors : (k,) complex (intrinsic) or (k, 3) float (extrinsic),
    finite and non-zero. With ``distinct`` a space may be constrained once only.
    Returns ``(spaces (k,) int64, vectors (k,) complex128)``; raises FieldError.
    """
    spaces = np.asarray(spaces, dtype=np.int64).ravel()
    if spaces.size and (spaces.min() < 0 or spaces.max() >= bundle.n_spaces):
        raise FieldError(f"{what} spaces must be in 0..{bundle.n_spaces - 1}.")
    if distinct and len(np.unique(spaces)) != spaces.size:
        raise FieldError("Each tangent space can be constrained once.")
    if vectors is None:
        if spaces.size:
            raise FieldError(f"{what} vectors are needed for the constrained spaces.")
        vectors = np.zeros(0, dtype=np.complex128)
    vectors = np.asarray(vectors)
    if vectors.ndim == 2 and vectors.shape[1] == 3 and len(vectors) == spaces.size:
        vectors = bundle.to_intrinsic(spaces, vectors)
    vectors = vectors.astype(np.complex128).ravel()
    if vectors.shape != spaces.shape:
        raise FieldError(f"{what}: {spaces.size} spaces but {vectors.size} vectors.")
    if not np.all(np.isfinite(vectors)) or np.any(vectors == 0):
        raise FieldError(f"{what} vectors must be finite and non-zero.")
    return spaces, vectors


def _refuse_non_finite(values):
    """Raise FieldError naming the tangent spaces whose row of ``values`` ((n, k)) holds
    NaN or infinity."""
    bad = np.flatnonzero(~np.isfinite(values).all(axis=1))
    if bad.size:
        raise FieldError(f"{bad.size} tangent spaces have NaN or infinite vectors, e.g. {bad[:5].tolist()}.")
