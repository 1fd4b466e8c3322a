#!/usr/bin/env python3
"""Structural and numeric self-check for glTF 2.0 files (.gltf or .glb). Stdlib only.

Checks: buffers decode (data URIs, external files, GLB BIN chunk) and match byteLength;
bufferViews lie inside their buffer; every accessor fits its bufferView and is aligned to
its component size; attribute counts agree within a primitive; indices < vertex count;
normals are unit length (1e-4); POSITION has min/max and all declared min/max match the
data; all floats are finite; triangle winding agrees with the normals; node, mesh,
material, texture, image, sampler, camera, light and animation references are valid;
animation times increase, rotation outputs are unit quaternions; PNG images have valid
chunk CRCs.

  python3 samples/scenes/check_gltf.py FILE.gltf|FILE.glb... [--strict]

--strict (always on for still_life.gltf) also requires every bufferView's byteOffset and
byteLength to be multiples of 4 and turns warnings (winding that disagrees with the
normals, unreferenced vertices, degenerate triangles, ...) into errors: what
make_still_life.py promises. Exit code 0 when no errors were found, 1 otherwise.
Prints the problems and one summary line per file.
"""

import base64
import json
import math
import os
import struct
import sys
import zlib

COMPONENT = {5120: ("b", 1), 5121: ("B", 1), 5122: ("h", 2), 5123: ("H", 2),
             5125: ("I", 4), 5126: ("f", 4)}
NCOMP = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
INDEX_TYPES = (5121, 5123, 5125)


class Checker:
    def __init__(self, path, strict=False):
        self.path = path
        self.dir = os.path.dirname(os.path.abspath(path))
        self.strict = strict
        self.errors = []
        self.warnings = []
        self.cache = {}

    def err(self, msg):
        self.errors.append(msg)

    def warn(self, msg):
        (self.errors if self.strict else self.warnings).append(msg)

    # -- loading --------------------------------------------------------------------
    def load(self):
        with open(self.path, "rb") as f:
            raw = f.read()
        self.file_bytes = len(raw)
        self.glb_bin = None
        if raw[:4] == b"glTF":
            magic, version, length = struct.unpack_from("<III", raw, 0)
            if version != 2 or length != len(raw):
                self.err("GLB header: version %d, length %d (file %d)" % (version, length, len(raw)))
            off, doc = 12, None
            while off + 8 <= len(raw):
                clen, ctype = struct.unpack_from("<II", raw, off)
                chunk = raw[off + 8: off + 8 + clen]
                if ctype == 0x4E4F534A:
                    doc = json.loads(chunk.decode("utf-8"))
                elif ctype == 0x004E4942:
                    self.glb_bin = chunk
                off += 8 + clen
            if doc is None:
                raise ValueError("GLB without JSON chunk")
            self.doc = doc
        else:
            self.doc = json.loads(raw.decode("utf-8"))

    def buffer_data(self, i):
        if i in self.cache:
            return self.cache[i]
        buf = self.doc["buffers"][i]
        uri = buf.get("uri")
        if uri is None:
            data = self.glb_bin or b""
        elif uri.startswith("data:"):
            head, _, payload = uri.partition(",")
            if not head.endswith(";base64"):
                self.err("buffer %d: data URI is not base64" % i)
                data = b""
            else:
                data = base64.b64decode(payload, validate=True)
        else:
            p = os.path.join(self.dir, uri)
            if not os.path.exists(p):
                self.err("buffer %d: missing file %s" % (i, uri))
                data = b""
            else:
                with open(p, "rb") as f:
                    data = f.read()
        if buf.get("byteLength", -1) > len(data):
            self.err("buffer %d: byteLength %d > %d bytes of data" %
                     (i, buf.get("byteLength", -1), len(data)))
        elif uri is not None and uri.startswith("data:") and buf["byteLength"] != len(data):
            self.err("buffer %d: byteLength %d != decoded %d" % (i, buf["byteLength"], len(data)))
        self.cache[i] = data
        return data

    # -- accessors ------------------------------------------------------------------
    def accessor(self, i):
        """Decode accessor i -> list of tuples (None if it cannot be decoded)."""
        key = ("acc", i)
        if key in self.cache:
            return self.cache[key]
        acc = self.doc["accessors"][i]
        self.cache[key] = None
        ct, kind, count = acc.get("componentType"), acc.get("type"), acc.get("count", 0)
        if ct not in COMPONENT or kind not in NCOMP:
            self.err("accessor %d: bad componentType/type %r/%r" % (i, ct, kind))
            return None
        fmt, size = COMPONENT[ct]
        n = NCOMP[kind]
        if count < 1:
            self.err("accessor %d: count %d" % (i, count))
            return None
        if kind.startswith("MAT"):
            self.warn("accessor %d: matrix accessor not decoded" % i)
            return None
        if "bufferView" not in acc:
            # all zeros unless sparse, or data held by an extension (Draco): not checked
            self.warn("accessor %d: no bufferView (sparse or compressed data), not decoded" % i)
            return None
        else:
            vi = acc["bufferView"]
            if not 0 <= vi < len(self.doc.get("bufferViews", [])):
                self.err("accessor %d: bufferView %r out of range" % (i, vi))
                return None
            view = self.doc["bufferViews"][vi]
            data = self.buffer_data(view.get("buffer", 0))
            elem = size * n
            stride = view.get("byteStride", elem)
            off = acc.get("byteOffset", 0)
            if (view.get("byteOffset", 0) + off) % size:
                self.err("accessor %d: offset %d not aligned to component size %d" %
                         (i, view.get("byteOffset", 0) + off, size))
            if stride < elem:
                self.err("accessor %d: byteStride %d < element size %d" % (i, stride, elem))
            need = off + stride * (count - 1) + elem
            if need > view.get("byteLength", 0):
                self.err("accessor %d: needs %d bytes, bufferView %d has %d" %
                         (i, need, vi, view.get("byteLength", 0)))
                return None
            base = view.get("byteOffset", 0) + off
            if base + stride * (count - 1) + elem > len(data):
                self.err("accessor %d: reads past the end of its buffer's data" % i)
                return None
            values = [struct.unpack_from("<%d%s" % (n, fmt), data, base + k * stride)
                      for k in range(count)]
        if ct == 5126:
            bad = sum(1 for v in values for c in v if not math.isfinite(c))
            if bad:
                self.err("accessor %d: %d non-finite floats" % (i, bad))
        if acc.get("normalized"):
            pass  # min/max are in stored units, nothing to convert for the comparison
        for bound, fn in (("min", min), ("max", max)):
            if bound in acc:
                decl = acc[bound]
                if len(decl) != n:
                    self.err("accessor %d: %s has %d values, type %s needs %d" %
                             (i, bound, len(decl), kind, n))
                    continue
                for k in range(n):
                    actual = fn(v[k] for v in values)
                    tol = 1e-6 * max(1.0, abs(actual)) if ct == 5126 else 0
                    if abs(decl[k] - actual) > tol:
                        self.err("accessor %d: %s[%d] declared %r, data %r" %
                                 (i, bound, k, decl[k], actual))
        self.cache[key] = values
        return values

    # -- the checks -----------------------------------------------------------------
    def ref(self, what, idx, coll):
        ok = isinstance(idx, int) and 0 <= idx < len(self.doc.get(coll, []))
        if not ok:
            self.err("%s: reference %r into %s out of range" % (what, idx, coll))
        return ok

    def run(self):
        d = self.doc
        if d.get("asset", {}).get("version") != "2.0":
            self.err("asset.version is %r, not '2.0'" % d.get("asset", {}).get("version"))
        used = set(d.get("extensionsUsed", []))
        for e in d.get("extensionsRequired", []):
            if e not in used:
                self.err("extensionsRequired %s not in extensionsUsed" % e)
        for i in range(len(d.get("buffers", []))):
            self.buffer_data(i)
        for i, v in enumerate(d.get("bufferViews", [])):
            if not self.ref("bufferView %d" % i, v.get("buffer"), "buffers"):
                continue
            blen = d["buffers"][v["buffer"]].get("byteLength", 0)
            if v.get("byteOffset", 0) + v.get("byteLength", 0) > blen:
                self.err("bufferView %d: [%d, +%d) outside buffer of %d bytes" %
                         (i, v.get("byteOffset", 0), v.get("byteLength", 0), blen))
            if "byteStride" in v and not (4 <= v["byteStride"] <= 252 and v["byteStride"] % 4 == 0):
                self.err("bufferView %d: byteStride %d" % (i, v["byteStride"]))
            if self.strict and (v.get("byteOffset", 0) % 4 or v.get("byteLength", 0) % 4):
                self.err("bufferView %d: byteOffset %d / byteLength %d not multiples of 4" %
                         (i, v.get("byteOffset", 0), v.get("byteLength", 0)))
        for i in range(len(d.get("accessors", []))):
            self.accessor(i)

        self.triangles = 0
        self.vertices = 0
        for mi, mesh in enumerate(d.get("meshes", [])):
            for pi, prim in enumerate(mesh.get("primitives", [])):
                self.check_primitive("mesh %d (%s) primitive %d" % (mi, mesh.get("name", ""), pi),
                                     prim)

        for i, m in enumerate(d.get("materials", [])):
            pbr = m.get("pbrMetallicRoughness", {})
            for key in ("baseColorTexture", "metallicRoughnessTexture"):
                if key in pbr:
                    self.ref("material %d %s" % (i, key), pbr[key].get("index"), "textures")
            for key in ("normalTexture", "occlusionTexture", "emissiveTexture"):
                if key in m:
                    self.ref("material %d %s" % (i, key), m[key].get("index"), "textures")
        for i, t in enumerate(d.get("textures", [])):
            if "sampler" in t:
                self.ref("texture %d" % i, t["sampler"], "samplers")
            if "source" in t:
                self.ref("texture %d" % i, t["source"], "images")
        for i, im in enumerate(d.get("images", [])):
            self.check_image(i, im)
        for i, c in enumerate(d.get("cameras", [])):
            if c.get("type") == "perspective":
                p = c.get("perspective", {})
                if not (p.get("yfov", 0) > 0 and p.get("znear", 0) > 0):
                    self.err("camera %d: yfov/znear must be > 0" % i)
                if "zfar" in p and p["zfar"] <= p.get("znear", 0):
                    self.err("camera %d: zfar <= znear" % i)
        lights = d.get("extensions", {}).get("KHR_lights_punctual", {}).get("lights", [])
        if lights and "KHR_lights_punctual" not in used:
            self.err("KHR_lights_punctual used but not declared in extensionsUsed")
        self.light_nodes = 0
        for i, n in enumerate(d.get("nodes", [])):
            what = "node %d (%s)" % (i, n.get("name", ""))
            if "mesh" in n:
                self.ref(what, n["mesh"], "meshes")
            if "camera" in n:
                self.ref(what, n["camera"], "cameras")
            for c in n.get("children", []):
                self.ref(what + " child", c, "nodes")
            if "rotation" in n:
                q = n["rotation"]
                if abs(math.sqrt(sum(c * c for c in q)) - 1.0) > 1e-5:
                    self.err(what + ": rotation is not a unit quaternion")
            lp = n.get("extensions", {}).get("KHR_lights_punctual")
            if lp is not None:
                self.light_nodes += 1
                if not (isinstance(lp.get("light"), int) and 0 <= lp["light"] < len(lights)):
                    self.err(what + ": light %r out of range" % lp.get("light"))
        self.check_node_graph()
        for ai, anim in enumerate(d.get("animations", [])):
            self.check_animation(ai, anim)

    def check_primitive(self, what, prim):
        attrs = prim.get("attributes", {})
        if "POSITION" not in attrs:
            self.warn(what + ": no POSITION")
            return
        counts = {}
        for name, ai in attrs.items():
            if self.ref(what + " " + name, ai, "accessors"):
                counts[name] = self.doc["accessors"][ai]["count"]
        if len(set(counts.values())) > 1:
            self.err(what + ": attribute counts differ %r" % counts)
        pacc = self.doc["accessors"][attrs["POSITION"]]
        if pacc.get("type") != "VEC3" or pacc.get("componentType") != 5126:
            self.err(what + ": POSITION must be VEC3 FLOAT")
        if "min" not in pacc or "max" not in pacc:
            self.err(what + ": POSITION accessor lacks min/max")
        pos = self.accessor(attrs["POSITION"])
        nrm = self.accessor(attrs["NORMAL"]) if "NORMAL" in attrs else None
        for name in attrs:
            if name.startswith("TEXCOORD_") and self.doc["accessors"][attrs[name]]["type"] != "VEC2":
                self.err(what + ": %s must be VEC2" % name)
        if nrm is not None:
            worst = max(abs(math.sqrt(sum(c * c for c in n)) - 1.0) for n in nrm)
            if worst > 1e-4:
                self.err(what + ": NORMAL not unit length (worst deviation %.2e)" % worst)
        if pos is None:
            return
        nv = len(pos)
        self.vertices += nv
        if "indices" in prim:
            if not self.ref(what + " indices", prim["indices"], "accessors"):
                return
            iacc = self.doc["accessors"][prim["indices"]]
            if iacc.get("type") != "SCALAR" or iacc.get("componentType") not in INDEX_TYPES:
                self.err(what + ": indices must be unsigned SCALAR")
            idx = self.accessor(prim["indices"])
            if idx is None:
                return
            idx = [v[0] for v in idx]
            bad = [k for k in idx if k >= nv]
            if bad:
                self.err(what + ": %d indices >= vertex count %d (max %d)" % (len(bad), nv, max(bad)))
                return
            unused = nv - len(set(idx))
            if unused:
                self.warn(what + ": %d of %d vertices are not referenced" % (unused, nv))
        else:
            idx = list(range(nv))
        if "material" in prim:
            self.ref(what + " material", prim["material"], "materials")
        if prim.get("mode", 4) != 4:
            return
        if len(idx) % 3:
            self.err(what + ": %d indices is not a multiple of 3" % len(idx))
            return
        ntri = len(idx) // 3
        self.triangles += ntri
        degenerate = agree = 0
        for t in range(ntri):
            a, b, c = idx[3 * t: 3 * t + 3]
            pa, pb, pc = pos[a], pos[b], pos[c]
            e1 = [pb[k] - pa[k] for k in range(3)]
            e2 = [pc[k] - pa[k] for k in range(3)]
            g = [e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2],
                 e1[0] * e2[1] - e1[1] * e2[0]]
            if math.sqrt(sum(x * x for x in g)) < 1e-12:
                degenerate += 1
                continue
            if nrm is not None:
                s = [nrm[a][k] + nrm[b][k] + nrm[c][k] for k in range(3)]
                if sum(g[k] * s[k] for k in range(3)) > 0:
                    agree += 1
        if degenerate:
            self.warn(what + ": %d degenerate triangles" % degenerate)
        if nrm is not None and ntri - degenerate:
            frac = agree / float(ntri - degenerate)
            if frac < 0.99:
                self.warn(what + ": only %.1f%% of triangles wind CCW w.r.t. their normals" %
                          (100 * frac))

    def check_image(self, i, im):
        uri = im.get("uri")
        if uri is None:
            if "bufferView" in im:
                self.ref("image %d" % i, im["bufferView"], "bufferViews")
            return
        if uri.startswith("data:"):
            return
        p = os.path.join(self.dir, uri)
        if not os.path.exists(p):
            self.err("image %d: missing file %s" % (i, uri))
            return
        with open(p, "rb") as f:
            data = f.read()
        if data[:8] == b"\x89PNG\r\n\x1a\n":
            off = 8
            while off + 12 <= len(data):
                (clen,) = struct.unpack_from(">I", data, off)
                body = data[off + 4: off + 8 + clen]
                (crc,) = struct.unpack_from(">I", data, off + 8 + clen)
                if zlib.crc32(body) & 0xFFFFFFFF != crc:
                    self.err("image %d (%s): bad CRC in chunk %r" % (i, uri, body[:4]))
                off += 12 + clen
                if body[:4] == b"IEND":
                    break

    def check_node_graph(self):
        nodes = self.doc.get("nodes", [])
        parent = {}
        for i, n in enumerate(nodes):
            for c in n.get("children", []):
                if c in parent:
                    self.err("node %d has two parents" % c)
                parent[c] = i
        for i in range(len(nodes)):
            seen, k = set(), i
            while k in parent:
                if k in seen:
                    self.err("node %d: cycle in the node hierarchy" % i)
                    break
                seen.add(k)
                k = parent[k]
        for si, s in enumerate(self.doc.get("scenes", [])):
            for ni in s.get("nodes", []):
                if self.ref("scene %d" % si, ni, "nodes") and ni in parent:
                    self.err("scene %d: root node %d has a parent" % (si, ni))

    def check_animation(self, ai, anim):
        samplers = anim.get("samplers", [])
        weights = {ch.get("sampler") for ch in anim.get("channels", [])
                   if ch.get("target", {}).get("path") == "weights"}
        for si, s in enumerate(samplers):
            what = "animation %d sampler %d" % (ai, si)
            if not (self.ref(what, s.get("input"), "accessors")
                    and self.ref(what, s.get("output"), "accessors")):
                continue
            iacc = self.doc["accessors"][s["input"]]
            if iacc.get("type") != "SCALAR" or iacc.get("componentType") != 5126:
                self.err(what + ": input must be FLOAT SCALAR")
            if "min" not in iacc or "max" not in iacc:
                self.err(what + ": input accessor lacks min/max")
            times = self.accessor(s["input"])
            outs = self.accessor(s["output"])
            if times is None or outs is None:
                continue
            times = [t[0] for t in times]
            if any(b <= a for a, b in zip(times, times[1:])):
                self.err(what + ": key times not strictly increasing")
            mult = 3 if s.get("interpolation") == "CUBICSPLINE" else 1
            if si in weights:  # one output per morph target per key
                if len(outs) % (mult * len(times)):
                    self.err(what + ": %d weight outputs for %d keys" % (len(outs), len(times)))
            elif len(outs) != mult * len(times):
                self.err(what + ": %d outputs for %d keys" % (len(outs), len(times)))
        for ci, ch in enumerate(anim.get("channels", [])):
            what = "animation %d channel %d" % (ai, ci)
            if not 0 <= ch.get("sampler", -1) < len(samplers):
                self.err(what + ": sampler out of range")
                continue
            tgt = ch.get("target", {})
            if "node" in tgt:
                self.ref(what, tgt["node"], "nodes")
            if tgt.get("path") == "rotation":
                oacc = self.doc["accessors"][samplers[ch["sampler"]]["output"]]
                if oacc.get("type") != "VEC4":
                    self.err(what + ": rotation output must be VEC4")
                    continue
                outs = self.accessor(samplers[ch["sampler"]]["output"])
                if outs and oacc.get("componentType") == 5126:
                    worst = max(abs(math.sqrt(sum(c * c for c in q)) - 1.0) for q in outs)
                    if worst > 5e-4:
                        self.err(what + ": rotation keys not unit quaternions (%.2e)" % worst)
                    if any(sum(a * b for a, b in zip(p, q)) < 0 for p, q in zip(outs, outs[1:])):
                        self.warn(what + ": consecutive keys in opposite hemispheres")

    def summary(self):
        d = self.doc
        mesh_nodes = [n for n in d.get("nodes", []) if "mesh" in n]
        lights = d.get("extensions", {}).get("KHR_lights_punctual", {}).get("lights", [])
        buf = sum(b.get("byteLength", 0) for b in d.get("buffers", []))
        status = "OK" if not self.errors else "%d ERRORS" % len(self.errors)
        return ("%s: %s - %d objects (%s), %d meshes, %d materials, %d triangles, %d vertices, "
                "%d cameras, %d lights on %d nodes, %d animations, %d file bytes, %d buffer bytes"
                % (os.path.basename(self.path), status, len(mesh_nodes),
                   ", ".join([n.get("name", "?") for n in mesh_nodes[:8]]
                             + (["..."] if len(mesh_nodes) > 8 else [])),
                   len(d.get("meshes", [])),
                   len(d.get("materials", [])), self.triangles, self.vertices,
                   len(d.get("cameras", [])), len(lights), self.light_nodes,
                   len(d.get("animations", [])), self.file_bytes, buf))


def main(argv):
    strict = "--strict" in argv
    files = [a for a in argv if not a.startswith("--")]
    if not files:
        print(__doc__.strip(), file=sys.stderr)
        return 2
    rc = 0
    for path in files:
        c = Checker(path, strict=strict or os.path.basename(path) == "still_life.gltf")
        try:
            c.load()
            c.run()
        except (OSError, ValueError, KeyError, TypeError, IndexError, AttributeError,
                struct.error) as e:  # malformed files: report, do not crash
            c.err("%s: %s" % ("struct.error" if isinstance(e, struct.error) else type(e).__name__, e))
            if not hasattr(c, "doc"):
                print("%s: cannot load: %s" % (path, e))
                rc = 1
                continue
            c.triangles = getattr(c, "triangles", 0)
            c.vertices = getattr(c, "vertices", 0)
            c.light_nodes = getattr(c, "light_nodes", 0)
            c.file_bytes = getattr(c, "file_bytes", 0)
        for w in c.warnings[:10]:
            print("  warning: " + w)
        if len(c.warnings) > 10:
            print("  (%d more warnings)" % (len(c.warnings) - 10))
        for e in c.errors:
            print("  error: " + e)
        print(c.summary())
        if c.errors:
            rc = 1
    return rc


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
