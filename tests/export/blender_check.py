# Run by tests/export/export_blender_test.cc inside Blender (blender -b --factory-startup
# --python blender_check.py -- GLB PC2 FPS OUT_JSON FRAME...): imports the .glb, reports the
# mesh's vertex count, its shape keys and the animation's frame range, the shape-key-animated
# positions at each FRAME, then adds a Mesh Cache modifier reading the PC2 and reports the
# evaluated positions at each FRAME. The C++ test compares them with facecap's own.
import json
import sys

import bpy
import numpy

# Debian's numpy 1.24 has no numpy.bool, which Blender 3.4's glTF importer still uses.
if not hasattr(numpy, "bool"):
    numpy.bool = bool

args = sys.argv[sys.argv.index("--") + 1:]
glb, pc2, fps, out = args[0], args[1], float(args[2]), args[3]
frames = [int(f) for f in args[4:]]

scene = bpy.context.scene
scene.render.fps = round(fps)
scene.render.fps_base = round(fps) / fps
for o in list(bpy.data.objects):
    bpy.data.objects.remove(o, do_unlink=True)

bpy.ops.import_scene.gltf(filepath=glb, import_shading="SMOOTH")
meshes = [o for o in scene.objects if o.type == "MESH"]
result = {"mesh_objects": len(meshes)}
obj = meshes[0]
result["vertices"] = len(obj.data.vertices)
result["polygons"] = len(obj.data.polygons)
keys = obj.data.shape_keys
result["shape_keys"] = len(keys.key_blocks) if keys else 0
action = keys.animation_data.action if keys and keys.animation_data else None
result["frame_range"] = list(action.frame_range) if action else None


def evaluated_positions():
    depsgraph = bpy.context.evaluated_depsgraph_get()
    evaluated = obj.evaluated_get(depsgraph)
    mesh = evaluated.to_mesh()
    positions = [list(v.co) for v in mesh.vertices]
    evaluated.to_mesh_clear()
    return positions


result["animated"] = {}
for f in frames:
    scene.frame_set(f)
    result["animated"][str(f)] = evaluated_positions()

modifier = obj.modifiers.new("facecap", "MESH_CACHE")
modifier.cache_format = "PC2"
modifier.filepath = pc2
result["cached"] = {}
for f in frames:
    scene.frame_set(f)
    result["cached"][str(f)] = evaluated_positions()

with open(out, "w") as file:
    json.dump(result, file)
