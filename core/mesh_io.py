"""Reading and writing OFF and OBJ meshes.

Polygonal faces are triangulated on read and a map from every triangle back to its
polygon is returned, so that results can be written per original polygon. A polygon is
split as a fan from its first corner where that fan's triangles all face the polygon's
way; a concave polygon, or one with corners in a straight line, is split by ear
clipping in its plane instead, and one that cannot be split without a flipped or flat
triangle is refused, naming it and its line.

Example: an OBJ file written reads back as the same polygons

>>> import numpy as np
>>> import core
>>> x, y = np.meshgrid(np.arange(5.0), np.arange(5.0), indexing="ij")
>>> V = np.c_[x.ravel(), y.ravel(), np.zeros(25)]
>>> i, j = np.meshgrid(np.arange(4), np.arange(4), indexing="ij")
>>> a = (i * 5 + j).ravel()
>>> quads = list(np.c_[a, a + 5, a + 6, a + 1])
>>> grid = core.TriMesh(V, np.r_[np.c_[a, a + 5, a + 6], np.c_[a, a + 6, a + 1]])
>>> import os, tempfile
>>> path = os.path.join(tempfile.mkdtemp(), "grid.obj")
>>> core.write_mesh(path, V, quads)
>>> again = core.read_mesh(path)
>>> bool(np.array_equal(again.V, V)), len(again.faces), len(again.F)
(True, 16, 32)
"""

import numpy as np

from .errors import FileFormatError

# as TriMesh's: a triangle this flat for its longest edge has no trustworthy plane
_FLAT = 1e-12


class PolygonMesh:
    """Vertices and polygons as read from a file.

    Parameters
    ----------
    V : (nV, 3) array_like of float
    faces : sequence of sequences of int
    lines : (len(faces),) int, optional
        The line of every polygon in ``path``, to name it in an error.
    path : str, optional
        The file the polygons were read from. Without it a polygon that cannot be split
        well keeps its fan (a caller's own polygons, e.g. a remesher's, whose flips are
        measured elsewhere).

    Attributes
    ----------
    V : (nV, 3) float64
    faces : list of (k,) int64 arrays, one per polygon (k >= 3).
    F : (nT, 3) int64, the triangulation of ``faces`` (see the module).
    triangle_to_face : (nT,) int64, polygon of every triangle.

    Raises
    ------
    FileFormatError
        With ``path``: a polygon that cannot be split into triangles that face its way
        (it crosses itself, or its corners lie on one line).
    """

    def __init__(self, V, faces, lines=None, path=None):
        self.V = np.asarray(V, dtype=np.float64).reshape(-1, 3)
        self.faces = [np.asarray(f, dtype=np.int64) for f in faces]
        sizes = np.array([len(f) for f in self.faces], dtype=np.int64)
        if sizes.size and np.all(sizes == 3):
            self.F = np.array(self.faces, dtype=np.int64).reshape(-1, 3)
            self.triangle_to_face = np.arange(len(self.faces), dtype=np.int64)
            return
        n_tri = np.maximum(sizes - 2, 0)
        owner = np.repeat(np.arange(len(sizes)), n_tri)
        offset = np.arange(n_tri.sum()) - np.repeat(np.cumsum(n_tri) - n_tri, n_tri)
        flat = np.concatenate(self.faces) if self.faces else np.zeros(0, np.int64)
        start = np.cumsum(sizes) - sizes
        base = start[owner]
        F = np.stack([flat[base], flat[base + offset + 1], flat[base + offset + 2]], axis=1)
        for k in _badly_fanned(self.V, self.faces, F, owner, sizes):
            corners = _ear_clipping(self.V, self.faces[k])
            if corners is not None:
                F[owner == k] = corners
            elif path is not None:
                raise FileFormatError(f"{path}, line {lines[k]}: polygon {k} ({sizes[k]} corners) cannot be split "
                                      "into triangles that face its way: it crosses itself or its corners lie on "
                                      "one line.")
        self.F = F
        self.triangle_to_face = owner

    @property
    def is_triangle_mesh(self):
        return all(len(f) == 3 for f in self.faces)


def _newell_normals(V, faces, sizes):
    """(len(faces), 3) the area vectors of the polygons (Newell's formula)."""
    flat = np.concatenate(faces)
    nxt = np.concatenate([np.roll(f, -1) for f in faces])
    owner = np.repeat(np.arange(len(faces)), sizes)
    terms = np.cross(V[flat], V[nxt])
    return np.stack([np.bincount(owner, terms[:, d], len(faces)) for d in range(3)], axis=1) / 2


def _badly_fanned(V, faces, F, owner, sizes):
    """Polygons of more than three corners whose fan has a flat triangle or one that faces
    against the polygon."""
    if not np.all(np.isfinite(V)) or not len(F):
        return []
    normal = _newell_normals(V, faces, sizes)
    cross = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    longest = np.max([np.sum((V[F[:, i]] - V[F[:, j]]) ** 2, axis=1) for i, j in ((0, 1), (1, 2), (2, 0))], axis=0)
    bad = (np.einsum("ij,ij->i", cross, normal[owner]) <= 0) | (np.linalg.norm(cross, axis=1) <= _FLAT * longest)
    return np.unique(owner[bad & (sizes[owner] > 3)])


def _ear_clipping(V, polygon):
    """(k - 2, 3) int64 triangles of a simple polygon of k corners, each facing the
    polygon's way and none flat, or None where there is no such split."""
    P = V[polygon]
    normal = _newell_normals(V, [polygon], np.array([len(polygon)]))[0]
    size = np.linalg.norm(normal)
    if not size > 0:
        return None
    normal /= size
    u = np.cross(normal, [1.0, 0, 0] if abs(normal[0]) < 0.9 else [0, 1.0, 0])
    u /= np.linalg.norm(u)
    xy = np.stack([P @ u, P @ np.cross(normal, u)], axis=1)  # counter-clockwise in this plane
    scale = np.ptp(xy, axis=0).max() ** 2
    left = list(range(len(polygon)))
    triangles = []
    while len(left) > 3:
        for at in range(len(left)):
            a, b, c = left[at - 1], left[at], left[(at + 1) % len(left)]
            ab, ac = xy[b] - xy[a], xy[c] - xy[a]
            if ab[0] * ac[1] - ab[1] * ac[0] <= _FLAT * scale:
                continue  # reflex or flat: not an ear
            others = [i for i in left if i not in (a, b, c)]
            if others and _in_triangle(xy[others], xy[a], xy[b], xy[c]).any():
                continue
            triangles.append((a, b, c))
            left.pop(at)
            break
        else:
            return None
    a, b, c = left
    ab, ac = xy[b] - xy[a], xy[c] - xy[a]
    if ab[0] * ac[1] - ab[1] * ac[0] <= _FLAT * scale:
        return None
    triangles.append((a, b, c))
    return polygon[np.array(triangles)]


def _in_triangle(points, a, b, c):
    """(m,) bool: points inside or on the counter-clockwise triangle abc."""
    def side(p, q):
        return (q[0] - p[0]) * (points[:, 1] - p[1]) - (q[1] - p[1]) * (points[:, 0] - p[0])
    return (side(a, b) >= 0) & (side(b, c) >= 0) & (side(c, a) >= 0)


def _fail(path, line_no, message):
    raise FileFormatError(f"{path}, line {line_no}: {message}")


def read_mesh(path):
    """Read an OFF or OBJ file (chosen by extension).

    Parameters
    ----------
    path : str

    Returns
    -------
    PolygonMesh
        Its ``V`` and ``F`` feed :class:`TriMesh`; ``faces`` keeps the polygons.
    """
    path = str(path)
    lower = path.lower()
    if lower.endswith(".off"):
        return _read_off(path)
    if lower.endswith(".obj"):
        return _read_obj(path)
    raise FileFormatError(f"{path}: unknown mesh format (expected .off or .obj).")


def _read_lines(path):
    try:
        with open(path, "r", encoding="utf-8", errors="replace") as f:
            text = f.read()
    except OSError as e:
        raise FileFormatError(f"{path}: cannot be read ({e.strerror}).") from None
    if "\0" in text:
        raise FileFormatError(f"{path}: not a text file (it holds binary data).")
    return text.splitlines()


def _read_off(path):
    lines = _read_lines(path)
    entries = []  # (line number, tokens) without comments and blank lines
    for i, line in enumerate(lines, 1):
        line = line.split("#", 1)[0].strip()
        if line:
            entries.append((i, line.split()))
    if not entries or not entries[0][1][0].upper().endswith("OFF"):
        _fail(path, entries[0][0] if entries else 1, "an OFF file must start with 'OFF'.")
    header = entries[0][1][1:]
    pos = 1
    if not header:
        if len(entries) < 2:
            _fail(path, 1, "missing the 'vertices faces edges' counts.")
        header = entries[1][1]
        pos = 2
    line_no = entries[pos - 1][0]
    try:
        n_v, n_f = int(header[0]), int(header[1])
    except (ValueError, IndexError):
        _fail(path, line_no, "expected the counts 'vertices faces edges'.")
    if n_v < 0 or n_f < 0 or len(entries) < pos + n_v + n_f:
        _fail(path, line_no, f"the header announces {n_v} vertices and {n_f} faces, "
              f"but the file has only {len(entries) - pos} data lines.")
    V = np.empty((n_v, 3))
    for k in range(n_v):
        i, tok = entries[pos + k]
        try:
            V[k] = [float(t) for t in tok[:3]]
        except ValueError:
            _fail(path, i, f"vertex {k}: expected three numbers, got '{' '.join(tok)}'.")
        if len(tok) < 3:
            _fail(path, i, f"vertex {k}: expected three numbers, got '{' '.join(tok)}'.")
    faces, face_lines = [], []
    for k in range(n_f):
        i, tok = entries[pos + n_v + k]
        try:
            d = int(tok[0])
            idx = [int(t) for t in tok[1:1 + d]]
        except ValueError:
            _fail(path, i, f"face {k}: expected integer vertex indices, got '{' '.join(tok)}'.")
        if d < 3 or len(idx) != d:
            _fail(path, i, f"face {k}: a face needs its size followed by that many indices.")
        if min(idx) < 0 or max(idx) >= n_v:
            _fail(path, i, f"face {k}: vertex index out of range 0..{n_v - 1}.")
        faces.append(idx)
        face_lines.append(i)
    return PolygonMesh(V, faces, face_lines, path)


def _read_obj(path):
    lines = _read_lines(path)
    verts, faces, face_lines = [], [], []
    for i, line in enumerate(lines, 1):
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        tok = line.split()
        if tok[0] == "v":
            try:
                verts.append([float(t) for t in tok[1:4]])
            except ValueError:
                _fail(path, i, f"expected 'v x y z', got '{line}'.")
            if len(tok) < 4:
                _fail(path, i, f"expected 'v x y z', got '{line}'.")
        elif tok[0] == "f":
            try:
                idx = [int(t.split("/")[0]) for t in tok[1:]]
            except ValueError:
                _fail(path, i, f"expected 'f' followed by vertex indices, got '{line}'.")
            n = len(verts)
            idx = [j - 1 if j > 0 else n + j for j in idx]
            if len(idx) < 3:
                _fail(path, i, "a face needs at least three vertices.")
            if min(idx) < 0 or max(idx) >= n:
                _fail(path, i, f"vertex index out of range (only {n} vertices so far).")
            faces.append(idx)
            face_lines.append(i)
    if not faces:
        raise FileFormatError(f"{path}: no faces ('f' lines); found {len(verts)} vertices ('v' lines)."
                              if verts else f"{path}: no vertices or faces ('v' and 'f' lines).")
    return PolygonMesh(np.array(verts, dtype=np.float64).reshape(-1, 3), faces, face_lines, path)


def write_mesh(path, V, faces, precision=None):
    """Write an OFF or OBJ file (chosen by extension).

    Parameters
    ----------
    path : str
    V : (nV, 3) float
    faces : (nF, 3) int array, or a list of index sequences for polygonal meshes
    precision : int, optional
        Significant digits; by default 17 (doubles written exactly).

    Returns
    -------
    None
    """
    path = str(path)
    fmt = f"%.{precision or 17}g"
    V = np.asarray(V, dtype=np.float64)
    faces = [np.asarray(f, dtype=np.int64) for f in faces]
    vert_lines = [" ".join(fmt % x for x in row) for row in V]
    if path.lower().endswith(".off"):
        out = ["OFF", f"{len(V)} {len(faces)} 0"] + vert_lines
        out += [f"{len(f)} " + " ".join(map(str, f)) for f in faces]
    elif path.lower().endswith(".obj"):
        out = ["v " + line for line in vert_lines]
        out += ["f " + " ".join(str(i + 1) for i in f) for f in faces]
    else:
        raise FileFormatError(f"{path}: unknown mesh format (expected .off or .obj).")
    with open(path, "w", encoding="utf-8") as f:
        f.write("\n".join(out) + "\n")
