"""Hodge decomposition of face-based vector fields.

With the face bundle's cochain complex (gradient G of piecewise-linear vertex
functions, curl C across inner edges, ``C G = 0``) and the mass M of face areas, a
tangent vector field splits into mutually M-orthogonal parts

    v = G alpha  +  M^-1 C^T beta  +  h

exact (a gradient), coexact (curl-only) and harmonic (``G^T M h = 0`` and ``C h = 0``).
The harmonic space of a closed surface of genus g has dimension 2g; with b > 0
boundary loops (natural boundary conditions) it has dimension 2g + b - 1.

Example: the three parts add up to the field

>>> import numpy as np
>>> import core
>>> bumpy = core.read_mesh("../shared/data/bumpy.off")
>>> mesh = core.TriMesh(bumpy.V, bumpy.F)
>>> bundle = core.FaceTangentBundle(mesh)
>>> field = core.CartesianField.from_extrinsic(bundle, core.read_raw_field("../shared/data/bumpy.rawfield")[1])
>>> v = field.raw[:, 0]
>>> parts = core.hodge_decomposition(bundle, v)
>>> bool(np.allclose(parts.exact + parts.coexact + parts.harmonic, v))
True
"""

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from .errors import FieldError, UnsupportedError
from .linear_solvers import factorize


@dataclass(frozen=True, eq=False)
class HodgeDecomposition:
    """Parts of a vector field, each in the faces' local bases.

    Attributes
    ----------
    exact, coexact, harmonic : (nF,) complex128
        The parts: exact + coexact + harmonic is the field.
    potential : (nV,) float64
        alpha, whose gradient is the exact part.
    copotential : (nA,) float64
        beta, whose rotated co-gradient is the coexact part.
    """

    exact: np.ndarray
    coexact: np.ndarray
    harmonic: np.ndarray
    potential: np.ndarray
    copotential: np.ndarray


def _flat(z):
    out = np.empty(2 * z.size)
    out[0::2], out[1::2] = z.real, z.imag
    return out


def _complex(x):
    return x[0::2] + 1j * x[1::2]


def _solve_semidefinite(A, b):
    """A x = b for a symmetric positive semi-definite A and b in its range: a slightly
    shifted factorization plus iterative refinement converges to a solution."""
    shift = 1e-10 * max(abs(A.diagonal()).max(), 1e-300)
    lu = factorize(A + shift * sp.identity(A.shape[0]))
    x = lu.solve(b)
    scale = max(np.abs(b).max(), 1e-300)
    for _ in range(50):
        r = b - A @ x
        if np.abs(r).max() <= 1e-12 * scale:
            break
        x = x + lu.solve(r)
    return x


class HodgeSolver:
    """Factorizations of the two Laplacians, kept for decomposing many fields.

    Parameters
    ----------
    bundle : FaceTangentBundle
    """

    def __init__(self, bundle):
        if not bundle.has_cochain_complex:
            raise UnsupportedError("Hodge decomposition needs a face-based tangent bundle.")
        self.bundle = bundle
        self.G = bundle.gradient_matrix()
        self.C = bundle.curl_matrix()
        self.mass = np.repeat(bundle.masses, 2)
        self._vertex_laplacian = (self.G.T @ sp.diags(self.mass) @ self.G).tocsr()
        self._edge_laplacian = (self.C @ sp.diags(1.0 / self.mass) @ self.C.T).tocsr()

    def decompose(self, vectors):
        """Decompose (nF,) complex vectors (one per face, local bases)."""
        v = np.asarray(vectors, dtype=np.complex128).ravel()
        if v.shape != (self.bundle.n_spaces,):
            raise FieldError(f"Expected one vector per face ({self.bundle.n_spaces}), got {v.size}.")
        x = _flat(v)
        alpha = _solve_semidefinite(self._vertex_laplacian, self.G.T @ (self.mass * x))
        beta = _solve_semidefinite(self._edge_laplacian, self.C @ x)
        exact = self.G @ alpha
        coexact = (self.C.T @ beta) / self.mass
        harmonic = x - exact - coexact
        return HodgeDecomposition(_complex(exact), _complex(coexact), _complex(harmonic), alpha, beta)

    def inner(self, a, b):
        """Mass inner product of two (nF,) complex fields (float)."""
        return float(np.sum(self.bundle.masses * (np.conj(a) * b).real))


def hodge_decomposition(bundle, vectors):
    """A vector field split into its exact, coexact and harmonic parts, in one call
    (:meth:`HodgeSolver.decompose`).

    Parameters
    ----------
    bundle : FaceTangentBundle
    vectors : (nF,) complex128

    Returns
    -------
    HodgeDecomposition
    """
    return HodgeSolver(bundle).decompose(vectors)


def divergence(bundle, vectors):
    """Integrated divergence ``-G^T M v`` at every vertex.

    Parameters
    ----------
    bundle : FaceTangentBundle
    vectors : (nF,) complex128

    Returns
    -------
    (nV,) float64
    """
    G = bundle.gradient_matrix()
    return -(G.T @ (np.repeat(bundle.masses, 2) * _flat(np.asarray(vectors, np.complex128))))


def curl_across_edges(bundle, vectors):
    """Curl ``C v`` of a vector field across every inner edge.

    Parameters
    ----------
    bundle : FaceTangentBundle
    vectors : (nF,) complex128

    Returns
    -------
    (nA,) float64
    """
    return bundle.curl_matrix() @ _flat(np.asarray(vectors, np.complex128))


def harmonic_basis(bundle, tolerance=1e-6, seed=0):
    """M-orthonormal basis of the harmonic fields.

    The harmonic parts of 2g + b + 4 random fields (b boundary loops) are
    orthonormalised; directions weaker than ``tolerance`` times the random fields' norm
    are round-off and dropped.

    Parameters
    ----------
    bundle : FaceTangentBundle
    tolerance : float
    seed : int

    Returns
    -------
    (k, nF) complex128
        k = 2g on closed meshes, 2g + b - 1 with b boundary loops.
    """
    solver = HodgeSolver(bundle)
    mesh = bundle.mesh
    rng = np.random.default_rng(seed)
    count = 2 * mesh.genus + len(mesh.boundary_loops) + 4
    parts, norm = [], 0.0
    for _ in range(count):
        z = rng.normal(size=bundle.n_spaces) + 1j * rng.normal(size=bundle.n_spaces)
        norm = max(norm, np.sqrt(solver.inner(z, z)))
        parts.append(solver.decompose(z).harmonic)
    H = np.array(parts) * np.sqrt(bundle.masses)[None, :]
    real = np.concatenate([H.real, H.imag], axis=1)
    _, s, vt = np.linalg.svd(real, full_matrices=False)
    keep = s > tolerance * norm
    basis = vt[keep]
    n = bundle.n_spaces
    return (basis[:, :n] + 1j * basis[:, n:]) / np.sqrt(bundle.masses)[None, :]
