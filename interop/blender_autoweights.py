"""Re-weights a converted file the way a Blender user would, for comparing weights alone:
imports FILE.glb (its skeleton already fitted to the body, its motion already on it), clears
the body's weights, parents it to the armature "With Automatic Weights" (Ctrl+P, Blender's
bone heat), and exports OUT.glb with the same animation.

    python blender_autoweights.py FILE.glb OUT.glb

Prints one line `BLENDER_AUTO {json}`: the operator's result, the vertices, the deform bones,
the bones left without any weight and the vertices left without any weight. What bone heat
could not solve, Blender prints itself ("Bone Heat Weighting: failed ...").
"""
import json
import sys

import bpy

source, target = sys.argv[1], sys.argv[2]
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.import_scene.gltf(filepath=source)
scene = bpy.context.scene
meshes = [o for o in scene.objects if o.type == "MESH" and any(m.type == "ARMATURE" for m in o.modifiers)]
armatures = [o for o in scene.objects if o.type == "ARMATURE"]
if len(meshes) != 1 or len(armatures) != 1:
    raise SystemExit(f"expected one skinned mesh and one armature, found {len(meshes)} and {len(armatures)}")
body, armature = meshes[0], armatures[0]

# Unparent and unweight the body, keeping its place.
world = body.matrix_world.copy()
body.parent = None
body.matrix_world = world
for modifier in list(body.modifiers):
    if modifier.type == "ARMATURE":
        body.modifiers.remove(modifier)
body.vertex_groups.clear()

# Ctrl+P "With Automatic Weights", in the rest pose as a user does it.
armature.data.pose_position = "REST"
bpy.ops.object.select_all(action="DESELECT")
body.select_set(True)
armature.select_set(True)
bpy.context.view_layer.objects.active = armature
# Blender writes what bone heat could not solve to the process's output, not to Python's.
result = bpy.ops.object.parent_set(type="ARMATURE_AUTO")
armature.data.pose_position = "POSE"

deform = [b.name for b in armature.data.bones if b.use_deform]
weighted_bones = set()
unweighted_vertices = 0
names = {g.index: g.name for g in body.vertex_groups}
for v in body.data.vertices:
    groups = [g for g in v.groups if g.weight > 0.0]
    if not groups:
        unweighted_vertices += 1
    weighted_bones.update(names[g.group] for g in groups)

bpy.ops.export_scene.gltf(filepath=target, export_format="GLB", export_animations=True, export_skins=True)
print(
    "BLENDER_AUTO "
    + json.dumps(
        {
            "operator": sorted(result),
            "vertices": len(body.data.vertices),
            "deform_bones": len(deform),
            "bones_without_weights": sorted(set(deform) - weighted_bones),
            "vertices_without_weights": unweighted_vertices,
        }
    )
)
