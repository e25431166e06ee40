"""Reading and writing OFF and OBJ meshes.

Polygonal faces are triangulated on read (as a fan from the polygon's first
corner) and a map from every triangle back to its polygon is returned, so that
results can be written per original polygon.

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


class PolygonMesh:
    """Vertices and polygons as read from a file.

    Attributes
    ----------
    V : (nV, 3) float64
    faces : list of (k,) int64 arrays, one per polygon (k >= 3).
    F : (nT, 3) int64, the fan triangulation of ``faces``.
    triangle_to_face : (nT,) int64, polygon of every triangle.
    """

    def __init__(self, V, faces):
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
        self.F = np.stack([flat[base], flat[base + offset + 1], flat[base + offset + 2]], axis=1)
        self.triangle_to_face = owner

    @property
    def is_triangle_mesh(self):
        return all(len(f) == 3 for f in self.faces)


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
    faces = []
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
    return PolygonMesh(V, faces)


def _read_obj(path):
    lines = _read_lines(path)
    verts, faces = [], []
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
    if not faces:
        raise FileFormatError(f"{path}: no faces ('f' lines); found {len(verts)} vertices ('v' lines)."
                              if verts else f"{path}: no vertices or faces ('v' and 'f' lines).")
    return PolygonMesh(np.array(verts, dtype=np.float64).reshape(-1, 3), faces)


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
