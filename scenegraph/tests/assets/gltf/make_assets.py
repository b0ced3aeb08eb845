#!/usr/bin/env python3
"""Writes the hand-made glTF test assets beside this script (standard library only).

Each asset is small JSON written here by hand, with its buffers (and one PNG) packed by `struct` and embedded as
base64 data URIs, so that the importer is tested on files another writer than the scene graph's exporter made.
Run it again after editing; the outputs are committed.
"""
import base64
import json
import math
import os
import struct
import zlib

HERE = os.path.dirname(os.path.abspath(__file__))
F32, U8, U16, U32 = 5126, 5121, 5123, 5125


def data_uri(raw, mime="application/octet-stream"):
    return "data:%s;base64,%s" % (mime, base64.b64encode(raw).decode())


def pad4(b):
    return b + b"\0" * (-len(b) % 4)


class Buf:
    """One buffer built view by view."""

    def __init__(self):
        self.data = b""
        self.views = []

    def view(self, raw, stride=None, target=None):
        self.data = pad4(self.data)
        v = {"buffer": 0, "byteOffset": len(self.data), "byteLength": len(raw)}
        if stride:
            v["byteStride"] = stride
        if target:
            v["target"] = target
        self.data += raw
        self.views.append(v)
        return len(self.views) - 1

    def gltf(self, doc):
        doc["bufferViews"] = self.views
        doc["buffers"] = [{"byteLength": len(pad4(self.data)), "uri": data_uri(pad4(self.data))}]
        return doc


def f32s(values):
    return struct.pack("<%df" % len(values), *values)


def bounds(points):
    return [min(p[k] for p in points) for k in range(3)], [max(p[k] for p in points) for k in range(3)]


def write(name, doc):
    doc["asset"] = {"version": "2.0", "generator": "make_assets.py (hand-written test assets)"}
    with open(os.path.join(HERE, name), "w") as f:
        json.dump(doc, f, indent=1)
        f.write("\n")


def hierarchy():
    """TRS and matrix nodes, one mesh instanced by two nodes, u16 indices."""
    b = Buf()
    tri = [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)]
    pos = b.view(f32s([c for p in tri for c in p]), target=34962)
    idx = b.view(struct.pack("<3H", 0, 1, 2), target=34963)
    lo, hi = bounds(tri)
    s = math.sqrt(0.5)
    doc = {
        "scene": 0,
        "scenes": [{"nodes": [0, 3]}],
        "nodes": [
            # root: scale 2, then a quarter turn about +y, then a move by +x
            {"name": "root", "translation": [1, 0, 0], "rotation": [0, s, 0, s], "scale": [2, 2, 2],
             "children": [1]},
            # child: a column-major matrix moving by +3 y
            {"name": "child", "matrix": [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 3, 0, 1], "children": [2]},
            {"name": "leaf", "mesh": 0},
            {"name": "twin", "mesh": 0, "translation": [0, 0, -5]},
        ],
        "meshes": [{"name": "triangle", "primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
        "accessors": [
            {"bufferView": pos, "componentType": F32, "count": 3, "type": "VEC3", "min": lo, "max": hi},
            {"bufferView": idx, "componentType": U16, "count": 3, "type": "SCALAR"},
        ],
    }
    write("hierarchy.gltf", b.gltf(doc))


def interleaved_sparse():
    """Interleaved POSITION+NORMAL, a sparse POSITION, normalized u8 RGBA and u16 RGB colours, u8 texcoords."""
    b = Buf()
    quad = [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (1.0, 1.0, 0.0), (0.0, 1.0, 0.0)]
    inter = b"".join(f32s(list(p) + [0.0, 0.0, 1.0]) for p in quad)
    iv = b.view(inter, stride=24, target=34962)
    col8 = b.view(bytes([255, 0, 0, 255, 0, 255, 0, 128, 0, 0, 255, 0, 51, 102, 153, 204]), target=34962)
    col16 = b.view(struct.pack("<12H", 65535, 0, 0, 0, 65535, 0, 0, 0, 65535, 13107, 26214, 39321), target=34962)
    uv8 = b.view(bytes([0, 0, 255, 0, 255, 255, 0, 255]), target=34962)
    sp_idx = b.view(struct.pack("<H", 2))
    sp_val = b.view(f32s([2.0, 2.0, 0.0]))
    idx = b.view(bytes([0, 1, 2, 0, 2, 3]), target=34963)
    lo, hi = bounds(quad)
    lo2, hi2 = bounds([quad[0], quad[1], (2.0, 2.0, 0.0), quad[3]])
    doc = {
        "scenes": [{"nodes": [0, 1]}],
        "nodes": [{"name": "interleaved", "mesh": 0}, {"name": "sparse", "mesh": 1}],
        "meshes": [
            {"primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1, "COLOR_0": 2, "TEXCOORD_0": 5},
                             "indices": 6}]},
            {"primitives": [{"attributes": {"POSITION": 3, "COLOR_0": 4}, "indices": 6}]},
        ],
        "accessors": [
            {"bufferView": iv, "byteOffset": 0, "componentType": F32, "count": 4, "type": "VEC3",
             "min": lo, "max": hi},
            {"bufferView": iv, "byteOffset": 12, "componentType": F32, "count": 4, "type": "VEC3"},
            {"bufferView": col8, "componentType": U8, "normalized": True, "count": 4, "type": "VEC4"},
            # the interleaved positions, with vertex 2 moved to (2, 2, 0) by a sparse substitution
            {"bufferView": iv, "componentType": F32, "count": 4, "type": "VEC3", "min": lo2, "max": hi2,
             "sparse": {"count": 1, "indices": {"bufferView": sp_idx, "componentType": U16},
                        "values": {"bufferView": sp_val}}},
            {"bufferView": col16, "componentType": U16, "normalized": True, "count": 4, "type": "VEC3"},
            {"bufferView": uv8, "componentType": U8, "normalized": True, "count": 4, "type": "VEC2"},
            {"bufferView": idx, "componentType": U8, "count": 6, "type": "SCALAR"},
        ],
    }
    write("interleaved_sparse.gltf", b.gltf(doc))


def modes():
    """Every primitive mode over the four corners of a unit square, indexed (u8, u32) and not."""
    b = Buf()
    quad = [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (1.0, 1.0, 0.0), (0.0, 1.0, 0.0)]
    pos = b.view(f32s([c for p in quad for c in p]), target=34962)
    # strip order: 0 1 3 2 makes the square as a strip
    strip = b.view(struct.pack("<4I", 0, 1, 3, 2), target=34963)
    lines = b.view(bytes([0, 1, 2, 3]), target=34963)
    lo, hi = bounds(quad)
    accessors = [
        {"bufferView": pos, "componentType": F32, "count": 4, "type": "VEC3", "min": lo, "max": hi},
        {"bufferView": strip, "componentType": U32, "count": 4, "type": "SCALAR"},
        {"bufferView": lines, "componentType": U8, "count": 4, "type": "SCALAR"},
    ]
    prims = [
        {"attributes": {"POSITION": 0}, "mode": 0},  # POINTS
        {"attributes": {"POSITION": 0}, "mode": 1, "indices": 2},  # LINES, indexed
        {"attributes": {"POSITION": 0}, "mode": 2},  # LINE_LOOP
        {"attributes": {"POSITION": 0}, "mode": 3, "indices": 2},  # LINE_STRIP, indexed
        {"attributes": {"POSITION": 0}, "mode": 4, "indices": 1},  # TRIANGLES would need 6: see below
        {"attributes": {"POSITION": 0}, "mode": 5, "indices": 1},  # TRIANGLE_STRIP, indexed
        {"attributes": {"POSITION": 0}, "mode": 6},  # TRIANGLE_FAN
    ]
    tri = b.view(bytes([0, 1, 2, 0, 2, 3]), target=34963)
    accessors.append({"bufferView": tri, "componentType": U8, "count": 6, "type": "SCALAR"})
    prims[4]["indices"] = 3
    doc = {
        "scenes": [{"nodes": [0]}],
        "nodes": [{"name": "modes", "mesh": 0}],
        "meshes": [{"primitives": prims}],
        "accessors": accessors,
    }
    write("modes.gltf", b.gltf(doc))


def png_rgba(width, height, pixels):
    """A minimal PNG (colour type 6, 8 bits) of rows of RGBA tuples."""
    raw = b"".join(b"\0" + bytes(c for px in row for c in px) for row in pixels)

    def chunk(tag, data):
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF)

    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 6, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))


def materials():
    """MASK + doubleSided + texture with KHR_texture_transform, a BLEND material, lights and a camera."""
    b = Buf()
    tri = [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)]
    pos = b.view(f32s([c for p in tri for c in p]), target=34962)
    uv = b.view(f32s([0.0, 1.0, 1.0, 1.0, 0.0, 0.0]), target=34962)
    lo, hi = bounds(tri)
    # top row red, green; bottom row blue, white (PNG rows run top to bottom)
    png = png_rgba(2, 2, [[(255, 0, 0, 255), (0, 255, 0, 255)], [(0, 0, 255, 255), (255, 255, 255, 128)]])
    doc = {
        "extensionsUsed": ["KHR_lights_punctual", "KHR_texture_transform"],
        "extensions": {"KHR_lights_punctual": {"lights": [
            {"type": "directional", "color": [1, 0.5, 0.25], "intensity": 2},
            {"type": "point", "color": [1, 1, 1], "range": 10},
            {"type": "spot", "spot": {"innerConeAngle": 0.2, "outerConeAngle": 0.5}},
        ]}},
        "scenes": [{"nodes": [0, 1, 2, 3, 4, 5]}],
        "nodes": [
            {"name": "masked", "mesh": 0},
            {"name": "blended", "mesh": 1},
            {"name": "sun", "extensions": {"KHR_lights_punctual": {"light": 0}}},
            {"name": "bulb", "translation": [0, 4, 0], "extensions": {"KHR_lights_punctual": {"light": 1}}},
            {"name": "spot", "extensions": {"KHR_lights_punctual": {"light": 2}}},
            {"name": "eye", "translation": [0, 0, 5], "camera": 0},
        ],
        "cameras": [{"type": "perspective", "perspective": {"yfov": 0.8, "aspectRatio": 1.5, "znear": 0.1,
                                                            "zfar": 100}}],
        "meshes": [
            {"primitives": [{"attributes": {"POSITION": 0, "TEXCOORD_0": 1}, "material": 0}]},
            {"primitives": [{"attributes": {"POSITION": 0}, "material": 1}]},
        ],
        "materials": [
            {"name": "cutout", "alphaMode": "MASK", "alphaCutoff": 0.3, "doubleSided": True,
             "emissiveFactor": [0.1, 0.2, 0.3],
             "pbrMetallicRoughness": {
                 "baseColorFactor": [0.5, 0.6, 0.7, 1.0], "metallicFactor": 0.0, "roughnessFactor": 0.5,
                 "baseColorTexture": {"index": 0, "extensions": {"KHR_texture_transform": {
                     "offset": [0.5, 0.0], "scale": [2.0, 2.0]}}}}},
            {"name": "glass", "alphaMode": "BLEND",
             "pbrMetallicRoughness": {"baseColorFactor": [1, 1, 1, 0.25], "metallicFactor": 1.0,
                                      "roughnessFactor": 0.7}},
        ],
        "textures": [{"source": 0, "sampler": 0}],
        "samplers": [{"magFilter": 9728, "minFilter": 9987, "wrapS": 33071, "wrapT": 10497}],
        "images": [{"uri": data_uri(png, "image/png")}],
        "accessors": [
            {"bufferView": pos, "componentType": F32, "count": 3, "type": "VEC3", "min": lo, "max": hi},
            {"bufferView": uv, "componentType": F32, "count": 3, "type": "VEC2"},
        ],
    }
    write("materials.gltf", b.gltf(doc))


def animated():
    """Two animations: translation (LINEAR), rotation starting late, scale (CUBICSPLINE); and an unused one."""
    b = Buf()
    tri = [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)]
    pos = b.view(f32s([c for p in tri for c in p]), target=34962)
    lo, hi = bounds(tri)
    t3 = b.view(f32s([0.0, 1.0, 2.0]))
    moves = b.view(f32s([0, 0, 0, 2, 0, 0, 2, 2, 0]))
    t2 = b.view(f32s([0.5, 1.5]))
    s = math.sqrt(0.5)
    turns = b.view(f32s([0, 0, 0, 1, 0, 0, s, s]))
    t02 = b.view(f32s([0.0, 2.0]))
    # CUBICSPLINE: (in-tangent, value, out-tangent) per key
    grows = b.view(f32s([0, 0, 0, 1, 1, 1, 0, 0, 0, 0, 0, 0, 1, 3, 1, 0, 0, 0]))
    scalar = lambda v, n, lo_, hi_: {"bufferView": v, "componentType": F32, "count": n, "type": "SCALAR",
                                     "min": [lo_], "max": [hi_]}
    doc = {
        "scenes": [{"nodes": [0, 1]}],
        "nodes": [{"name": "mover", "mesh": 0}, {"name": "spinner", "mesh": 0, "translation": [0, 0, -3]}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
        "accessors": [
            {"bufferView": pos, "componentType": F32, "count": 3, "type": "VEC3", "min": lo, "max": hi},
            scalar(t3, 3, 0.0, 2.0),
            {"bufferView": moves, "componentType": F32, "count": 3, "type": "VEC3"},
            scalar(t2, 2, 0.5, 1.5),
            {"bufferView": turns, "componentType": F32, "count": 2, "type": "VEC4"},
            scalar(t02, 2, 0.0, 2.0),
            {"bufferView": grows, "componentType": F32, "count": 6, "type": "VEC3"},
        ],
        "animations": [
            {"name": "walk", "samplers": [
                {"input": 1, "output": 2},
                {"input": 3, "output": 4},
                {"input": 5, "output": 6, "interpolation": "CUBICSPLINE"},
            ], "channels": [
                {"sampler": 0, "target": {"node": 0, "path": "translation"}},
                {"sampler": 1, "target": {"node": 1, "path": "rotation"}},
                {"sampler": 2, "target": {"node": 1, "path": "scale"}},
            ]},
            {"name": "idle", "samplers": [{"input": 1, "output": 2}],
             "channels": [{"sampler": 0, "target": {"node": 1, "path": "translation"}}]},
        ],
    }
    write("animated.gltf", b.gltf(doc))


if __name__ == "__main__":
    animated()
    hierarchy()
    interleaved_sparse()
    modes()
    materials()
