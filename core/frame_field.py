"""Frame fields (Panozzo, Puppo, Tarini and Sorkine-Hornung 2014, "Frame fields:
anisotropic and non-orthogonal cross fields").

A frame field is a 2^2 field ``{u, v, -u, -v}`` written as ``F = W X``: X a unit cross
field and W a symmetric positive-definite 2x2 field that stretches and shears it. A
constrained frame ``[u v]`` (columns, counter-clockwise) splits by the polar
decomposition into W and the rotation ``[x, i x]``. The cross field is the smoothest
power field through the constrained x; W is interpolated as ``log W``, whose
trace half ``s`` is a scalar and whose traceless part ``[[b, c], [c, -b]]`` is the
degree-2 quantity ``beta = b + i c`` (``S z = beta conj(z)``), both harmonically with the
constrained values fixed. The exponential of any symmetric matrix is positive definite,
so W is everywhere.

Example: A frame field through one frame keeps it there

>>> import numpy as np
>>> import core
>>> bumpy = core.read_mesh("../shared/data/bumpy.off")
>>> mesh = core.TriMesh(bumpy.V, bumpy.F)
>>> bundle = core.FaceTangentBundle(mesh)
>>> result = core.frame_field(bundle, [0], [[1 + 0j, 0.5 + 1j]])
>>> frame = np.sort_complex(result.field.raw[0])
>>> result.field.N, bool(np.allclose(frame, np.sort_complex([1, 0.5 + 1j, -1, -0.5 - 1j])))
(4, True)
"""

from dataclasses import dataclass

import numpy as np

from .errors import FieldError
from .field import CartesianField
from .linear_solvers import factorize
from .power_field import connection_laplacian, power_field
from .representations import power_to_raw


@dataclass(frozen=True, eq=False)
class FrameField:
    """Result of :func:`frame_field`.

    Attributes
    ----------
    field : CartesianField, raw, N = 4: ``W x, W ix, -W x, -W ix`` counter-clockwise.
    cross : (n_spaces,) complex128, the unit cross-field vector x.
    log_scale : (n_spaces,) float64, s = trace(log W) / 2.
    log_shear : (n_spaces,) complex128, beta of the traceless part of log W.
    """

    field: CartesianField
    cross: np.ndarray
    log_scale: np.ndarray
    log_shear: np.ndarray

    def stretch(self, z):
        """W z for (n_spaces,) complex z: ``e^s (cosh|beta| z + sinh|beta| beta/|beta| conj z)``."""
        return _apply_exp(self.log_scale, self.log_shear, z)


def _apply_exp(s, beta, z):
    r = np.abs(beta)
    unit = np.divide(beta, r, out=np.zeros_like(beta), where=r > 0)
    return np.exp(s) * (np.cosh(r) * z + np.sinh(r) * unit * np.conj(z))


def _polar(u, v):
    """Polar decomposition of the 2x2 matrices with columns u, v (complex (k,)), det > 0.

    Returns (x, s, beta): the rotation's first column and log of the SPD factor.
    """
    M = np.stack([np.stack([u.real, v.real], -1), np.stack([u.imag, v.imag], -1)], -2)  # (k, 2, 2)
    lam, Q = np.linalg.eigh(M @ np.transpose(M, (0, 2, 1)))
    lam = np.sqrt(lam)
    W_inv = np.einsum("kij,kj,klj->kil", Q, 1.0 / lam, Q)
    R = W_inv @ M
    x = R[:, 0, 0] + 1j * R[:, 1, 0]
    log_lam = np.log(lam)
    L = np.einsum("kij,kj,klj->kil", Q, log_lam, Q)
    s = 0.5 * (L[:, 0, 0] + L[:, 1, 1])
    beta = 0.5 * (L[:, 0, 0] - L[:, 1, 1]) + 1j * L[:, 0, 1]
    return x, s, beta


def _harmonic(bundle, degree, spaces, values):
    """Values at ``spaces`` interpolated by the degree-``degree`` connection Laplacian;
    components without a constrained space get 0."""
    n = bundle.n_spaces
    out = np.zeros(n, dtype=np.complex128)
    out[spaces] = values
    component = bundle.space_component
    constrained = np.zeros(max(component.max() + 1, 1), dtype=bool)
    constrained[component[spaces]] = True
    active = constrained[np.maximum(component, 0)] & (component >= 0)
    fixed = np.zeros(n, dtype=bool)
    fixed[spaces] = True
    free = np.flatnonzero(active & ~fixed)
    if free.size:
        L = connection_laplacian(bundle, degree)
        out[free] = factorize(L[free][:, free]).solve(-(L[free][:, spaces] @ out[spaces]))
    return out


def frame_field(bundle, spaces, frames):
    """Smooth frame field through constrained frames.

    Components without a constrained space get the globally optimal cross field with
    W = identity.

    Parameters
    ----------
    bundle : TangentBundle
    spaces : (k,) int64
        Distinct constrained spaces (at least one).
    frames : (k, 2) complex128 or (k, 2, 3) float64
        (u, v) in the local bases, or extrinsic. Non-parallel vectors; a clockwise pair
        (u, v) is taken as (u, -v), the same 2^2 set.

    Returns
    -------
    FrameField
    """
    spaces = np.asarray(spaces, dtype=np.int64).ravel()
    if spaces.size == 0:
        raise FieldError("A frame field needs at least one constrained frame.")
    if spaces.min() < 0 or spaces.max() >= bundle.n_spaces or len(np.unique(spaces)) != spaces.size:
        raise FieldError(f"Constrained spaces must be distinct and in 0..{bundle.n_spaces - 1}.")
    frames = np.asarray(frames)
    if frames.ndim == 3:
        frames = bundle.to_intrinsic(spaces, frames)
    frames = frames.astype(np.complex128)
    if frames.shape != (spaces.size, 2):
        raise FieldError(f"Frames need shape ({spaces.size}, 2) intrinsic or ({spaces.size}, 2, 3) extrinsic.")
    u, v = frames[:, 0], frames[:, 1]
    det = (np.conj(u) * v).imag
    scale = np.abs(u) * np.abs(v)
    if not np.all(np.isfinite(frames)) or np.any(np.abs(det) <= 1e-9 * scale) or np.any(scale == 0):
        raise FieldError("Every constrained frame needs two finite, non-parallel vectors.")
    v = np.where(det < 0, -v, v)
    x, s, beta = _polar(u, v)
    cross = power_to_raw(power_field(bundle, 4, spaces, x).data, 4, normalize=True)
    # The cross field's first vector is one of x, ix, -x, -ix in constrained spaces; any
    # of them gives the same frame set. Rotate to x exactly where constrained.
    cross_x = cross[:, 0]
    k = np.rint(np.angle(x / cross_x[spaces]) / (np.pi / 2)).astype(np.int64) % 4
    cross_x[spaces] = cross[spaces, k]
    log_scale = _harmonic(bundle, 0, spaces, s).real
    log_shear = _harmonic(bundle, 2, spaces, beta)
    raw = np.stack([_apply_exp(log_scale, log_shear, cross_x * 1j ** k) for k in range(4)], axis=1)
    field = CartesianField.from_raw(bundle, raw)
    return FrameField(field, cross_x, log_scale, log_shear)
