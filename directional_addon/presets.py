"""Quad Remesh presets through Blender's preset system: the preset button in the Quad
Remesh panel's header, with Organic, Hard Surface and Scan to start from and the user's
own added or removed there. A preset holds how the quads follow the surface, not how many
there are (that belongs to each object)."""

import math
import os

import bpy
from bl_operators.presets import AddPresetBase
from bl_ui.utils import PresetPanel

SUBDIR = os.path.join("directional_fields", "quad_remesh")

# the settings a preset holds (scene.directional.<name>)
PRESET_SETTINGS = ("symmetry", "remesh_use_sharp", "remesh_sharp_angle", "remesh_align_boundary",
                   "remesh_use_seams", "remesh_use_material_boundaries", "remesh_adaptive",
                   "remesh_curvature_weight", "remesh_tolerance", "remesh_fit_surface", "remesh_relax_field",
                   "remesh_repair_mesh", "remesh_injective")

# what each built-in preset changes from the defaults
BUILT_IN = {
    "Organic": dict(remesh_use_sharp=False, remesh_relax_field=True, remesh_adaptive=0.2),
    "Hard Surface": dict(remesh_use_sharp=True, remesh_sharp_angle=math.radians(30), remesh_relax_field=False,
                         remesh_adaptive=0.0, remesh_tolerance=0.5),
    "Scan": dict(remesh_repair_mesh=True, remesh_use_sharp=False, remesh_relax_field=True, remesh_adaptive=0.3),
}


def preset_folder(create=False):
    """The user's folder of Quad Remesh presets (None if it does not exist and not ``create``)."""
    return bpy.utils.user_resource('SCRIPTS', path=os.path.join("presets", SUBDIR), create=create) or None


def _preset_text(values):
    lines = ["import bpy", "settings = bpy.context.scene.directional"]
    lines += [f"settings.{name} = {value!r}" for name, value in values.items()]
    return "\n".join(lines) + "\n"


def install_built_in_presets():
    """Write the built-in presets into the user's preset folder, leaving any file already
    there (the user may have changed it)."""
    folder = preset_folder(create=True)
    if not folder:
        return
    defaults = bpy.types.Scene.bl_rna.properties["directional"].fixed_type.properties
    for name, changes in BUILT_IN.items():
        path = os.path.join(folder, bpy.path.clean_name(name).lower() + ".py")
        if os.path.exists(path):
            continue
        values = {key: defaults[key].default for key in PRESET_SETTINGS}
        values.update(changes)
        with open(path, "w", encoding="utf-8") as file:
            file.write(_preset_text(values))


class DIRECTIONAL_PT_remesh_presets(PresetPanel, bpy.types.Panel):
    bl_label = "Quad Remesh Presets"
    preset_subdir = SUBDIR
    preset_operator = "script.execute_preset"
    preset_add_operator = "directional.remesh_preset_add"


class DIRECTIONAL_OT_remesh_preset_add(AddPresetBase, bpy.types.Operator):
    """Save the Quad Remesh settings as a preset, or remove the chosen one"""
    bl_idname = "directional.remesh_preset_add"
    bl_label = "Add Quad Remesh Preset"
    preset_menu = "DIRECTIONAL_PT_remesh_presets"
    preset_subdir = SUBDIR
    preset_defines = ["settings = bpy.context.scene.directional"]
    preset_values = [f"settings.{name}" for name in PRESET_SETTINGS]


classes = (DIRECTIONAL_PT_remesh_presets, DIRECTIONAL_OT_remesh_preset_add)
_register_classes, _unregister_classes = bpy.utils.register_classes_factory(classes)


def register():
    _register_classes()
    install_built_in_presets()


def unregister():
    _unregister_classes()
