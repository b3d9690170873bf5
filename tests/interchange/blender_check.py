# Headless Blender check of exclone's outputs:
#   blender -b --factory-startup --python blender_check.py -- GLB PC2 FRAME OUT.json
# Imports the .glb (Blender's glTF importer), then puts a Mesh Cache
# modifier (PC2) on the imported mesh and evaluates it at FRAME. Writes
# vertex count, shape key names, the glb's rest positions converted back to
# glTF axes (Blender is Z-up: glTF (x, y, z) = Blender (x, z, -y)) and the
# cached positions at FRAME (raw, Mesh Cache applies no axis change here).
import json
import sys

import bpy
import numpy

# Debian bookworm's Blender 3.4 glTF importer still uses numpy.bool, which
# numpy 1.24 removed; restore the alias (it always meant the builtin bool).
if not hasattr(numpy, "bool") or numpy.bool is not bool:
    try:
        numpy.bool
    except AttributeError:
        numpy.bool = bool

glb, pc2, frame, out = sys.argv[sys.argv.index("--") + 1:]
frame = int(frame)
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.import_scene.gltf(filepath=glb)
obj = next(o for o in bpy.context.scene.objects if o.type == "MESH")
mesh = obj.data
keys = [k.name for k in mesh.shape_keys.key_blocks] if mesh.shape_keys else []
rest = [[v.co.x, v.co.z, -v.co.y] for v in mesh.vertices]
# Mesh Cache replaces the object-space coordinates; drop the import's
# node rotation so they are compared as stored in the file.
obj.rotation_mode = "XYZ"
obj.shape_key_clear()
mod = obj.modifiers.new("cache", "MESH_CACHE")
mod.cache_format = "PC2"
mod.filepath = pc2
mod.frame_start = 0
bpy.context.scene.frame_set(frame)
dg = bpy.context.evaluated_depsgraph_get()
ev = obj.evaluated_get(dg).to_mesh()
cached = [[v.co.x, v.co.y, v.co.z] for v in ev.vertices]
json.dump({"version": bpy.app.version_string, "num_vertices": len(rest),
           "shape_keys": keys, "rest": rest, "cached": cached}, open(out, "w"))
