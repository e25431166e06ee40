import os

import numpy as np
import pytest

import core
from conftest import DATA, FIELD_FILES, data, load_mesh


def test_every_shared_file_reads():
    for name in sorted(os.listdir(DATA)):
        path = data(name)
        if name.endswith((".off", ".obj")):
            pm = core.read_mesh(path)
            core.TriMesh(pm.V, pm.F)
        elif name.endswith(".rawfield"):
            N, vec = core.read_raw_field(path)
            assert vec.shape[1:] == (N, 3)
        elif name.endswith(".sings"):
            core.read_singularities(path)
        elif name.endswith(".dmat"):
            assert core.read_dmat(path).ndim == 1


@pytest.mark.parametrize("name", sorted(FIELD_FILES))
def test_raw_field_round_trip_is_byte_exact(name, tmp_path):
    N, vec = core.read_raw_field(data(name))
    out = tmp_path / name
    core.write_raw_field(out, vec)
    assert out.read_bytes() == open(data(name), "rb").read()
    # full precision keeps every bit
    core.write_raw_field(out, vec * np.pi, precision=17)
    assert np.array_equal(core.read_raw_field(out)[1], vec * np.pi)


def test_singularities_round_trip(tmp_path):
    N, el, ix = core.read_singularities(data("bumpy.sings"))
    assert N == 4 and list(el) == [0, 3, 12, 15, 249, 258, 276, 285] and set(ix) == {1}
    core.write_singularities(tmp_path / "s.sings", N, el, ix)
    N2, el2, ix2 = core.read_singularities(tmp_path / "s.sings")
    assert N2 == N and np.array_equal(el, el2) and np.array_equal(ix, ix2)
    # content identical to the shipped file but for its missing final newline
    assert (tmp_path / "s.sings").read_text().rstrip("\n") == open(data("bumpy.sings")).read()


def test_glued_minus_signs_are_read(tmp_path):
    p = tmp_path / "g.sings"
    p.write_text("4 2\n10-1\n7 1\n")
    assert list(core.read_singularities(p)[2]) == [-1, 1]


def test_matching_round_trip(tmp_path):
    m = load_mesh("vase.off")
    matching = np.arange(m.n_edges) % 4
    core.write_matching(tmp_path / "v.matching", 4, m.EF, m.EV, matching, m.FE)
    N, EF, EV, mt, FE = core.read_matching(tmp_path / "v.matching")
    assert N == 4
    for a, b in ((EF, m.EF), (EV, m.EV), (mt, matching), (FE, m.FE)):
        assert np.array_equal(a, b)


def test_dmat():
    ids = core.read_dmat(data("spheres_constFaces.dmat"))
    assert ids.shape == (98,) and ids[0] == 9 and ids[-1] == 1070


@pytest.mark.parametrize("ext", ["off", "obj"])
def test_mesh_round_trip_and_polygons(ext, tmp_path):
    m = load_mesh("torus.obj")
    core.write_mesh(tmp_path / f"t.{ext}", m.V, m.F)
    pm = core.read_mesh(tmp_path / f"t.{ext}")
    assert np.array_equal(pm.V, m.V) and np.array_equal(pm.F, m.F)
    # a quad and a pentagon: triangulated on read, written back as polygons
    V = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [2, 0.5, 0], [1.5, 1.5, 0]]
    faces = [[0, 1, 2, 3], [1, 4, 5, 2]]
    core.write_mesh(tmp_path / f"q.{ext}", V, faces)
    pm = core.read_mesh(tmp_path / f"q.{ext}")
    assert [list(f) for f in pm.faces] == faces
    assert pm.F.tolist() == [[0, 1, 2], [0, 2, 3], [1, 4, 5], [1, 5, 2]]
    assert list(pm.triangle_to_face) == [0, 0, 1, 1]
    assert core.TriMesh(pm.V, pm.F).euler_characteristic == 1


MALFORMED = {
    "bad.rawfield": ("4 2\n1 2 3 4 5 6 7 8 9 10 11 12\n1 2 3\n", "line 3"),
    "short.rawfield": ("4 3\n" + "1 " * 12 + "\n", "line 2"),
    "bad.sings": ("4 1\nx\n", "line 2"),
    "head.sings": ("four\n", "line 1"),
    "bad.off": ("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1\n3 0 1 2\n", "line 5"),
    "range.off": ("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n", "line 6"),
    "bad.obj": ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n", "line 4"),
    "bad.matching": ("4 1 1\n0 1 2\n", "line 2"),
    "bad.dmat": ("1 3\n1\n2\n", "line 3"),
}


@pytest.mark.parametrize("name", sorted(MALFORMED))
def test_malformed_files_name_file_and_line(name, tmp_path):
    text, where = MALFORMED[name]
    p = tmp_path / name
    p.write_text(text)
    reader = {
        "rawfield": core.read_raw_field, "sings": core.read_singularities, "off": core.read_mesh,
        "obj": core.read_mesh, "matching": core.read_matching, "dmat": core.read_dmat,
    }[name.split(".")[1]]
    with pytest.raises(core.FileFormatError) as err:
        reader(p)
    assert name in str(err.value) and where in str(err.value)


def test_missing_file():
    with pytest.raises(core.FileFormatError, match="cannot be read"):
        core.read_raw_field("/nonexistent/x.rawfield")
