"""Builds a small lit room in Blender and exports it the three ways a user would.

Run from this folder with Debian's Blender 3.4 (glTF exporter 3.4.50, which needs
python3-numpy):

    blender --background --factory-startup --python make_fixtures.py

It writes
  room-unitless.gltf + room-unitless.bin  lights and camera, Lighting Mode "Unitless" (COMPAT)
  room-standard.glb                       lights and camera, Lighting Mode "Standard" (SPEC, the default)
  room-defaults.glb                       the exporter's defaults: no lights, no camera
  expected.json                           what was built, in Blender's own units

The Rust test `tests/blender.rs` loads each file and checks jnd's reading of it against
expected.json: positions, the camera, every light's intensity and lumens.
"""

import json
import math
import os

import bmesh
import bpy

HERE = os.path.dirname(os.path.abspath(__file__))

ROOM = (4.0, 5.0, 2.8)  # Blender x, y, z (z up), metres
POINT_W = 100.0
SPOT_W = 200.0
SPOT_SIZE = math.radians(60.0)  # full cone angle
SPOT_BLEND = 0.25
SUN_STRENGTH = 3.0  # W/m²
AREA_W = 50.0
EMISSION = 500.0  # emission strength of the luminaire's material
PANEL = 0.6  # m, side of the square luminaire
LENS_MM, SENSOR_MM = 24.0, 36.0


def material(name, colour, emission=0.0):
    m = bpy.data.materials.new(name)
    m.use_nodes = True
    bsdf = m.node_tree.nodes["Principled BSDF"]
    bsdf.inputs["Base Color"].default_value = (*colour, 1.0)
    bsdf.inputs["Roughness"].default_value = 1.0
    bsdf.inputs["Specular"].default_value = 0.0
    if emission > 0.0:
        bsdf.inputs["Emission"].default_value = (1.0, 1.0, 1.0, 1.0)
        bsdf.inputs["Emission Strength"].default_value = emission
    return m


def room():
    """A box whose faces point inwards, walls and floor in their own materials."""
    mesh = bpy.data.meshes.new("Room")
    bm = bmesh.new()
    bmesh.ops.create_cube(bm, size=1.0)
    bmesh.ops.scale(bm, vec=ROOM, verts=bm.verts)
    bmesh.ops.translate(bm, vec=(0.0, 0.0, ROOM[2] / 2), verts=bm.verts)
    bmesh.ops.reverse_faces(bm, faces=bm.faces)
    for f in bm.faces:
        f.material_index = 1 if f.normal.z > 0.5 else 0  # the floor faces up
    bm.to_mesh(mesh)
    bm.free()
    mesh.materials.append(material("Wall", (0.6, 0.6, 0.6)))
    mesh.materials.append(material("Floor", (0.3, 0.3, 0.3)))
    obj = bpy.data.objects.new("Room", mesh)
    bpy.context.collection.objects.link(obj)


def luminaire():
    """A square emissive panel 5 cm below the ceiling, facing down: an area light as glTF carries it."""
    mesh = bpy.data.meshes.new("Luminaire")
    bm = bmesh.new()
    bmesh.ops.create_grid(bm, x_segments=1, y_segments=1, size=PANEL / 2)
    bmesh.ops.reverse_faces(bm, faces=bm.faces)
    bm.to_mesh(mesh)
    bm.free()
    mesh.materials.append(material("Luminaire", (0.8, 0.8, 0.8), emission=EMISSION))
    obj = bpy.data.objects.new("Luminaire", mesh)
    obj.location = (-1.0, 1.5, ROOM[2] - 0.05)
    bpy.context.collection.objects.link(obj)
    return obj


def lamp(name, kind, energy, location, **settings):
    data = bpy.data.lights.new(name, kind)
    data.energy = energy
    for key, value in settings.items():
        setattr(data, key, value)
    obj = bpy.data.objects.new(name, data)
    obj.location = location
    bpy.context.collection.objects.link(obj)
    return obj


def build():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    room()
    panel = luminaire()
    lamp("Lamp", "POINT", POINT_W, (0.5, -0.5, ROOM[2] - 0.3), shadow_soft_size=0.0)
    # Lights shine down their local -Z: unrotated, the spot points at the floor.
    lamp("Spot", "SPOT", SPOT_W, (1.0, 1.0, ROOM[2] - 0.2), spot_size=SPOT_SIZE, spot_blend=SPOT_BLEND,
         shadow_soft_size=0.0)
    sun = lamp("Sun", "SUN", SUN_STRENGTH, (0.0, 0.0, 10.0))
    sun.rotation_euler = (math.radians(30.0), 0.0, 0.0)
    lamp("Panel", "AREA", AREA_W, (-1.0, -1.5, ROOM[2] - 0.05), size=0.5)
    cam_data = bpy.data.cameras.new("Camera")
    cam_data.lens = LENS_MM
    cam_data.sensor_width = SENSOR_MM
    cam_data.sensor_fit = "HORIZONTAL"
    cam = bpy.data.objects.new("Camera", cam_data)
    cam.location = (0.0, -2.2, 1.5)
    cam.rotation_euler = (math.radians(90.0), 0.0, 0.0)  # level, looking along +Y
    bpy.context.collection.objects.link(cam)
    scene = bpy.context.scene
    scene.camera = cam
    scene.render.resolution_x, scene.render.resolution_y = 640, 480
    return panel


def export(path, **options):
    bpy.ops.export_scene.gltf(filepath=os.path.join(HERE, path), **options)


def main():
    build()
    export("room-unitless.gltf", export_format="GLTF_SEPARATE", export_lights=True, export_cameras=True,
           convert_lighting_mode="COMPAT")
    export("room-standard.glb", export_format="GLB", export_lights=True, export_cameras=True,
           convert_lighting_mode="SPEC")
    export("room-defaults.glb", export_format="GLB")
    expected = {
        "blender": bpy.app.version_string,
        "room_size_m": ROOM,
        "point": {"name": "Lamp", "watts": POINT_W, "location": list(bpy.data.objects["Lamp"].location)},
        "spot": {"name": "Spot", "watts": SPOT_W, "location": list(bpy.data.objects["Spot"].location),
                 "spot_size_rad": SPOT_SIZE, "spot_blend": SPOT_BLEND},
        "sun": {"name": "Sun", "strength_w_per_m2": SUN_STRENGTH, "rotation_x_rad": math.radians(30.0)},
        "area": {"name": "Panel", "watts": AREA_W},
        "luminaire": {"name": "Luminaire", "emission_strength": EMISSION, "side_m": PANEL,
                      "location": list(bpy.data.objects["Luminaire"].location)},
        "camera": {"name": "Camera", "lens_mm": LENS_MM, "sensor_width_mm": SENSOR_MM,
                   "resolution": [640, 480], "location": list(bpy.data.objects["Camera"].location)},
    }
    with open(os.path.join(HERE, "expected.json"), "w") as f:
        json.dump(expected, f, indent=2)
        f.write("\n")


main()
