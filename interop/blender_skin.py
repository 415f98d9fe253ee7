"""Imports a glTF file with Blender's own importer (PyPI `bpy`, headless) and prints the
deformed mesh at the given times, in glTF axes, as JSON:
{"times": [...], "fps": F, "positions": [[x, y, z, ...], ...]}.

    python blender_skin.py FILE.glb 0,0.5,1.25

Blender keeps the glTF vertex order with merge_vertices=False; its axes are glTF's
(x, -z, y); it evaluates time t as frame t * fps with a sub-frame.
"""
import json
import math
import sys

import bpy

path, time_list = sys.argv[1], sys.argv[2]
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.import_scene.gltf(filepath=path, merge_vertices=False)
scene = bpy.context.scene
fps = scene.render.fps / scene.render.fps_base
meshes = [o for o in scene.objects if o.type == "MESH" and any(m.type == "ARMATURE" for m in o.modifiers)]
if len(meshes) != 1:
    raise SystemExit(f"expected one mesh, found {len(meshes)}")
obj = meshes[0]
times = [float(t) for t in time_list.split(",")]
out = []
for t in times:
    frame = t * fps
    whole = math.floor(frame)
    scene.frame_set(whole, subframe=frame - whole)
    depsgraph = bpy.context.evaluated_depsgraph_get()
    evaluated = obj.evaluated_get(depsgraph)
    mesh = evaluated.to_mesh()
    world = evaluated.matrix_world
    flat = []
    for v in mesh.vertices:
        p = world @ v.co
        flat.extend((p.x, p.z, -p.y))
    evaluated.to_mesh_clear()
    out.append(flat)
print("BLENDER_JSON " + json.dumps({"times": times, "fps": fps, "positions": out}))
