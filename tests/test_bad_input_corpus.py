"""A corpus of bad and awkward meshes, each run through the whole pipeline: TriMesh, field
design, cone splitting, seamless integration, isoline meshing and quad_remesh.

Every step either raises one of the core's own errors, with a message that says what is
wrong, or gives a result; a result that calls itself valid is checked independently
(edge use, orientation, parts and Euler characteristic, distance to the input)."""

import numpy as np
import pytest

import core
from conftest import load_mesh, tetrahedron


def _torus():
    m = load_mesh("torus.obj")
    return m.V.copy(), m.F.copy()


def _moved(vertex, value, add=False):
    """The torus with one vertex's coordinates set to (or, with ``add``, moved by) value."""
    V, F = _torus()
    V[vertex] = V[vertex] + value if add else value
    return V, F


def _with(V, F, extra_V=(), extra_F=()):
    V2 = np.r_[V, np.reshape(np.asarray(extra_V, float), (-1, 3))]
    return V2, np.r_[F, np.reshape(np.asarray(extra_F, np.int64), (-1, 3))]


def _fin():
    V, F = _torus()
    a, b = F[0, 0], F[0, 1]
    return _with(V, F, [(V[a] + V[b]) / 2 + [0, 0, 0.5]], [[a, b, len(V)]])


def _bowtie():
    V, F = tetrahedron()
    return np.r_[V, V[1:] + [0, 0, -1.5]], np.r_[F, np.where(F == 0, 0, F + 3)]


def _flipped_face():
    V, F = _torus()
    F[7] = F[7, ::-1]
    return V, F


def _moebius(k=16):
    t = np.linspace(0, 2 * np.pi, k, endpoint=False)
    ring = np.c_[np.cos(t), np.sin(t), np.zeros(k)]
    twist = np.c_[np.cos(t / 2) * np.cos(t), np.cos(t / 2) * np.sin(t), np.sin(t / 2)]
    V = np.r_[ring + 0.3 * twist, ring - 0.3 * twist]
    F = []
    for i in range(k):
        j = (i + 1) % k
        top, bottom = (j, k + j) if j else (k, 0)
        F += [[i, k + i, bottom], [i, bottom, top]]
    return V, np.array(F)


def _needles(n=60):
    x = np.linspace(0, 1, n + 1)
    V = np.r_[np.c_[x, np.zeros(n + 1), np.zeros(n + 1)], np.c_[x, np.full(n + 1, 1e-4), np.zeros(n + 1)]]
    i = np.arange(n)
    return V, np.r_[np.c_[i, i + 1, n + 1 + i + 1], np.c_[i, n + 1 + i + 1, n + 1 + i]]


def _sliver_fan(n=300):
    angles = np.linspace(0, 2 * np.pi, n, endpoint=False)
    V = np.r_[[[0.0, 0, 0]], np.c_[np.cos(angles), np.sin(angles), np.zeros(n)]]
    i = np.arange(n)
    return V, np.c_[np.zeros(n, np.int64), 1 + i, 1 + (i + 1) % n]


def _scaled_pair():
    s = load_mesh("spherers.obj")
    return np.r_[s.V, 1e-3 * s.V + 3 * s.bounding_box_diagonal], np.r_[s.F, s.F + s.n_vertices]


def _soup(n=40):
    """n separate triangles, none sharing a vertex."""
    rng = np.random.default_rng(1)
    centers = rng.uniform(-5, 5, (n, 1, 3))
    V = (centers + rng.normal(size=(n, 3, 3))).reshape(-1, 3)
    return V, np.arange(3 * n).reshape(-1, 3)


def _mesh(name, transform=lambda V: V):
    m = load_mesh(name)
    return transform(m.V.copy()), m.F.copy()


def _two_parts():
    a, b = load_mesh("bumpy.off"), load_mesh("torus.obj")
    return np.r_[a.V, b.V + [10.0, 0, 0]], np.r_[a.F, b.F + a.n_vertices]


SQUARE = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0.0]])
CORPUS = {
    "empty": lambda: (np.zeros((0, 3)), np.zeros((0, 3), np.int64)),
    "faces without vertices": lambda: (np.zeros((0, 3)), [[0, 1, 2]]),
    "a NaN vertex": lambda: _moved(0, np.nan),
    "an infinite vertex": lambda: _moved(40, np.inf),
    "coordinates of 1e160": lambda: _mesh("torus.obj", lambda V: V * 1e160),
    "an index out of range": lambda: _with(*_torus(), (), [[0, 1, 10_000]]),
    "a negative index": lambda: _with(*_torus(), (), [[0, 1, -3]]),
    "fractional indices": lambda: (SQUARE, [[0, 1, 2.5]]),
    "two-dimensional positions": lambda: (SQUARE[:, :2], [[0, 1, 2]]),
    "quads given as faces": lambda: (SQUARE, [[0, 1, 2, 3]]),
    "text for positions": lambda: ([["a", "b", "c"]] * 3, [[0, 1, 2]]),
    "a face using a vertex twice": lambda: _with(*_torus(), (), [[0, 0, 1]]),
    "a face of zero area": lambda: _with(*_torus(), [[5, 5, 5], [6, 5, 5], [7, 5, 5]],
                                         np.array([[0, 1, 2]]) + 576),
    "a fin on an edge": _fin,
    "two tetrahedra touching at a vertex": _bowtie,
    "one face turned": _flipped_face,
    "a Moebius strip": _moebius,
    "loose vertices": lambda: _with(*_torus(), np.random.default_rng(0).normal(size=(12, 3))),
    "one triangle": lambda: (SQUARE, [[0, 1, 2]]),
    "two triangles": lambda: (SQUARE, [[0, 1, 2], [0, 2, 3]]),
    "a tetrahedron": tetrahedron,
    "a strip of needles": _needles,
    "a fan of slivers": _sliver_fan,
    "a sphere beside one 1000 times smaller": _scaled_pair,
    "a soup of separate triangles": _soup,
    "two parts, genus 0 and 1": _two_parts,
    "an open plane": lambda: _mesh("plane.obj"),
    "two boundary loops": lambda: _mesh("half-torus.obj"),
    "a torus with a hole": lambda: _mesh("chipped-torus.obj"),
    "a torus far from the origin": lambda: _mesh("torus.obj", lambda V: V + 1e6),
    "a tiny torus": lambda: _mesh("torus.obj", lambda V: V * 1e-6),
    "a huge torus": lambda: _mesh("torus.obj", lambda V: V * 1e6),
    "a spike": lambda: _moved(0, 3.0, add=True),
}


def _fails_clearly(step, *args, **kwargs):
    """(result, None), or (None, error) for one of the core's errors with a useful message;
    any other exception fails the test."""
    try:
        return step(*args, **kwargs), None
    except core.DirectionalError as error:
        message = str(error)
        assert len(message) > 30 and "Traceback" not in message, message
        return None, error


def _independently_valid(mesh, V, faces):
    """Edge use, orientation, parts and Euler characteristic of polygons, against the input,
    with no code of the checks under test."""
    start = np.concatenate(faces)
    end = np.concatenate([np.roll(f, -1) for f in faces])
    directed = start * len(V) + end
    undirected = np.minimum(start, end) * len(V) + np.maximum(start, end)
    assert len(np.unique(directed)) == len(directed), "an edge is run twice the same way"
    assert np.unique(undirected, return_counts=True)[1].max() <= 2, "an edge in more than two polygons"
    used = np.unique(start)
    chi = len(used) - len(np.unique(undirected)) + len(faces)
    assert chi == mesh.euler_characteristic
    span = np.linalg.norm(V[used] - mesh.V[mesh.is_referenced].mean(axis=0), axis=1).max()
    assert span <= 1.2 * np.linalg.norm(mesh.V[mesh.is_referenced] - mesh.V[mesh.is_referenced].mean(axis=0),
                                        axis=1).max()


@pytest.mark.parametrize("case", sorted(CORPUS))
def test_every_step_gives_a_clear_error_or_a_result_that_is_what_it_says(case):
    V, F = CORPUS[case]()
    before = repr((np.asarray(V, dtype=object).tolist(), np.asarray(F, dtype=object).tolist()))
    mesh, error = _fails_clearly(core.TriMesh, V, F)
    assert repr((np.asarray(V, dtype=object).tolist(), np.asarray(F, dtype=object).tolist())) == before
    if mesh is None:
        assert isinstance(error, core.MeshError)
        # a repair either makes a mesh of it or says why not
        repaired, _ = _fails_clearly(core.repair_mesh, V, F)
        if repaired is not None:
            core.TriMesh(repaired.mesh.V, repaired.mesh.F)
        return
    bundle = core.FaceTangentBundle(mesh)
    field, error = _fails_clearly(core.power_field, bundle, 4)
    if field is None:
        return
    matched = core.split_cones(core.principal_matching(field.to_raw()))
    scale = 1 / np.sqrt(mesh.face_areas.sum() / 120)
    uv, error = _fails_clearly(core.seamless_integration, matched, scale=scale, round_singularities=True)
    if uv is not None:
        polygons, error = _fails_clearly(core.mesh_isolines, uv, mesh)
        if polygons is not None and polygons.valid:
            _independently_valid(mesh, polygons.V, polygons.faces)
        elif polygons is not None:
            assert polygons.problems and all(isinstance(p, str) and p for p in polygons.problems)
    result, error = _fails_clearly(core.quad_remesh, mesh, 120)
    if result is not None:
        if result.valid:
            _independently_valid(mesh, result.V, result.faces)
        else:
            assert "not a valid surface" in result.message


def test_the_corpus_is_large_enough():
    assert len(CORPUS) >= 30
