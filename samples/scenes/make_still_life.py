#!/usr/bin/env python3
"""Generate samples/scenes/still_life.gltf, a small glTF 2.0 still life for inkpass.

Standard library only (json, struct, base64, math, zlib). Writes, next to this script:

  still_life.gltf        the scene, one buffer embedded as a base64 data URI
  still_life_paper.png   64x64 tileable paper texture used by the ground

Output is deterministic: running the script twice gives identical bytes.
At the end the result is validated with check_gltf.py (same folder) and the
camera placement is checked by intersecting the camera centre ray with y=0.

Usage: python3 samples/scenes/make_still_life.py
"""

import base64
import json
import math
import os
import struct
import sys
import zlib

HERE = os.path.dirname(os.path.abspath(__file__))
GLTF_NAME = "still_life.gltf"
PNG_NAME = "still_life_paper.png"

# glTF constants
FLOAT = 5126
UNSIGNED_SHORT = 5123
UNSIGNED_INT = 5125
ARRAY_BUFFER = 34962
ELEMENT_ARRAY_BUFFER = 34963
LINEAR = 9729
LINEAR_MIPMAP_LINEAR = 9987
REPEAT = 10497


# ---------------------------------------------------------------------------
# small vector / quaternion helpers (quaternions are [x, y, z, w] as in glTF)
# ---------------------------------------------------------------------------

def v_sub(a, b):
    return [a[0] - b[0], a[1] - b[1], a[2] - b[2]]


def v_add(a, b):
    return [a[0] + b[0], a[1] + b[1], a[2] + b[2]]


def v_scale(a, s):
    return [a[0] * s, a[1] * s, a[2] * s]


def v_dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def v_cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def v_norm(a):
    n = math.sqrt(v_dot(a, a))
    return [a[0] / n, a[1] / n, a[2] / n]


def q_axis_angle(axis, angle):
    ax = v_norm(axis)
    s = math.sin(angle / 2.0)
    return [ax[0] * s, ax[1] * s, ax[2] * s, math.cos(angle / 2.0)]


def q_mul(a, b):
    """Hamilton product a*b (apply b first, then a)."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return [
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    ]


def q_rotate(q, v):
    """Rotate vector v by unit quaternion q."""
    x, y, z, w = q
    u = [x, y, z]
    t = v_scale(v_cross(u, v), 2.0)
    return v_add(v_add(v, v_scale(t, w)), v_cross(u, t))


def q_from_matrix(m):
    """Unit quaternion from a 3x3 rotation matrix given as rows m[r][c]."""
    tr = m[0][0] + m[1][1] + m[2][2]
    if tr > 0.0:
        s = math.sqrt(tr + 1.0) * 2.0
        w = 0.25 * s
        x = (m[2][1] - m[1][2]) / s
        y = (m[0][2] - m[2][0]) / s
        z = (m[1][0] - m[0][1]) / s
    elif m[0][0] > m[1][1] and m[0][0] > m[2][2]:
        s = math.sqrt(1.0 + m[0][0] - m[1][1] - m[2][2]) * 2.0
        w = (m[2][1] - m[1][2]) / s
        x = 0.25 * s
        y = (m[0][1] + m[1][0]) / s
        z = (m[0][2] + m[2][0]) / s
    elif m[1][1] > m[2][2]:
        s = math.sqrt(1.0 + m[1][1] - m[0][0] - m[2][2]) * 2.0
        w = (m[0][2] - m[2][0]) / s
        x = (m[0][1] + m[1][0]) / s
        y = 0.25 * s
        z = (m[1][2] + m[2][1]) / s
    else:
        s = math.sqrt(1.0 + m[2][2] - m[0][0] - m[1][1]) * 2.0
        w = (m[1][0] - m[0][1]) / s
        x = (m[0][2] + m[2][0]) / s
        y = (m[1][2] + m[2][1]) / s
        z = 0.25 * s
    n = math.sqrt(x * x + y * y + z * z + w * w)
    q = [x / n, y / n, z / n, w / n]
    if q[3] < 0.0:  # canonical sign, for stable output
        q = [-c for c in q]
    return q


def look_at_quaternion(eye, target, up=(0.0, 1.0, 0.0)):
    """Rotation taking the node's local -Z onto (target - eye), local +Y as close to up."""
    f = v_norm(v_sub(target, eye))          # forward: world direction of local -Z
    z = v_scale(f, -1.0)                    # local +Z in world space
    x = v_norm(v_cross(list(up), z))        # local +X (right)
    y = v_cross(z, x)                       # local +Y (up)
    # columns of the rotation matrix are the local axes in world space
    m = [[x[0], y[0], z[0]],
         [x[1], y[1], z[1]],
         [x[2], y[2], z[2]]]
    return q_from_matrix(m)


def srgb_to_linear(c):
    c = c / 255.0
    return c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4


def hex_colour(h):
    """'#rrggbb' (sRGB) -> linear [r, g, b, 1] for baseColorFactor."""
    h = h.lstrip("#")
    rgb = [srgb_to_linear(int(h[i:i + 2], 16)) for i in (0, 2, 4)]
    return [round(c, 4) for c in rgb] + [1.0]


def f32(x):
    """Round a Python float to the nearest float32 value (as a Python float)."""
    return struct.unpack("<f", struct.pack("<f", x))[0]


def r6(x):
    """Tidy float for the JSON (node transforms, light/camera parameters)."""
    v = round(x, 6)
    return 0.0 if v == 0.0 else v


# ---------------------------------------------------------------------------
# mesh generators. Each returns (positions, normals, uvs, indices);
# triangles are counter-clockwise seen from outside (glTF front faces).
# UV origin is the top-left of the image (glTF convention: v grows downwards).
# ---------------------------------------------------------------------------

def make_plane(size, tiles, divisions):
    """Square in the XZ plane at y=0, normal +Y, UVs 0..tiles (texture repeats)."""
    pos, nrm, uv, idx = [], [], [], []
    n = divisions
    h = size / 2.0
    for i in range(n + 1):          # along z (far to near)
        for j in range(n + 1):      # along x
            x = -h + size * j / n
            z = -h + size * i / n
            pos.append([x, 0.0, z])
            nrm.append([0.0, 1.0, 0.0])
            uv.append([tiles * j / n, tiles * i / n])
    for i in range(n):
        for j in range(n):
            a = i * (n + 1) + j
            b = a + 1
            c = a + (n + 1)
            d = c + 1
            # seen from +Y: a(x-,z-) c(x-,z+) b(x+,z-): CCW with y up
            idx += [a, c, b, b, c, d]
    return pos, nrm, uv, idx


def make_cube(size):
    """Flat-shaded cube: 4 vertices per face, per-face normals, per-face UVs 0..1."""
    h = size / 2.0
    # (normal, u axis, v axis): u x v = normal so quads are CCW from outside
    faces = [
        ([1, 0, 0], [0, 0, -1], [0, 1, 0]),
        ([-1, 0, 0], [0, 0, 1], [0, 1, 0]),
        ([0, 1, 0], [1, 0, 0], [0, 0, -1]),
        ([0, -1, 0], [1, 0, 0], [0, 0, 1]),
        ([0, 0, 1], [1, 0, 0], [0, 1, 0]),
        ([0, 0, -1], [-1, 0, 0], [0, 1, 0]),
    ]
    pos, nrm, uv, idx = [], [], [], []
    for n, u, v in faces:
        base = len(pos)
        for s, t in ((0, 0), (1, 0), (1, 1), (0, 1)):
            p = [h * n[k] + h * (2 * s - 1) * u[k] + h * (2 * t - 1) * v[k] for k in range(3)]
            pos.append(p)
            nrm.append([float(c) for c in n])
            uv.append([float(s), float(1 - t)])
        idx += [base, base + 1, base + 2, base, base + 2, base + 3]
    return pos, nrm, uv, idx


def make_uv_sphere(radius, segments, rings):
    """Lat-long sphere: u = longitude 0..1, v = 0 at the north pole .. 1 at the south.
    Each pole has one vertex per segment (u at the segment's middle) so every vertex is
    used and the pole triangles get sensible UVs; the seam column is duplicated."""
    pos, nrm, uv, idx = [], [], [], []
    w = segments + 1

    def ring(i):  # first vertex index of latitude row i (1 .. rings-1)
        return segments + (i - 1) * w

    for j in range(segments):                   # north pole fan vertices
        pos.append([0.0, radius, 0.0])
        nrm.append([0.0, 1.0, 0.0])
        uv.append([(j + 0.5) / segments, 0.0])
    for i in range(1, rings):
        theta = math.pi * i / rings             # polar angle from +Y
        st, ct = math.sin(theta), math.cos(theta)
        for j in range(segments + 1):
            phi = 2.0 * math.pi * j / segments
            n = [st * math.cos(phi), ct, -st * math.sin(phi)]
            pos.append(v_scale(n, radius))
            nrm.append(n)
            uv.append([j / segments, i / rings])
    south = len(pos)
    for j in range(segments):                   # south pole fan vertices
        pos.append([0.0, -radius, 0.0])
        nrm.append([0.0, -1.0, 0.0])
        uv.append([(j + 0.5) / segments, 1.0])
    for j in range(segments):
        idx += [j, ring(1) + j, ring(1) + j + 1]
    for i in range(1, rings - 1):
        for j in range(segments):
            a = ring(i) + j
            b = a + 1
            c = ring(i + 1) + j
            d = c + 1
            idx += [a, c, b, b, c, d]
    for j in range(segments):
        a = ring(rings - 1) + j
        idx += [a, south + j, a + 1]
    return pos, nrm, uv, idx


def make_torus(major, minor, ring_segments, tube_segments):
    """Torus around the local Y axis: u around the ring, v around the tube."""
    pos, nrm, uv, idx = [], [], [], []
    for i in range(ring_segments + 1):
        phi = 2.0 * math.pi * i / ring_segments
        cp, sp = math.cos(phi), math.sin(phi)
        for j in range(tube_segments + 1):
            th = 2.0 * math.pi * j / tube_segments
            ct, s_t = math.cos(th), math.sin(th)
            n = [ct * cp, s_t, -ct * sp]
            pos.append([(major + minor * ct) * cp, minor * s_t, -(major + minor * ct) * sp])
            nrm.append(n)
            uv.append([i / ring_segments, j / tube_segments])
    w = tube_segments + 1
    for i in range(ring_segments):
        for j in range(tube_segments):
            a = i * w + j
            b = a + 1
            c = a + w
            d = c + 1
            idx += [a, c, b, b, c, d]
    return pos, nrm, uv, idx


def make_cylinder(radius, height, segments):
    """Cylinder along Y centred on the origin: smooth side, flat caps (separate vertices,
    so the rims are hard creases). Side UVs: u around, v top (0) to bottom (1); caps planar."""
    pos, nrm, uv, idx = [], [], [], []
    h = height / 2.0
    # side
    for j in range(segments + 1):
        phi = 2.0 * math.pi * j / segments
        n = [math.cos(phi), 0.0, -math.sin(phi)]
        for y, v in ((h, 0.0), (-h, 1.0)):
            pos.append([radius * n[0], y, radius * n[2]])
            nrm.append(n)
            uv.append([j / segments, v])
    for j in range(segments):
        top0, bot0, top1, bot1 = 2 * j, 2 * j + 1, 2 * j + 2, 2 * j + 3
        idx += [top0, bot0, top1, top1, bot0, bot1]
    # caps
    for y, ny in ((h, 1.0), (-h, -1.0)):
        centre = len(pos)
        pos.append([0.0, y, 0.0])
        nrm.append([0.0, ny, 0.0])
        uv.append([0.5, 0.5])
        for j in range(segments):
            phi = 2.0 * math.pi * j / segments
            c, s = math.cos(phi), -math.sin(phi)
            pos.append([radius * c, y, radius * s])
            nrm.append([0.0, ny, 0.0])
            uv.append([0.5 + 0.5 * c, 0.5 + 0.5 * s])
        for j in range(segments):
            a = centre + 1 + j
            b = centre + 1 + (j + 1) % segments
            if ny > 0:
                idx += [centre, a, b]
            else:
                idx += [centre, b, a]
    return pos, nrm, uv, idx


# ---------------------------------------------------------------------------
# procedural paper texture (tileable) and a minimal PNG writer
# ---------------------------------------------------------------------------

def hash01(x, y, seed):
    """Deterministic integer hash -> [0, 1)."""
    h = (x * 374761393 + y * 668265263 + seed * 2147483647) & 0xFFFFFFFF
    h = ((h ^ (h >> 13)) * 1274126177) & 0xFFFFFFFF
    h ^= h >> 16
    return (h & 0xFFFFFF) / float(0x1000000)


def value_noise(x, y, period, seed, period_y=None):
    """Smooth value noise with lattice period `period` (tileable)."""
    period_y = period if period_y is None else period_y
    x0, y0 = int(math.floor(x)), int(math.floor(y))
    fx, fy = x - x0, y - y0
    sx, sy = fx * fx * (3 - 2 * fx), fy * fy * (3 - 2 * fy)

    def corner(i, j):
        return hash01((x0 + i) % period, (y0 + j) % period_y, seed)

    top = corner(0, 0) * (1 - sx) + corner(1, 0) * sx
    bot = corner(0, 1) * (1 - sx) + corner(1, 1) * sx
    return top * (1 - sy) + bot * sy


def paper_texture(size=64):
    """Near-white warm paper: fibre noise at three scales + a faint 8x8 checker.
    Multiplied by the ground's cream baseColorFactor. Returns rows of RGB bytes."""
    rows = []
    for y in range(size):
        row = bytearray()
        for x in range(size):
            u, v = x / size, y / size
            n = (0.50 * value_noise(u * 4, v * 4, 4, 11)
                 + 0.30 * value_noise(u * 16, v * 16, 16, 23)
                 + 0.20 * hash01(x, y, 37))
            checker = 1.0 if ((x // 8) + (y // 8)) % 2 == 0 else -1.0
            # fibres: streaks stretched along v
            fibre = value_noise(u * 32, v * 8, 32, 51, 8)
            L = 0.93 + 0.05 * (n - 0.5) + 0.015 * checker + 0.02 * (fibre - 0.5)
            r = min(255, max(0, int(round(255 * (L + 0.02)))))
            g = min(255, max(0, int(round(255 * (L + 0.005)))))
            b = min(255, max(0, int(round(255 * (L - 0.02)))))
            row += bytes((r, g, b))
        rows.append(bytes(row))
    return rows


def png_bytes(rows, width, height):
    def chunk(kind, data):
        body = kind + data
        return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body) & 0xFFFFFFFF)

    raw = b"".join(b"\x00" + r for r in rows)  # filter type 0 per scanline
    ihdr = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)  # 8-bit RGB
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr)
            + chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b""))


# ---------------------------------------------------------------------------
# glTF builder
# ---------------------------------------------------------------------------

class Builder:
    def __init__(self):
        self.bin = bytearray()
        self.buffer_views = []
        self.accessors = []

    def _view(self, data, target=None):
        data = data + b"\0" * (-len(data) % 4)   # byteOffset and byteLength multiples of 4
        view = {"buffer": 0, "byteOffset": len(self.bin), "byteLength": len(data)}
        if target is not None:
            view["target"] = target
        self.bin += data
        self.buffer_views.append(view)
        return len(self.buffer_views) - 1

    def floats(self, rows, kind, target=None, minmax=False):
        flat = [c for r in rows for c in r]
        data = struct.pack("<%df" % len(flat), *flat)
        acc = {"bufferView": self._view(data, target), "componentType": FLOAT,
               "count": len(rows), "type": kind}
        if minmax:
            n = len(rows[0])
            acc["min"] = [min(f32(r[k]) for r in rows) for k in range(n)]
            acc["max"] = [max(f32(r[k]) for r in rows) for k in range(n)]
        self.accessors.append(acc)
        return len(self.accessors) - 1

    def indices(self, idx, vertex_count):
        if vertex_count <= 65535:
            data, ctype = struct.pack("<%dH" % len(idx), *idx), UNSIGNED_SHORT
        else:
            data, ctype = struct.pack("<%dI" % len(idx), *idx), UNSIGNED_INT
        acc = {"bufferView": self._view(data, ELEMENT_ARRAY_BUFFER), "componentType": ctype,
               "count": len(idx), "type": "SCALAR", "min": [min(idx)], "max": [max(idx)]}
        self.accessors.append(acc)
        return len(self.accessors) - 1

    def mesh_primitive(self, pos, nrm, uv, idx, material):
        # normalise normals in float64 so they stay unit length after float32 rounding
        nrm = [v_norm(n) for n in nrm]
        return {
            "attributes": {
                "POSITION": self.floats(pos, "VEC3", ARRAY_BUFFER, minmax=True),
                "NORMAL": self.floats(nrm, "VEC3", ARRAY_BUFFER),
                "TEXCOORD_0": self.floats(uv, "VEC2", ARRAY_BUFFER),
            },
            "indices": self.indices(idx, len(pos)),
            "material": material,
            "mode": 4,
        }


# Scene layout (world space, Y up, metres). The group sits around GROUP_CENTRE on y=0.
GROUND_SIZE = 24.0                   # big enough that its far edge stays out of frame
GROUND_TILES = 8.0                   # UV 0..8: one paper tile per 3 m
CUBE_SIZE = 0.9
SPHERE_R = 0.5
TORUS_R, TORUS_r = 0.38, 0.13
TORUS_TILT = math.radians(72.0)      # ring axis tilted from vertical: the ring stands up
CYL_R, CYL_H = 0.32, 1.25
# object footprints on the ground (x, z); heights follow from the sizes
CYL_XZ = (-0.5, -0.7)
CUBE_XZ = (-0.85, 0.3)
SPHERE_XZ = (0.2, -0.05)
TORUS_XZ = (0.62, 0.9)
GROUP_CENTRE = [sum(p[0] for p in (CYL_XZ, CUBE_XZ, SPHERE_XZ, TORUS_XZ)) / 4.0, 0.0,
                sum(p[1] for p in (CYL_XZ, CUBE_XZ, SPHERE_XZ, TORUS_XZ)) / 4.0]
CAM_TARGET = [GROUP_CENTRE[0], 0.5, GROUP_CENTRE[2]]   # group centre, ~half object height
CAM_DIST = 6.0
CAM_ELEV = math.radians(30.0)        # degrees down from the horizon
CAM_AZIM = math.radians(35.0)        # from +Z towards +X (3/4 view)
YFOV = 0.6
ANIM_SECONDS = 2.0
ANIM_KEYS = 9


def camera_eye():
    d = [math.cos(CAM_ELEV) * math.sin(CAM_AZIM), math.sin(CAM_ELEV),
         math.cos(CAM_ELEV) * math.cos(CAM_AZIM)]
    return v_add(CAM_TARGET, v_scale(d, CAM_DIST))


def build():
    b = Builder()

    png = png_bytes(paper_texture(64), 64, 64)

    materials = [
        {"name": "ground_paper",
         "pbrMetallicRoughness": {"baseColorFactor": hex_colour("#ECE3D0"),
                                  "baseColorTexture": {"index": 0, "texCoord": 0},
                                  "metallicFactor": 0.0, "roughnessFactor": 0.7}},
        {"name": "cube_terracotta",
         "pbrMetallicRoughness": {"baseColorFactor": hex_colour("#C2704F"),
                                  "metallicFactor": 0.0, "roughnessFactor": 0.6}},
        {"name": "sphere_ochre",
         "pbrMetallicRoughness": {"baseColorFactor": hex_colour("#D1A148"),
                                  "metallicFactor": 0.0, "roughnessFactor": 0.55}},
        {"name": "torus_sage",
         "pbrMetallicRoughness": {"baseColorFactor": hex_colour("#93AD86"),
                                  "metallicFactor": 0.0, "roughnessFactor": 0.6}},
        {"name": "cylinder_slate",
         "pbrMetallicRoughness": {"baseColorFactor": hex_colour("#6B7FA0"),
                                  "metallicFactor": 0.0, "roughnessFactor": 0.65}},
    ]

    geo = [
        ("ground", make_plane(GROUND_SIZE, GROUND_TILES, 24), 0),
        ("cube", make_cube(CUBE_SIZE), 1),
        ("sphere", make_uv_sphere(SPHERE_R, 48, 24), 2),
        ("torus", make_torus(TORUS_R, TORUS_r, 64, 24), 3),
        ("cylinder", make_cylinder(CYL_R, CYL_H, 48), 4),
    ]
    meshes = []
    for name, (pos, nrm, uv, idx), mat in geo:
        meshes.append({"name": name, "primitives": [b.mesh_primitive(pos, nrm, uv, idx, mat)]})

    # --- object placement: a loose cluster, overlapping in the camera's view -------------
    torus_rest = q_axis_angle([0, 0, 1], TORUS_TILT)          # stand the ring up
    torus_y = TORUS_R * math.sin(TORUS_TILT) + TORUS_r        # lowest point touches y=0
    cube_rot = q_axis_angle([0, 1, 0], math.radians(-12.0))   # ~47 deg to the camera
    placements = {
        "ground": {"translation": [0.0, 0.0, 0.0]},
        "cylinder": {"translation": [CYL_XZ[0], CYL_H / 2.0, CYL_XZ[1]]},
        "cube": {"translation": [CUBE_XZ[0], CUBE_SIZE / 2.0, CUBE_XZ[1]], "rotation": cube_rot},
        "sphere": {"translation": [SPHERE_XZ[0], SPHERE_R, SPHERE_XZ[1]]},
        "torus": {"translation": [TORUS_XZ[0], torus_y, TORUS_XZ[1]], "rotation": torus_rest},
    }

    nodes = []
    for i, (name, _, _) in enumerate(geo):
        node = {"name": name, "mesh": i}
        p = placements[name]
        node["translation"] = [r6(c) for c in p["translation"]]
        if "rotation" in p:
            node["rotation"] = [r6(c) for c in p["rotation"]]
        nodes.append(node)

    # --- camera ----------------------------------------------------------------------
    eye = camera_eye()
    cam_q = look_at_quaternion(eye, CAM_TARGET)
    cam_node = len(nodes)
    nodes.append({"name": "camera", "camera": 0,
                  "translation": [r6(c) for c in eye], "rotation": [r6(c) for c in cam_q]})

    # --- lights (KHR_lights_punctual) --------------------------------------------------
    key_pos = [-2.6, 4.2, 2.4]                  # above, front, left of the group
    fill_from = [4.5, 2.0, 0.5]                 # from the right, a little above
    fill_q = look_at_quaternion(fill_from, [0.0, 0.3, 0.0])
    lights = [
        {"name": "key_light", "type": "point", "color": [1.0, 0.86, 0.70], "intensity": 100.0},
        {"name": "fill_light", "type": "directional", "color": [0.72, 0.82, 1.0],
         "intensity": 0.6},
    ]
    key_node = len(nodes)
    nodes.append({"name": "key_light", "translation": key_pos,
                  "extensions": {"KHR_lights_punctual": {"light": 0}}})
    fill_node = len(nodes)
    nodes.append({"name": "fill_light", "translation": fill_from,
                  "rotation": [r6(c) for c in fill_q],
                  "extensions": {"KHR_lights_punctual": {"light": 1}}})

    # --- animation: torus spins 360 degrees about world Y in 2 s -----------------------
    times = [ANIM_SECONDS * k / (ANIM_KEYS - 1) for k in range(ANIM_KEYS)]
    rots = []
    for k in range(ANIM_KEYS):
        ang = 2.0 * math.pi * k / (ANIM_KEYS - 1)
        rots.append([r6(c) for c in q_mul(q_axis_angle([0, 1, 0], ang), torus_rest)])
    # keep consecutive keys in the same hemisphere so slerp takes the short way
    for k in range(1, len(rots)):
        if sum(a * c for a, c in zip(rots[k - 1], rots[k])) < 0:
            rots[k] = [-c for c in rots[k]]
    t_acc = b.floats([[t] for t in times], "SCALAR", minmax=True)
    r_acc = b.floats(rots, "VEC4")
    torus_node = [n["name"] for n in nodes].index("torus")
    animations = [{
        "name": "torus_spin",
        "samplers": [{"input": t_acc, "output": r_acc, "interpolation": "LINEAR"}],
        "channels": [{"sampler": 0, "target": {"node": torus_node, "path": "rotation"}}],
    }]

    gltf = {
        "asset": {"version": "2.0", "generator": "inkpass samples/scenes/make_still_life.py"},
        "extensionsUsed": ["KHR_lights_punctual"],
        "extensions": {"KHR_lights_punctual": {"lights": lights}},
        "scene": 0,
        "scenes": [{"name": "still_life", "nodes": list(range(len(nodes)))}],
        "nodes": nodes,
        "meshes": meshes,
        "materials": materials,
        "textures": [{"name": "paper", "sampler": 0, "source": 0}],
        "images": [{"name": "paper", "uri": PNG_NAME, "mimeType": "image/png"}],
        "samplers": [{"magFilter": LINEAR, "minFilter": LINEAR_MIPMAP_LINEAR,
                      "wrapS": REPEAT, "wrapT": REPEAT}],
        "cameras": [{"name": "camera", "type": "perspective",
                     "perspective": {"yfov": YFOV, "aspectRatio": 1.0,
                                     "znear": 0.1, "zfar": 100.0}}],
        "animations": animations,
        "accessors": b.accessors,
        "bufferViews": b.buffer_views,
        "buffers": [{"byteLength": len(b.bin),
                     "uri": "data:application/octet-stream;base64,"
                            + base64.b64encode(bytes(b.bin)).decode("ascii")}],
    }
    text = json.dumps(gltf, indent=1, separators=(",", ": ")) + "\n"
    return text, png, eye, cam_q


def camera_check(eye, cam_q):
    """Where does the camera's centre ray (local -Z) hit y=0, and how close does it pass
    to the look-at target?"""
    d = q_rotate(cam_q, [0.0, 0.0, -1.0])
    up = q_rotate(cam_q, [0.0, 1.0, 0.0])
    t = -eye[1] / d[1]
    hit = v_add(eye, v_scale(d, t))
    to_target = v_sub(CAM_TARGET, eye)
    closest = v_add(eye, v_scale(d, v_dot(to_target, d)))
    miss = math.sqrt(v_dot(v_sub(closest, CAM_TARGET), v_sub(closest, CAM_TARGET)))
    down = math.degrees(math.asin(-d[1]))
    ground_dist = math.hypot(hit[0] - GROUP_CENTRE[0], hit[2] - GROUP_CENTRE[2])
    print("camera: eye (%.3f, %.3f, %.3f), looks along (%.4f, %.4f, %.4f), %.1f deg down, "
          "local +Y (%.3f, %.3f, %.3f)" % (*eye, *d, down, *up))
    print("camera: centre ray passes %.2e from target (%.2f, %.2f, %.2f); hits y=0 at "
          "(%.3f, 0, %.3f), %.3f from group centre on the ground" %
          (miss, *CAM_TARGET, hit[0], hit[2], ground_dist))
    assert miss < 1e-6, "camera does not look at its target"
    assert up[1] > 0.0 and abs(up[0] * d[0] + up[1] * d[1] + up[2] * d[2]) < 1e-9
    assert 25.0 <= down <= 35.0
    assert ground_dist < 1.0, "camera centre ray misses the group"


def main():
    text, png, eye, cam_q = build()
    gltf_path = os.path.join(HERE, GLTF_NAME)
    png_path = os.path.join(HERE, PNG_NAME)
    with open(png_path, "wb") as f:
        f.write(png)
    with open(gltf_path, "w", encoding="ascii", newline="\n") as f:
        f.write(text)
    print("wrote %s (%d bytes) and %s (%d bytes)" %
          (os.path.relpath(gltf_path), len(text), os.path.relpath(png_path), len(png)))
    camera_check(eye, cam_q)

    sys.path.insert(0, HERE)
    sys.dont_write_bytecode = True  # leave no __pycache__ in the repo
    import check_gltf  # noqa: E402  (same folder)
    return check_gltf.main([gltf_path, "--strict"])


if __name__ == "__main__":
    sys.exit(main())
