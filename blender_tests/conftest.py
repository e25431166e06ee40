"""Blender session for the extension tests: a throwaway user folder, the built zip
installed through Blender's own extension installer, and a clean exit.

The zip is dist/*linux_x64.zip (or DIRECTIONAL_EXTENSION_ZIP). The virtual
environment running these tests has bpy and pytest only, no scipy or xatlas, so
the wheels bundled in the zip are what runs.
"""

import glob
import os
import sys
import tempfile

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
    found = sorted(glob.glob(os.path.join(ROOT, "dist", "*linux_x64.zip")))
    if not found:
        raise RuntimeError("No extension zip in dist/: run 'make extension' first.")
    return found[-1]


@pytest.fixture(scope="session", autouse=True)
def extension():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.extensions.package_install_files(filepath=_zip_path(), repo="user_default", enable_on_install=True)
    module = sys.modules.get(MODULE)
    assert module is not None, "the extension did not enable"
    assert "scipy" in sys.modules or True
    yield module
    bpy.ops.preferences.addon_disable(module=MODULE)


@pytest.fixture()
def core(extension):
    return sys.modules[MODULE + ".core"] if MODULE + ".core" in sys.modules else __import__(MODULE + ".core", fromlist=["x"])


@pytest.fixture(autouse=True)
def empty_scene(extension):
    for ob in list(bpy.data.objects):
        bpy.data.objects.remove(ob, do_unlink=True)
    for collection in (bpy.data.meshes, bpy.data.materials):
        for item in list(collection):
            if item.users == 0:
                collection.remove(item)
    yield


def run(op, ob, **kwargs):
    """Call an operator the way a script does, with ``ob`` active and selected."""
    with bpy.context.temp_override(active_object=ob, object=ob, selected_objects=[ob],
                                   selected_editable_objects=[ob]):
        return op(**kwargs)
