"""The scenes bench/cycles_compare renders in both renderers (no file of anyone else's): each is a
floor of Lambert albedo 0.5 (KHR_materials_specular 0), a glTF camera, and a sun
(KHR_lights_punctual, 3 lux at 50 degrees elevation, extras.showroom.angularDiameterDeg 2) under a
uniform sky (the environment cycles_compare uploads):
  diffuse     three Lambert spheres of albedo 0.8, 0.5 and 0.2
  glossy      three red dielectric spheres of roughness 0.1, 0.3 and 0.6
  metal       three gold metal spheres of roughness 0.2, 0.4 and 0.7
  glass       a clear glass sphere (KHR_materials_transmission, _volume, IOR 1.5) and a white one
  textured    a box with a checker base-colour texture (nearest filtered, Lambert), as Khronos' BoxTextured
  subsurface  three spheres of random-walk subsurface scattering, 5 cm mean free path, two grey, one red"""
import base64, json, math, struct, zlib

SUN = {'type': 'directional', 'intensity': 3.0, 'color': [1, 1, 1], 'extras': {'showroom': {'angularDiameterDeg': 2.0}}}


class Gltf:
    def __init__(self):
        self.buf = bytearray()
        self.g = {'asset': {'version': '2.0', 'generator': 'showroom bench/cycles_compare'}, 'scene': 0, 'scenes': [{'nodes': []}],
                  'nodes': [], 'meshes': [], 'materials': [], 'accessors': [], 'bufferViews': [], 'buffers': [],
                  'extensionsUsed': ['KHR_lights_punctual', 'KHR_materials_specular'],
                  'extensions': {'KHR_lights_punctual': {'lights': [SUN]}}}

    def _view(self, data, target=None):
        while len(self.buf) % 4: self.buf.append(0)
        v = {'buffer': 0, 'byteOffset': len(self.buf), 'byteLength': len(data)}
        if target: v['target'] = target
        self.buf += data
        self.g['bufferViews'].append(v)
        return len(self.g['bufferViews']) - 1

    def _accessor(self, values, kind, comp=5126):
        n = {'SCALAR': 1, 'VEC2': 2, 'VEC3': 3}[kind]
        flat = [c for v in values for c in (v if n > 1 else [v])]
        data = struct.pack('<%d%s' % (len(flat), 'f' if comp == 5126 else 'I'), *flat)
        a = {'bufferView': self._view(data), 'componentType': comp, 'count': len(values), 'type': kind}
        if kind == 'VEC3':
            a['min'] = [min(v[i] for v in values) for i in range(3)]
            a['max'] = [max(v[i] for v in values) for i in range(3)]
        self.g['accessors'].append(a)
        return len(self.g['accessors']) - 1

    def material(self, name, color, metallic=0.0, roughness=1.0, ext=None, texture=None):
        m = {'name': name, 'pbrMetallicRoughness': {'baseColorFactor': color + [1], 'metallicFactor': metallic, 'roughnessFactor': roughness}}
        if texture is not None: m['pbrMetallicRoughness']['baseColorTexture'] = {'index': texture}
        if ext:
            m['extensions'] = ext
            for k in ext:
                if k not in self.g['extensionsUsed']: self.g['extensionsUsed'].append(k)
        self.g['materials'].append(m)
        return len(self.g['materials']) - 1

    def lambert(self, name, albedo):
        return self.material('lambert_' + name, [albedo] * 3, 0.0, 1.0, {'KHR_materials_specular': {'specularFactor': 0.0}})

    def mesh(self, pos, nrm, idx, material, uv=None):
        attrs = {'POSITION': self._accessor(pos, 'VEC3'), 'NORMAL': self._accessor(nrm, 'VEC3')}
        if uv: attrs['TEXCOORD_0'] = self._accessor(uv, 'VEC2')
        prim = {'attributes': attrs, 'indices': self._accessor(idx, 'SCALAR', 5125), 'material': material}
        self.g['meshes'].append({'primitives': [prim]})
        return len(self.g['meshes']) - 1

    def node(self, **kw):
        self.g['nodes'].append(kw)
        self.g['scenes'][0]['nodes'].append(len(self.g['nodes']) - 1)

    def texture_checker(self, n=8, size=64):
        rows = b''
        for y in range(size):
            rows += b'\0' + b''.join(bytes((200, 40, 30) if ((x * n // size) + (y * n // size)) % 2 else (230, 220, 200)) for x in range(size))
        def chunk(t, d): return struct.pack('>I', len(d)) + t + d + struct.pack('>I', zlib.crc32(t + d) & 0xffffffff)
        png = b'\x89PNG\r\n\x1a\n' + chunk(b'IHDR', struct.pack('>IIBBBBB', size, size, 8, 2, 0, 0, 0)) + chunk(b'IDAT', zlib.compress(rows)) + chunk(b'IEND', b'')
        self.g['images'] = [{'uri': 'data:image/png;base64,' + base64.b64encode(png).decode()}]
        # Nearest: Cycles filters 8-bit sRGB texels before decoding them, the GPU (and the path
        # tracer) after; linear filtering would measure that difference on every check's edge.
        self.g['samplers'] = [{'magFilter': 9728, 'minFilter': 9728, 'wrapS': 10497, 'wrapT': 10497}]
        self.g['textures'] = [{'source': 0, 'sampler': 0}]
        return 0

    def dump(self):
        self.g['buffers'] = [{'byteLength': len(self.buf), 'uri': 'data:application/octet-stream;base64,' + base64.b64encode(bytes(self.buf)).decode()}]
        return json.dumps(self.g)


def sphere(seg=64):
    pos, idx = [], []
    rings = seg // 2
    for r in range(rings + 1):
        for s in range(seg + 1):
            t, p = math.pi * r / rings, 2 * math.pi * s / seg
            pos.append((math.sin(t) * math.cos(p), math.cos(t), math.sin(t) * math.sin(p)))
    for r in range(rings):
        for s in range(seg):
            a = r * (seg + 1) + s; c = a + seg + 1
            idx += [a, a + 1, c, a + 1, c + 1, c]
    return pos, idx


def box(h):
    pos, nrm, uv, idx = [], [], [], []
    for axis in range(3):
        for side in (-1, 1):
            base = len(pos)
            u, w = (axis + 1) % 3, (axis + 2) % 3
            for cu, cw in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
                p = [0, 0, 0]; p[axis] = side * h; p[u] = cu * h; p[w] = cw * h
                n = [0, 0, 0]; n[axis] = side
                pos.append(tuple(p)); nrm.append(tuple(n)); uv.append(((cu + 1) / 2, (cw + 1) / 2))
            idx += [base, base + 1, base + 2, base, base + 2, base + 3] if side > 0 else [base, base + 2, base + 1, base, base + 3, base + 2]
    return pos, nrm, uv, idx


def look_at_rotation(eye, target):
    """The quaternion (x, y, z, w) turning the camera's -z towards target, y up."""
    f = [t - e for t, e in zip(target, eye)]; l = math.sqrt(sum(c * c for c in f)); f = [c / l for c in f]
    r = [-f[2], 0.0, f[0]]; l = math.sqrt(sum(c * c for c in r)); r = [c / l for c in r]  # f x up
    u = [r[1] * f[2] - r[2] * f[1], r[2] * f[0] - r[0] * f[2], r[0] * f[1] - r[1] * f[0]]
    m = [[r[0], u[0], -f[0]], [r[1], u[1], -f[1]], [r[2], u[2], -f[2]]]  # columns: right, up, back
    w = math.sqrt(max(0.0, 1 + m[0][0] + m[1][1] + m[2][2])) / 2
    return [(m[2][1] - m[1][2]) / (4 * w), (m[0][2] - m[2][0]) / (4 * w), (m[1][0] - m[0][1]) / (4 * w), w]


def scene(kind):
    g = Gltf()
    floor = g.lambert('floor', 0.5)
    fm = g.mesh([(-10, 0, -10), (10, 0, -10), (10, 0, 10), (-10, 0, 10)], [(0, 1, 0)] * 4, [0, 2, 1, 0, 3, 2], floor)
    g.node(mesh=fm, name='floor')
    pos, idx = sphere()
    if kind == 'diffuse':
        mats = [g.lambert('a%d' % i, a) for i, a in enumerate((0.8, 0.5, 0.2))]
    elif kind == 'glossy':
        mats = [g.material('glossy%d' % i, [0.6, 0.05, 0.04], 0.0, r) for i, r in enumerate((0.1, 0.3, 0.6))]
    elif kind == 'metal':
        mats = [g.material('metal%d' % i, [1.0, 0.78, 0.34], 1.0, r) for i, r in enumerate((0.2, 0.4, 0.7))]
    elif kind == 'subsurface':
        # Random-walk subsurface of a 5 cm mean free path (one Gaussian of 50 mm spread, mm per
        # unit 1000) over a Lambert base; Cycles' node gets the same colour and radius (the
        # material's name carries it: cycles_render.py).
        ext = lambda: {'KHR_materials_specular': {'specularFactor': 0.0},
                       'SHOWROOM_materials_subsurface': {'profile': 'custom', 'variances': [2500.0], 'weights': [1, 1, 1], 'mmPerUnit': 1000}}
        mats = [g.material('sss_0.05_%d' % i, [a] * 3 if i != 2 else [0.8, 0.3, 0.2], 0.0, 1.0, ext()) for i, a in enumerate((0.8, 0.5, 0))]
    elif kind == 'glass':
        glass = g.material('glass', [1, 1, 1], 0.0, 0.0, {'KHR_materials_transmission': {'transmissionFactor': 1.0},
                                                         'KHR_materials_volume': {'thicknessFactor': 1.0}, 'KHR_materials_ior': {'ior': 1.5}})
        mats = [glass, g.lambert('white', 0.8)]
    if kind == 'textured':
        tex = g.texture_checker()
        # Lambert: Cycles' Principled v1 diffuse is Burley's (the glossy scene shows that difference)
        m = g.material('lambert_checker', [1, 1, 1], 0.0, 1.0, {'KHR_materials_specular': {'specularFactor': 0.0}}, texture=tex)
        p, n, uv, i = box(0.6)
        g.node(mesh=g.mesh(p, n, i, m, uv), translation=[0, 0.6, 0], rotation=[0, math.sin(0.3), 0, math.cos(0.3)])
    else:
        xs = [-1.2, 0.0, 1.2][:len(mats)] if len(mats) == 3 else [-0.65, 0.65]
        for x, m in zip(xs, mats):
            g.node(mesh=g.mesh(pos, pos, idx, m), translation=[x, 0.5, 0], scale=[0.5, 0.5, 0.5])
    el = math.radians(50.0); az = math.radians(30.0)
    d = [-math.cos(el) * math.sin(az), -math.sin(el), -math.cos(el) * math.cos(az)]  # the direction light travels
    g.node(name='sun', extensions={'KHR_lights_punctual': {'light': 0}}, rotation=look_at_rotation([0, 0, 0], d))
    eye = [0.0, 1.6, 4.2]
    g.g['cameras'] = [{'type': 'perspective', 'perspective': {'yfov': 0.6, 'znear': 0.05, 'aspectRatio': 1.0}}]
    g.node(name='camera', camera=0, translation=eye, rotation=look_at_rotation(eye, [0, 0.45, 0]))
    return g.dump()


KINDS = ['diffuse', 'glossy', 'metal', 'glass', 'textured', 'subsurface']


def uniform_hdr(radiance=1.0, w=64, h=32):
    """A Radiance .hdr of one radiance (RGBE, no run-length encoding)."""
    m, e = math.frexp(radiance)
    texel = bytes((int(m * 256), int(m * 256), int(m * 256), e + 128))
    return b'#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y %d +X %d\n' % (h, w) + texel * (w * h)
