#!/usr/bin/env python3
"""Writes the subsurface scattering scenes (docs/sss.md): make-sss-scene.py DIR
  DIR/sss.gltf: a wax ball (SHOWROOM_materials_subsurface "wax", 20 mm a unit: a ball 40 mm
    across) that fills most of a 1024x768 frame from eye 0,0,2.6, lit from the upper right by a
    directional light of 3 lux, with a smaller skin ball (2 mm a unit) and a marble one beside it.
  DIR/sss-plain.gltf: the same without the extension (nothing scatters).
No file of anyone else's: the geometry is generated here."""
import json, os, sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from scene_geometry import sphere, sphere_buffers

def write(path, scatter):
    def mat(color, profile, mm):
        m = {'pbrMetallicRoughness': {'baseColorFactor': color, 'metallicFactor': 0, 'roughnessFactor': 0.5}}
        if scatter:
            m['extensions'] = {'SHOWROOM_materials_subsurface': {'profile': profile, 'mmPerUnit': mm}}
        return m
    materials = [mat([0.9, 0.85, 0.7, 1], 'wax', 20), mat([0.85, 0.6, 0.5, 1], 'skin', 2), mat([0.9, 0.9, 0.88, 1], 'marble', 20)]
    views, accessors, buffers = sphere_buffers(*sphere(96))
    meshes = [{'primitives': [{'attributes': {'POSITION': 0, 'NORMAL': 1}, 'indices': 2, 'material': m}]} for m in range(3)]
    # A light travelling down-left (-x, -y) and into the scene (-z): it lights the upper right.
    nodes = [{'mesh': 0, 'translation': [-0.15, 0, 0]},
             {'mesh': 1, 'translation': [1.15, -0.55, 0.3], 'scale': [0.3, 0.3, 0.3]},
             {'mesh': 2, 'translation': [1.15, 0.45, 0.3], 'scale': [0.3, 0.3, 0.3]},
             {'rotation': [-0.2988, 0.2988, 0.0, 0.9063], 'extensions': {'KHR_lights_punctual': {'light': 0}}}]
    used = ['KHR_lights_punctual'] + (['SHOWROOM_materials_subsurface'] if scatter else [])
    g = {'asset': {'version': '2.0', 'generator': 'showroom scripts/make-sss-scene.py'},
         'extensionsUsed': used, 'scene': 0, 'scenes': [{'nodes': list(range(len(nodes)))}], 'nodes': nodes,
         'meshes': meshes, 'materials': materials, 'accessors': accessors, 'bufferViews': views,
         'extensions': {'KHR_lights_punctual': {'lights': [{'type': 'directional', 'intensity': 3}]}},
         'buffers': buffers}
    json.dump(g, open(path, 'w'))

os.makedirs(sys.argv[1], exist_ok=True)
write(os.path.join(sys.argv[1], 'sss.gltf'), True)
write(os.path.join(sys.argv[1], 'sss-plain.gltf'), False)
