"""Blender session for the extension tests: a throwaway user folder, the built zip
installed through Blender's own extension installer, and a clean exit.

The zip is the running Python's dist/*-py3XX-linux_x64.zip (or
DIRECTIONAL_EXTENSION_ZIP). The virtual environment running these tests has bpy and
pytest only, no scipy or xatlas, so the wheels bundled in the zip are what runs.
"""

import glob
import importlib
import os
import sys
import tempfile

import numpy as np
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DATA = os.path.join(os.path.dirname(ROOT), "shared", "data")
USER_DIR = tempfile.mkdtemp(prefix="directional-blender-user-")
os.environ["BLENDER_USER_RESOURCES"] = USER_DIR  # before bpy is imported

import bpy  # noqa: E402

MODULE = "bl_ext.user_default.directional_fields"


def _zip_path():
    path = os.environ.get("DIRECTIONAL_EXTENSION_ZIP")
    if path:
        return path
    python = f"py{sys.version_info.major}{sys.version_info.minor}"
    found = sorted(glob.glob(os.path.join(ROOT, "dist", f"*-{python}-linux_x64.zip")))
    if not found:
        raise RuntimeError("No extension zip in dist/: run 'make extension' first.")
    return found[-1]


@pytest.fixture(scope="session", autouse=True)
def extension():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.extensions.package_install_files(filepath=_zip_path(), repo="user_default", enable_on_install=True)
    assert MODULE in sys.modules, "the extension did not enable"
    yield sys.modules[MODULE]
    # Blender 4.5 hangs at exit while add-on classes stay registered
    bpy.ops.preferences.addon_disable(module=MODULE)


@pytest.fixture(scope="session")
def core(extension):
    return importlib.import_module(MODULE + ".core")


@pytest.fixture(autouse=True)
def empty_scene(extension):
    """Remove every object and data-block a test made (factory settings would also
    reset the preferences and so disable the extension)."""
    yield
    kinds = ["objects", "meshes", "materials", "pointclouds", "grease_pencils", "grease_pencils_v3", "annotations",
             "collections"]
    ids = [item for kind in kinds if hasattr(bpy.data, kind) for item in getattr(bpy.data, kind)]
    bpy.data.batch_remove(ids)


def run(op, ob, **kwargs):
    """Call an operator the way a script does, with ``ob`` active and selected."""
    with bpy.context.temp_override(active_object=ob, object=ob, selected_objects=[ob],
                                   selected_editable_objects=[ob]):
        return op(**kwargs)


def mesh_object(name, V, faces):
    """A new mesh object from positions and a list of polygons."""
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata([tuple(v) for v in np.asarray(V, float)], [], [list(map(int, f)) for f in faces])
    mesh.update()
    ob = bpy.data.objects.new(name, mesh)
    bpy.context.scene.collection.objects.link(ob)
    return ob


def arrays(ob):
    """(V (n,3) float64, triangles (m,3) int64, triangle polygon (m,)) of a mesh object."""
    me = ob.data
    V = np.empty(3 * len(me.vertices), np.float32)
    me.attributes["position"].data.foreach_get("vector", V)
    me.calc_loop_triangles()
    T = np.empty(3 * len(me.loop_triangles), np.int32)
    me.loop_triangles.foreach_get("vertices", T)
    P = np.empty(len(me.loop_triangles), np.int32)
    me.loop_triangles.foreach_get("polygon_index", P)
    return V.reshape(-1, 3).astype(float), T.reshape(-1, 3).astype(np.int64), P.astype(np.int64)


def geometry_snapshot(ob):
    """Everything that defines the source mesh's geometry, to check it is left untouched."""
    me = ob.data
    V = np.empty(3 * len(me.vertices), np.float32)
    if len(me.vertices):
        me.attributes["position"].data.foreach_get("vector", V)
    loops = np.empty(len(me.loops), np.int32)
    if len(me.loops):
        me.attributes[".corner_vert"].data.foreach_get("value", loops)
    starts = np.empty(len(me.polygons), np.int32)
    me.polygons.foreach_get("loop_start", starts)
    edges = np.empty(2 * len(me.edges), np.int32)
    me.edges.foreach_get("vertices", edges)
    return V.tobytes(), loops.tobytes(), starts.tobytes(), edges.tobytes(), tuple(ob.matrix_world)
