"""Shared fixtures: the meshes and fields of ../shared/data, and small hand-made meshes."""

import os
import sys

import numpy as np
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
DATA = os.path.join(os.path.dirname(ROOT), "shared", "data")

import core  # noqa: E402

MESH_FILES = sorted(f for f in os.listdir(DATA) if f.endswith((".off", ".obj")))
FIELD_FILES = {
    "bumpy.rawfield": "bumpy.off",
    "torus.rawfield": "torus.obj",
    "torus_twosings.rawfield": "torus.obj",
    "vase-2.rawfield": "vase.off",
    "vase-4.rawfield": "vase.off",
    "vase-7.rawfield": "vase.off",
    "train-station-5.rawfield": "train-station.off",
}


def data(name):
    return os.path.join(DATA, name)


_cache = {}


def load_mesh(name):
    if name not in _cache:
        pm = core.read_mesh(data(name))
        _cache[name] = core.TriMesh(pm.V, pm.F)
    return _cache[name]


def load_field(name):
    mesh = load_mesh(FIELD_FILES[name])
    N, vectors = core.read_raw_field(data(name))
    return core.CartesianField.from_extrinsic(core.FaceTangentBundle(mesh), vectors)


def tetrahedron():
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float)
    F = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    return V, F


def two_components():
    """bumpy and torus side by side in one mesh, with the fields they come with."""
    a, b = load_mesh("bumpy.off"), load_mesh("torus.obj")
    V = np.concatenate([a.V, b.V + [10.0, 0, 0]])
    F = np.concatenate([a.F, b.F + len(a.V)])
    _, va = core.read_raw_field(data("bumpy.rawfield"))
    _, vb = core.read_raw_field(data("torus.rawfield"))
    return core.TriMesh(V, F), np.concatenate([va, vb])


@pytest.fixture(params=MESH_FILES)
def mesh_name(request):
    return request.param


@pytest.fixture(params=sorted(FIELD_FILES))
def field_name(request):
    return request.param
