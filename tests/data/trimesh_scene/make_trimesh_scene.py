"""Builds `two_rooms.glb`, a small house written by another glTF implementation (trimesh), to
test that the vxn glTF loader reads files it did not write, and `two_rooms.labels.json`, the
sidecar that labels one node whose name says nothing.

The house, in glTF's axes and units (y up, metres; trimesh writes coordinates as given):
- a 6 x 4 m floor at y = 0 (x from 0 to 6, z from 0 to 4) split at x = 3 into two rooms, the
  nodes `kitchen` (x < 3) and `bedroom.001` (x > 3);
- walls 2.5 m high around them (node `walls`, facing inwards) and a partition at x = 3 with a
  doorway 1 m wide (z from 1.5 to 2.5) and 2.1 m high; the kitchen's west wall (x = 0) is a child
  node `wallpaper` of `walls` with texture coordinates and a material whose base colour is an
  8 x 8 checkerboard PNG;
- a ceiling at y = 2.5 facing down (node `ceiling`);
- a `bed` box 2 x 0.5 x 1.6 m whose vertices are about its own centre, placed by its node's
  transform: a quarter turn about +y, then a translation to (4.5, 0.25, 2);
- a `chair_1` box 0.5 x 0.9 x 0.5 m translated to (1, 0.45, 1), and a sofa box 2 x 0.8 x 0.9 m
  in a node named `Mesh_17` at (1.5, 0.4, 3.4), which the sidecar labels `sofa`.

Regenerate (from this directory):

    python3 -m venv /tmp/venv-trimesh
    /tmp/venv-trimesh/bin/pip install trimesh==5.2.5 pillow==13.0.0 numpy==2.4.6
    /tmp/venv-trimesh/bin/python make_trimesh_scene.py
"""

import json
from pathlib import Path

import numpy as np
import trimesh
from PIL import Image

HERE = Path(__file__).resolve().parent
WALL_HEIGHT = 2.5
DOOR = (1.5, 2.5)  # the doorway's extent along z in the partition at x = 3
DOOR_HEIGHT = 2.1


def material(name, rgb, texture=None):
    """A glTF metallic-roughness material with a base colour (0-255) and optional image."""
    return trimesh.visual.material.PBRMaterial(
        name=name,
        baseColorFactor=[*rgb, 255],
        baseColorTexture=texture,
        metallicFactor=0.0,
        roughnessFactor=1.0,
    )


def with_material(mesh, mat, uv=None):
    mesh.visual = trimesh.visual.TextureVisuals(uv=uv, material=mat)
    return mesh


def quads(corner_lists):
    """A mesh of quads, each given by four corners counter-clockwise seen from its front."""
    vertices, faces = [], []
    for corners in corner_lists:
        base = len(vertices)
        vertices.extend(corners)
        faces.extend([[base, base + 1, base + 2], [base, base + 2, base + 3]])
    return trimesh.Trimesh(np.array(vertices, float), np.array(faces), process=False)


def wall_x(x, z0, z1, y0, y1, facing):
    """A wall quad in the plane x = const, facing +x (facing = 1) or -x (facing = -1)."""
    if facing > 0:
        return [(x, y0, z1), (x, y0, z0), (x, y1, z0), (x, y1, z1)]
    return [(x, y0, z0), (x, y0, z1), (x, y1, z1), (x, y1, z0)]


def wall_z(z, x0, x1, y0, y1, facing):
    """A wall quad in the plane z = const, facing +z (facing = 1) or -z (facing = -1)."""
    if facing > 0:
        return [(x0, y0, z), (x1, y0, z), (x1, y1, z), (x0, y1, z)]
    return [(x1, y0, z), (x0, y0, z), (x0, y1, z), (x1, y1, z)]


def floor(x0, x1):
    """The floor of x0 <= x <= x1, facing up."""
    return quads([[(x0, 0, 0), (x0, 0, 4), (x1, 0, 4), (x1, 0, 0)]])


def checkerboard():
    """An 8 x 8 RGB checkerboard of 1-texel squares, dark red and cream."""
    texels = np.zeros((8, 8, 3), np.uint8)
    for row in range(8):
        for column in range(8):
            texels[row, column] = (150, 30, 30) if (row + column) % 2 else (240, 230, 200)
    return Image.fromarray(texels, "RGB")


def main():
    scene = trimesh.Scene()
    tiles = material("floor_tiles", (180, 170, 150))
    carpet = material("bedroom_carpet", (90, 110, 140))
    plaster = material("wall_plaster", (220, 220, 215))
    wood = material("wood", (120, 80, 40))
    fabric = material("fabric", (60, 90, 60))

    scene.add_geometry(with_material(floor(0, 3), tiles), node_name="kitchen", geom_name="kitchen_floor")
    scene.add_geometry(with_material(floor(3, 6), carpet), node_name="bedroom.001", geom_name="bedroom_floor")

    h = WALL_HEIGHT
    walls = quads([
        wall_x(6, 0, 4, 0, h, -1),  # east, facing the bedroom
        wall_z(0, 0, 6, 0, h, 1),  # north, facing +z into both rooms
        wall_z(4, 0, 6, 0, h, -1),  # south
        # The partition at x = 3, both faces, around the doorway and above it.
        wall_x(3, 0, DOOR[0], 0, h, -1), wall_x(3, 0, DOOR[0], 0, h, 1),
        wall_x(3, DOOR[1], 4, 0, h, -1), wall_x(3, DOOR[1], 4, 0, h, 1),
        wall_x(3, DOOR[0], DOOR[1], DOOR_HEIGHT, h, -1), wall_x(3, DOOR[0], DOOR[1], DOOR_HEIGHT, h, 1),
    ])
    scene.add_geometry(with_material(walls, plaster), node_name="walls", geom_name="walls")

    # The west wall, facing +x: u runs along z (two repeats), v down from the top (glTF's
    # texture coordinates start at the image's top-left corner).
    west = quads([wall_x(0, 0, 4, 0, h, 1)])
    uv = np.array([[2.0, 1.0], [0.0, 1.0], [0.0, 0.0], [2.0, 0.0]])
    paper = material("wallpaper", (255, 255, 255), texture=checkerboard())
    scene.add_geometry(with_material(west, paper, uv), node_name="wallpaper", geom_name="wallpaper", parent_node_name="walls")

    ceiling = quads([[(0, h, 0), (6, h, 0), (6, h, 4), (0, h, 4)]])
    scene.add_geometry(with_material(ceiling, plaster), node_name="ceiling", geom_name="ceiling")

    bed = with_material(trimesh.creation.box(extents=[2.0, 0.5, 1.6]), fabric)
    bed_transform = trimesh.transformations.translation_matrix([4.5, 0.25, 2.0]) @ trimesh.transformations.rotation_matrix(np.pi / 2, [0, 1, 0])
    scene.add_geometry(bed, node_name="bed", geom_name="bed_box", transform=bed_transform)

    chair = with_material(trimesh.creation.box(extents=[0.5, 0.9, 0.5]), wood)
    scene.add_geometry(chair, node_name="chair_1", geom_name="chair_box", transform=trimesh.transformations.translation_matrix([1.0, 0.45, 1.0]))

    sofa = with_material(trimesh.creation.box(extents=[2.0, 0.8, 0.9]), fabric)
    scene.add_geometry(sofa, node_name="Mesh_17", geom_name="Mesh_17", transform=trimesh.transformations.translation_matrix([1.5, 0.4, 3.4]))

    (HERE / "two_rooms.glb").write_bytes(scene.export(file_type="glb"))
    labels = {"objects": {"Mesh_17": "sofa"}, "rooms": {}}
    (HERE / "two_rooms.labels.json").write_text(json.dumps(labels, indent=2) + "\n")


if __name__ == "__main__":
    main()
