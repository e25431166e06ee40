"""Coarse proxies of dense meshes: half-edge collapses in independent batches.

A proxy's vertices are a subset of the input's: every collapse moves a vertex onto a
neighbour, and the cheapest collapses (short edges that bend the surface least, by the
quadric error of the input's planes) go first. Each round collapses, at once, vertices no
two of which are neighbours or move onto the same vertex, so that every collapse's faces
are checked as they will be and the whole round is a few array operations; the link
condition is checked on the result, and the collapses next to where it fails are left
for a later round. Boundaries and feature chains keep their
corners; their other vertices move only along them. The surface keeps its topology (the
link condition), its orientation and no face much flatter than a right triangle's third.

Example: the bumpy mesh to a fifth of its vertices, with its genus and a boundary-free
surface

>>> import core
>>> bumpy = core.read_mesh("../shared/data/bumpy.off")
>>> mesh = core.TriMesh(bumpy.V, bumpy.F)
>>> proxy = core.decimate(mesh, mesh.n_vertices // 5)
>>> bool(proxy.mesh.n_vertices <= mesh.n_vertices // 5), proxy.mesh.genus == mesh.genus
(True, True)
>>> bool((proxy.mesh.V == mesh.V[proxy.vertices]).all())
True
"""

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from .trimesh import TriMesh

# 2 area / longest side squared of a face after a collapse must stay above this (0.866
# for an equilateral triangle): a sliver here would be a sliver of the proxy
_MIN_SHAPE = 0.15
# a collapse may turn the faces it changes by at most this much (cosine)
_MIN_TURN_COS = 0.5
# quadric error (mean squared distance to the input planes) against squared edge length
_ERROR_WEIGHT = 25.0
# each round collapses only vertices among this cheapest fraction (by their cheapest collapse)
_CHEAP_QUANTILE = 0.5
# components keep at least this many vertices
_MIN_COMPONENT = 12
# collapse costs computed this many at a time, the progress called in between
_COST_CHUNK = 1 << 19


@dataclass(frozen=True, eq=False)
class Decimation:
    """Result of :func:`decimate`.

    Attributes
    ----------
    mesh : TriMesh
        The proxy.
    vertices : (n,) int64
        The input vertex every proxy vertex is.
    features : (nE,) int64
        Label of every proxy edge: the label of the input feature chain it stands for, 0
        for none.
    """

    mesh: TriMesh
    vertices: np.ndarray
    features: np.ndarray


def decimate(mesh, n_vertices, features=None, progress=None):
    """A coarser mesh of about ``n_vertices`` of the input's vertices, with its topology,
    boundaries and feature chains.

    Parameters
    ----------
    mesh : TriMesh
    n_vertices : int
        Vertices to keep at most (fewer are kept where no collapse is left that keeps the
        surface valid: then more).
    features : (nE,) int64, optional
        A positive label on every edge of a feature chain to keep (chains of different
        labels meet at fixed vertices); the boundary is kept always.
    progress : callable(fraction, text), optional
        Called between the steps of every round (each well under a second on a million
        triangles); an exception it raises stops the decimation.

    Returns
    -------
    Decimation
    """
    labels = np.zeros(mesh.n_edges, np.int64) if features is None else np.asarray(features, np.int64)
    labels = np.where(mesh.is_boundary_edge, -1, labels)  # the boundary: a chain of its own
    keep = labels != 0
    done = 0.0
    report = (lambda: progress(done, "simplifying the mesh")) if progress is not None else (lambda: None)
    state = _State(mesh, mesh.EV[keep], labels[keep], report)
    start = state.n
    while state.n > n_vertices:
        done = 1.0 - (state.n - n_vertices) / max(start - n_vertices, 1)
        report()
        if not state.collapse_round(state.n - n_vertices, report):
            break
    proxy = TriMesh(mesh.V[state.origin], state.F)
    return Decimation(proxy, state.origin, state.edge_labels(proxy))


class _State:
    """The mesh being decimated, numbered 0..n-1, with what each vertex carries."""

    def __init__(self, mesh, chain_edges, chain_labels, checkpoint):
        self.origin = np.flatnonzero(mesh.is_referenced)
        renumber = np.full(len(mesh.V), -1, np.int64)
        renumber[self.origin] = np.arange(len(self.origin))
        self.F = renumber[mesh.F]
        self.P = mesh.V[self.origin]
        self.chains = renumber[chain_edges]
        self.chain_labels = chain_labels
        self.quadric = _face_quadrics(mesh, renumber)
        checkpoint()
        self.area = np.bincount(self.F.ravel(), np.repeat(mesh.face_areas / 3, 3), minlength=len(self.P))
        self.E, self.n_faces, _ = _edges(self.F, self.n)

    @property
    def n(self):
        return len(self.P)

    def collapse_round(self, wanted, checkpoint):
        """Collapse up to ``wanted`` vertices at once; False when none could go.
        ``checkpoint()`` is called between the round's steps."""
        n, E = self.n, self.E
        neighbours = _Adjacency(E, n)
        movable, allowed = self._chain_rules(E)
        small = _component_sizes(E, n) < _MIN_COMPONENT
        a, b = neighbours.source, neighbours.neighbour  # half-edges a -> b, grouped by a
        cost = np.full(len(a), np.inf)
        ok = allowed[neighbours.edge, neighbours.end] & movable[a] & ~small[a]
        candidates = np.flatnonzero(ok)
        terms = self._cost_terms()
        for start in range(0, len(candidates), _COST_CHUNK):
            part = candidates[start:start + _COST_CHUNK]
            cost[part] = self._costs(a[part], b[part], *terms)
            checkpoint()
        choice = neighbours.cheapest(cost)  # every vertex's cheapest collapse, -1 for none
        # the cheaper collapses first, as one by one; among them the order is random
        # (costs vary smoothly: by cost alone few vertices would come first among their neighbours)
        has = choice >= 0
        cheap = np.quantile(cost[choice[has]], _CHEAP_QUANTILE) if has.any() else 0.0
        checkpoint()
        vertex_faces = _vertex_faces(self.F, n)
        chosen, taken, targeted = [], np.zeros(n, bool), np.zeros(n, bool)
        for _ in range(4):
            # of the vertices still free with a cheap candidate, those first among their
            # neighbours in a random order (no two neighbours move, no two onto one
            # vertex); those whose faces would turn or flatten try their next candidate
            # in the next pass
            live = np.flatnonzero((choice >= 0) & ~taken)
            target = np.full(n, -1, np.int64)
            target[live] = b[choice[live]]
            live = live[~targeted[target[live]] & (cost[choice[live]] <= cheap)]
            if not len(live):
                break
            pick = neighbours.first_around(target, live)
            good = self._faces_stay_good(pick, target[pick], vertex_faces)
            chosen.append(np.c_[pick[good], target[pick[good]], choice[pick[good]]])
            cost[choice[pick[~good]]] = np.inf
            mark = np.zeros(n, bool)
            mark[pick[good]] = True
            taken |= neighbours.spread(mark)
            targeted[target[pick[good]]] = True
            choice = neighbours.cheapest(cost)
            checkpoint()
        if not chosen:
            return False
        chosen = np.concatenate(chosen)
        chosen = chosen[np.argsort(cost[chosen[:, 2]], kind="stable")[:wanted]]
        return self._apply(chosen[:, 0], chosen[:, 1], neighbours, checkpoint)

    def _chain_rules(self, E):
        """((n,) bool vertices that may move, (nE, 2) bool whether edge end k may move
        along the edge). A vertex on one chain (two of its edges, one label) moves only
        along it; chain ends and meetings stay."""
        n = self.n
        ends = self.chains
        count = np.bincount(ends.ravel(), minlength=n)
        label_at = np.zeros(n, np.int64)
        label_at[ends.ravel()] = np.repeat(self.chain_labels, 2)
        mixed = np.zeros(n, bool)
        mixed[ends.ravel()] = label_at[ends.ravel()] != np.repeat(self.chain_labels, 2)
        on_chain = count > 0
        movable = (count == 0) | ((count == 2) & ~mixed)
        along = np.zeros(len(E), bool)
        if len(ends):
            chain_keys = np.sort(ends, axis=1) @ np.array([n, 1])
            along[np.searchsorted(E[:, 0] * n + E[:, 1], chain_keys)] = True  # E is sorted
            # nor where the chain's two neighbours are joined by the chain too: the
            # collapse would merge two chain edges
            half = np.r_[ends, ends[:, ::-1]]
            half = half[np.argsort(half[:, 0], kind="stable")]
            middle = half[0::2, 0][(count[half[0::2, 0]] == 2)] if len(half) else half[:0, 0]
            first = np.searchsorted(half[:, 0], middle)
            pair = np.sort(np.c_[half[first, 1], half[first + 1, 1]], axis=1) @ np.array([n, 1])
            movable[middle[np.isin(pair, chain_keys)]] = False
        allowed = np.stack([~on_chain[E[:, k]] | along for k in range(2)], axis=1)
        return movable, allowed

    def _cost_terms(self):
        """((n, 10) the monomials of every vertex's position the quadrics weigh, (n,) every
        vertex's quadric error at itself), for :meth:`_costs`."""
        x, y, z = self.P.T
        one = np.ones(self.n)
        monomials = np.c_[x * x, 2 * x * y, 2 * x * z, 2 * x, y * y, 2 * y * z, 2 * y, z * z, 2 * z, one]
        return monomials, np.einsum("ij,ij->i", self.quadric, monomials)

    def _costs(self, a, b, monomials, at_self):
        """(k,) float64: squared length plus weighted quadric error of moving a onto b."""
        error = (np.einsum("ij,ij->i", self.quadric[a], monomials[b]) + at_self[b]) / (self.area[a] + self.area[b])
        d = self.P[a] - self.P[b]
        return np.einsum("ij,ij->i", d, d) + _ERROR_WEIGHT * np.maximum(error, 0.0)

    def _faces_stay_good(self, a, b, vertex_faces):
        """(k,) bool: moving a onto b keeps a's other faces turned little and not flat."""
        indptr, faces = vertex_faces
        counts = indptr[a + 1] - indptr[a]
        which = np.repeat(np.arange(len(a)), counts)
        face = faces[np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts) + np.repeat(indptr[a], counts)]
        corners = self.F[face]
        kept = ~(corners == b[which, None]).any(axis=1)
        old = self.P[corners]
        new = np.where((corners == a[which, None])[:, :, None], self.P[b[which]][:, None, :], old)
        n_old = np.cross(old[:, 1] - old[:, 0], old[:, 2] - old[:, 0])
        e = new[:, [1, 2, 0]] - new
        n_new = np.cross(e[:, 0], -e[:, 2])
        double_area = np.linalg.norm(n_new, axis=1)
        longest = np.einsum("kij,kij->ki", e, e).max(axis=1)
        turn = np.einsum("ij,ij->i", n_old, n_new) / np.maximum(np.linalg.norm(n_old, axis=1) * double_area, 1e-300)
        bad = kept & ((double_area < _MIN_SHAPE * longest) | (turn < _MIN_TURN_COS))
        return np.bincount(which[bad], minlength=len(a)) == 0

    def _apply(self, a, b, neighbours, checkpoint):
        """Move every vertex a onto its b, those whose collapse would break the surface
        (the link condition, checked on the result) left out, and renumber. False when
        none is left. ``checkpoint()`` is called before every check."""
        n = self.n
        while len(a):
            checkpoint()
            onto = np.arange(n)
            onto[a] = b
            F = onto[self.F]
            F = F[(F[:, 0] != F[:, 1]) & (F[:, 1] != F[:, 2]) & (F[:, 2] != F[:, 0])]
            E, n_faces, broken = _edges(F, n)
            # a vertex whose faces stopped making one fan, or that left the boundary
            faces_at = np.bincount(F.ravel(), minlength=n)
            edges_at = np.bincount(E.ravel(), minlength=n)
            boundary_at = np.bincount(E[n_faces == 1].ravel(), minlength=n)
            was_boundary = np.bincount(self.E[self.n_faces == 1].ravel(), minlength=n) > 0
            broken[(faces_at > 0) & ((edges_at - faces_at != (boundary_at > 0)) | (boundary_at > 2)
                                     | ((boundary_at > 0) != was_boundary))] = True
            if not broken.any():
                break
            near = neighbours.spread(broken)  # the collapses next to a broken vertex stay undone
            keep = ~(near[a] | broken[b])
            a, b = a[keep], b[keep]
        if not len(a):
            return False
        self.quadric[b] += self.quadric[a]  # the b are distinct
        self.area[b] += self.area[a]
        chains = onto[self.chains]
        stays = chains[:, 0] != chains[:, 1]
        alive = np.ones(n, bool)
        alive[a] = False
        renumber = np.cumsum(alive) - 1
        self.F, self.E, self.n_faces = renumber[F], renumber[E], n_faces
        self.chains, self.chain_labels = renumber[chains[stays]], self.chain_labels[stays]
        self.P, self.origin = self.P[alive], self.origin[alive]
        self.quadric, self.area = self.quadric[alive], self.area[alive]
        return True

    def edge_labels(self, proxy):
        """(nE,) int64 chain label of every edge of the final mesh (0: none; the boundary's
        own label dropped)."""
        n = proxy.n_vertices
        key = np.sort(proxy.EV, axis=1) @ np.array([n, 1])
        chain_key = np.sort(self.chains, axis=1) @ np.array([n, 1])
        order = np.argsort(key)
        at = order[np.searchsorted(key, chain_key, sorter=order)]
        labels = np.zeros(proxy.n_edges, np.int64)
        labels[at] = np.maximum(self.chain_labels, 0)
        return labels


def _face_quadrics(mesh, renumber):
    """(n, 10) float64: area-weighted quadrics of the planes of every vertex's faces, as
    the coefficients of x², xy, xz, x, y², yz, y, z², z, 1 (the cross terms halved)."""
    normal = mesh.face_normals
    plane = np.c_[normal, -np.einsum("ij,ij->i", normal, mesh.V[mesh.F[:, 0]])]
    i, j = np.triu_indices(4)
    per_face = (mesh.face_areas / 3)[:, None] * plane[:, i] * plane[:, j]
    n = int(renumber.max()) + 1
    return np.stack([np.bincount(renumber[mesh.F].ravel(), np.repeat(per_face[:, k], 3), minlength=n)
                     for k in range(10)], axis=1)


def _edges(F, n):
    """((nE, 2) int64 the undirected edges (low end first), (nE,) int64 how many faces
    each has, (n,) bool the vertices of edges with more than two faces or two faces that
    run it the same way)."""
    a, b = F.ravel(), F[:, [1, 2, 0]].ravel()
    coded = np.sort(2 * (np.minimum(a, b) * n + np.maximum(a, b)) + (a < b))  # the direction in the lowest bit
    key, forward = coded >> 1, coded & 1
    start = np.flatnonzero(np.r_[True, key[1:] != key[:-1]])
    counts = np.diff(np.r_[start, len(key)])
    ahead = np.add.reduceat(forward, start)
    E = np.c_[key[start] // n, key[start] % n]
    bad = E[(counts > 2) | ((counts == 2) & (ahead != 1))]
    broken = np.zeros(n, bool)
    broken[bad.ravel()] = True
    return E, counts, broken


def _vertex_faces(F, n):
    """(indptr, faces): the faces of every vertex, CSR."""
    grouped = sp.csr_matrix((np.arange(F.size) // 3, (F.ravel(), np.arange(F.size))), shape=(n, F.size))
    return grouped.indptr, grouped.data


def _component_sizes(E, n):
    """(n,) int64: vertices in every vertex's connected component."""
    _, label = connected_components(sp.coo_matrix((np.ones(len(E)), (E[:, 0], E[:, 1])), shape=(n, n)), directed=False)
    return np.bincount(label)[label]


class _Adjacency:
    """The vertex graph of the mesh, as CSR rows of neighbours."""

    def __init__(self, E, n):
        source = np.r_[E[:, 0], E[:, 1]]
        grouped = sp.csr_matrix((np.arange(len(source)), (source, np.r_[E[:, 1], E[:, 0]])), shape=(n, n))
        order = grouped.data  # the half-edges grouped by the vertex they leave
        self.source, self.neighbour = source[order], grouped.indices
        self.edge, self.end = order % len(E), order // len(E)  # the edge of every half-edge, and its end
        self.indptr = grouped.indptr
        self.n = n
        self.order = np.random.default_rng(0).permutation(n).astype(np.float64)

    def _closed_min(self, value):
        """(n,) value's minimum over every vertex and its neighbours."""
        reach = np.full(self.n, np.inf)
        has = self.indptr[1:] > self.indptr[:-1]
        reach[has] = np.minimum.reduceat(value[self.neighbour], self.indptr[:-1][has])
        return np.minimum(reach, value)

    def cheapest(self, cost):
        """(n,) int64 the cheapest half-edge out of every vertex (cost : (2 nE,) float64
        per half-edge), -1 where all cost inf."""
        has = self.indptr[1:] > self.indptr[:-1]
        least = np.full(self.n, np.inf)
        least[has] = np.minimum.reduceat(cost, self.indptr[:-1][has])
        at = np.where(cost == least[self.source], np.arange(len(cost)), len(cost))
        first = np.full(self.n, len(cost))
        first[has] = np.minimum.reduceat(at, self.indptr[:-1][has])
        return np.where(np.isfinite(least), first, -1)

    def spread(self, mask):
        """(n,) bool: the vertices of ``mask`` and their neighbours."""
        return self._closed_min(np.where(mask, -1.0, 0.0)) < 0

    def first_around(self, target, live):
        """(k,) int64 those of the ``live`` vertices that come before their live neighbours
        and before every other live vertex collapsing onto the same target (target : (n,)
        int64), in a fixed random order: then about a fifth of them are chosen."""
        n = self.n
        rank = np.full(n, np.inf)
        rank[live] = self.order[live]
        aimed = np.full(n, np.inf)  # the best rank collapsing onto every vertex
        np.minimum.at(aimed, target[live], rank[live])
        return live[(rank[live] <= self._closed_min(rank)[live]) & (rank[live] <= aimed[target[live]])]
