import bpy
import numpy as np

from conftest import run


def test_design_and_show(core):
    bpy.ops.mesh.primitive_monkey_add()
    ob = bpy.context.active_object
    assert run(bpy.ops.directional.design_field, ob, N=4) == {'FINISHED'}
    assert run(bpy.ops.directional.show_singularities, ob) == {'FINISHED'}
    assert run(bpy.ops.directional.show_glyphs, ob) == {'FINISHED'}
    assert run(bpy.ops.directional.trace_streamlines, ob) == {'FINISHED'}
    assert run(bpy.ops.directional.show_scalar, ob, quantity='CURL') == {'FINISHED'}
    print(sorted(o.name for o in bpy.data.objects), [o.type for o in bpy.data.objects])
