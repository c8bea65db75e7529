#!/usr/bin/env python3
"""Mitsuba 3 reference renders of jnd's Cornell box (scenes/cornell-box.gltf).

Self-contained: standard library + mitsuba (+ numpy, used only for the comparison
statistics). The glTF (.gltf + .bin) is parsed here, not by Mitsuba's importer, so that
every convention is explicit:

* glTF 2.0: Y up, metres, right-handed; a triangle's geometric normal is
  (p1 - p0) x (p2 - p0), the same rule Mitsuba uses for its face normals, so the
  triangles are handed over in the file's winding (flipped only under a mirroring node
  transform) and no vertex normals are given (flat shading = geometric normal). The
  file's NORMAL attribute is checked against the winding.
* Materials: metallic 0 / roughness 1 -> Mitsuba `diffuse` (one-sided, like jnd's mesh)
  with reflectance = baseColorFactor (linear Rec. 709 RGB). Anything else is refused.
* Emission (KHR_materials_emissive_strength): a one-sided Lambertian `area` emitter of
  radiance emissiveFactor x emissiveStrength per channel (cd/m^2 per channel), on the
  side the geometric normal faces; the emitter keeps its baseColorFactor as diffuse
  reflectance.
* Camera: the first node with a perspective camera. Its world transform gives the
  position, forward = M(0, 0, -1) and up = M(0, 1, 0). Mitsuba's `perspective` sensor
  looks down +Z of its to_world, so to_world = look_at(position, position + forward, up);
  fov = yfov in degrees about the 'y' axis; aspect = width / height, as jnd does.
* Film: `hdrfilm` 256 x 256, RGB float32, `box` reconstruction filter (each sample counts
  only in the pixel it falls in: the box-filtered pixel integral jnd computes).
* Integrator: `path`, max_depth -1 (unlimited), Russian roulette at its defaults
  (rr_depth 5). Sampler: `multijitter`. Variant: `scalar_rgb`.

Usage
  python3 make_cornell_reference.py                 # cornell-mitsuba-4096.exr (seed 1)
  python3 make_cornell_reference.py --sweep         # mitsuba-spp-N.exr, N = 1 .. 2048
                                                    # (seed 2), mitsuba-times.csv
  python3 make_cornell_reference.py --compare jnd.exr   # alignment / mean radiance check
Options: --spp, --seed, --threads, --scene, --out, --width, --height.

The reference is deterministic: fixed seed, scalar variant, and with the box filter each
sample lands in one pixel of one block, so the thread schedule cannot change a bit of
the result (checked by rendering twice and comparing bytes).
"""

import argparse
import csv
import json
import math
import os
import struct
import subprocess
import sys
import time

import drjit as dr
import mitsuba as mi

mi.set_variant("scalar_rgb")

HERE = os.path.dirname(os.path.abspath(__file__))
REFERENCE_SEED = 1
SWEEP_SEED = 2
SWEEP_SPP = [2**k for k in range(12)]  # 1, 2, 4, ..., 2048

# ---------------------------------------------------------------------------------------
# Small 4x4 matrix helpers (row-major lists of lists)
# ---------------------------------------------------------------------------------------


def mat_mul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(4)) for j in range(4)] for i in range(4)]


def mat_identity():
    return [[1.0 if i == j else 0.0 for j in range(4)] for i in range(4)]


def node_local_matrix(node):
    if "matrix" in node:
        m = node["matrix"]  # column-major
        return [[m[c * 4 + r] for c in range(4)] for r in range(4)]
    tx, ty, tz = node.get("translation", [0.0, 0.0, 0.0])
    qx, qy, qz, qw = node.get("rotation", [0.0, 0.0, 0.0, 1.0])
    sx, sy, sz = node.get("scale", [1.0, 1.0, 1.0])
    n = math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
    qx, qy, qz, qw = qx / n, qy / n, qz / n, qw / n
    r = [
        [1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qz * qw), 2 * (qx * qz + qy * qw)],
        [2 * (qx * qy + qz * qw), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qx * qw)],
        [2 * (qx * qz - qy * qw), 2 * (qy * qz + qx * qw), 1 - 2 * (qx * qx + qy * qy)],
    ]
    s = [sx, sy, sz]
    m = [[r[i][j] * s[j] for j in range(3)] + [[tx, ty, tz][i]] for i in range(3)]
    m.append([0.0, 0.0, 0.0, 1.0])
    return m


def transform_point(m, p):
    return [m[i][0] * p[0] + m[i][1] * p[1] + m[i][2] * p[2] + m[i][3] for i in range(3)]


def transform_vector(m, v):
    return [m[i][0] * v[0] + m[i][1] * v[1] + m[i][2] * v[2] for i in range(3)]


def det3(m):
    return (
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
        - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    )


def sub(a, b):
    return [a[0] - b[0], a[1] - b[1], a[2] - b[2]]


def cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def normalize(v):
    n = math.sqrt(dot(v, v))
    return [c / n for c in v]


def inverse_transpose3(m):
    a = [[m[i][j] for j in range(3)] for i in range(3)]
    d = det3(m)
    cof = [[0.0] * 3 for _ in range(3)]
    for i in range(3):
        for j in range(3):
            r = [x for x in range(3) if x != i]
            c = [x for x in range(3) if x != j]
            minor = a[r[0]][c[0]] * a[r[1]][c[1]] - a[r[0]][c[1]] * a[r[1]][c[0]]
            cof[i][j] = ((-1) ** (i + j)) * minor / d
    return cof  # (A^-1)^T = cofactor(A) / det(A)


# ---------------------------------------------------------------------------------------
# glTF reading
# ---------------------------------------------------------------------------------------

COMPONENT = {5120: ("b", 1), 5121: ("B", 1), 5122: ("h", 2), 5123: ("H", 2), 5125: ("I", 4), 5126: ("f", 4)}
NCOMP = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}


class Gltf:
    def __init__(self, path):
        self.path = path
        with open(path, "r", encoding="utf-8") as f:
            self.doc = json.load(f)
        if self.doc.get("extensionsRequired"):
            for e in self.doc["extensionsRequired"]:
                if e != "KHR_materials_emissive_strength":
                    raise SystemExit(f"{path}: required extension {e} is not supported")
        self.buffers = []
        for b in self.doc["buffers"]:
            uri = b["uri"]
            if uri.startswith("data:"):
                raise SystemExit("data URIs are not supported")
            with open(os.path.join(os.path.dirname(path), uri), "rb") as f:
                data = f.read()
            if len(data) < b["byteLength"]:
                raise SystemExit(f"{uri}: {len(data)} bytes, the glTF says {b['byteLength']}")
            self.buffers.append(data)

    def accessor(self, index):
        acc = self.doc["accessors"][index]
        if acc.get("sparse"):
            raise SystemExit("sparse accessors are not supported")
        view = self.doc["bufferViews"][acc["bufferView"]]
        fmt, size = COMPONENT[acc["componentType"]]
        n = NCOMP[acc["type"]]
        stride = view.get("byteStride", size * n)
        base = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
        data = self.buffers[view["buffer"]]
        out = []
        for i in range(acc["count"]):
            vals = struct.unpack_from("<" + fmt * n, data, base + i * stride)
            if acc.get("normalized"):
                raise SystemExit("normalized accessors are not supported")
            out.append(list(vals) if n > 1 else vals[0])
        return out

    def world_matrices(self):
        """World matrix of every node reachable from the default scene."""
        nodes = self.doc["nodes"]
        scene = self.doc["scenes"][self.doc.get("scene", 0)]
        world = {}
        stack = [(i, mat_identity()) for i in scene["nodes"]]
        while stack:
            i, parent = stack.pop()
            m = mat_mul(parent, node_local_matrix(nodes[i]))
            world[i] = m
            for c in nodes[i].get("children", []):
                stack.append((c, m))
        return world


def material_of(doc, index):
    """(reflectance rgb, emitted radiance rgb or None, name) of a glTF material."""
    m = doc["materials"][index] if index is not None else {}
    name = m.get("name", f"material {index}")
    pbr = m.get("pbrMetallicRoughness", {})
    rgba = pbr.get("baseColorFactor", [1.0, 1.0, 1.0, 1.0])
    metallic = pbr.get("metallicFactor", 1.0)
    roughness = pbr.get("roughnessFactor", 1.0)
    if "baseColorTexture" in pbr or "metallicRoughnessTexture" in pbr:
        raise SystemExit(f"material {name!r}: textures are not supported by this script")
    if metallic != 0.0 or roughness != 1.0:
        raise SystemExit(f"material {name!r}: only Lambertian (metallic 0, roughness 1) is supported")
    if m.get("doubleSided"):
        print(f"note: material {name!r} is doubleSided; rendered one-sided as jnd does", file=sys.stderr)
    strength = m.get("extensions", {}).get("KHR_materials_emissive_strength", {}).get("emissiveStrength", 1.0)
    e = [c * strength for c in m.get("emissiveFactor", [0.0, 0.0, 0.0])]
    return rgba[:3], (e if max(e) > 0.0 else None), name


def scene_geometry(g):
    """Triangles (world space, glTF winding) grouped by primitive, and the camera."""
    doc = g.doc
    world = g.world_matrices()
    prims = []
    camera = None
    for i in sorted(world):
        node = doc["nodes"][i]
        m = world[i]
        if "mesh" in node:
            mesh = doc["meshes"][node["mesh"]]
            flip = det3(m) < 0.0
            nrm_m = inverse_transpose3(m)
            for k, p in enumerate(mesh["primitives"]):
                if p.get("mode", 4) != 4:
                    raise SystemExit(f"mesh {mesh.get('name')!r} primitive {k}: not triangles")
                pos = [transform_point(m, v) for v in g.accessor(p["attributes"]["POSITION"])]
                idx = g.accessor(p["indices"]) if "indices" in p else list(range(len(pos)))
                nrm = None
                if "NORMAL" in p["attributes"]:
                    nrm = [normalize(transform_vector(nrm_m, v)) for v in g.accessor(p["attributes"]["NORMAL"])]
                tris = []
                for t in range(0, len(idx), 3):
                    a, b, c = idx[t], idx[t + 1], idx[t + 2]
                    if flip:
                        b, c = c, b
                    tri = [pos[a], pos[b], pos[c]]
                    n = cross(sub(tri[1], tri[0]), sub(tri[2], tri[0]))
                    if dot(n, n) == 0.0:
                        continue  # degenerate: no area, no light
                    if nrm is not None:
                        avg = [nrm[a][j] + nrm[b][j] + nrm[c][j] for j in range(3)]
                        if dot(avg, n) <= 0.0:
                            raise SystemExit(
                                f"mesh {mesh.get('name')!r}: NORMAL disagrees with the winding "
                                f"of triangle {t // 3}"
                            )
                    tris.append(tri)
                name = f"{mesh.get('name', node['mesh'])}/{k}"
                prims.append((name, tris, p.get("material")))
        if "camera" in node and camera is None:
            cam = doc["cameras"][node["camera"]]
            if cam["type"] != "perspective":
                raise SystemExit("only perspective cameras are supported")
            origin = transform_point(m, [0.0, 0.0, 0.0])
            forward = normalize(transform_vector(m, [0.0, 0.0, -1.0]))
            up = normalize(transform_vector(m, [0.0, 1.0, 0.0]))
            camera = {
                "name": node.get("name", cam.get("name")),
                "origin": origin,
                "forward": forward,
                "up": up,
                "yfov": cam["perspective"]["yfov"],
                "aspectRatio": cam["perspective"].get("aspectRatio"),
            }
    if camera is None:
        raise SystemExit("the scene has no camera")
    return prims, camera


# ---------------------------------------------------------------------------------------
# Mitsuba scene
# ---------------------------------------------------------------------------------------


def make_mesh(name, tris, bsdf, emitter):
    props = mi.Properties()
    props["bsdf"] = bsdf
    if emitter is not None:
        props["emitter"] = emitter
    mesh = mi.Mesh(name, 3 * len(tris), len(tris), props=props, has_vertex_normals=False, has_vertex_texcoords=False)
    params = mi.traverse(mesh)
    params["vertex_positions"] = [c for t in tris for v in t for c in v]
    params["faces"] = list(range(3 * len(tris)))
    params.update()
    return mesh


def build_scene(scene_path, width, height, spp, verbose=True):
    g = Gltf(scene_path)
    prims, cam = scene_geometry(g)
    d = {"type": "scene"}
    for k, (name, tris, mat) in enumerate(prims):
        rho, radiance, mat_name = material_of(g.doc, mat)
        bsdf = mi.load_dict({"type": "diffuse", "reflectance": {"type": "rgb", "value": rho}})
        emitter = None
        if radiance is not None:
            emitter = mi.load_dict({"type": "area", "radiance": {"type": "rgb", "value": radiance}})
        if verbose:
            area = sum(0.5 * math.sqrt(dot(n, n)) for n in (cross(sub(t[1], t[0]), sub(t[2], t[0])) for t in tris))
            extra = f", emits {radiance}" if radiance else ""
            print(f"  {name}: {len(tris)} triangles, {area:.6f} m^2, {mat_name} rho={rho}{extra}")
        d[f"mesh_{k:02d}"] = make_mesh(name, tris, bsdf, emitter)
    o, f, u = cam["origin"], cam["forward"], cam["up"]
    fov_deg = math.degrees(cam["yfov"])
    if verbose:
        print(f"  camera {cam['name']!r}: origin {o}, forward {f}, up {u}, yfov {cam['yfov']} rad = {fov_deg} deg")
        if cam["aspectRatio"] and abs(cam["aspectRatio"] - width / height) > 1e-6:
            print(f"  note: camera aspectRatio {cam['aspectRatio']} != width/height; using width/height (as jnd)")
    d["sensor"] = {
        "type": "perspective",
        "fov": fov_deg,
        "fov_axis": "y",
        "near_clip": 1e-3,
        "far_clip": 1e4,
        "to_world": mi.ScalarTransform4f.look_at(
            origin=o, target=[o[i] + f[i] for i in range(3)], up=u
        ),
        "film": {
            "type": "hdrfilm",
            "width": width,
            "height": height,
            "pixel_format": "rgb",
            "component_format": "float32",
            "rfilter": {"type": "box"},
        },
        "sampler": {"type": "multijitter", "sample_count": spp},
    }
    d["integrator"] = {"type": "path", "max_depth": -1}
    return mi.load_dict(d)


def render(scene, spp, seed):
    """Render; returns (image tensor, wall-clock seconds of the render call alone)."""
    t0 = time.perf_counter()
    img = mi.render(scene, spp=spp, seed=seed)
    return img, time.perf_counter() - t0


def actual_spp(scene):
    return scene.sensors()[0].sampler().sample_count()


def write_exr(path, img):
    bmp = mi.Bitmap(img, pixel_format=mi.Bitmap.PixelFormat.RGB)
    bmp.write(path)


# ---------------------------------------------------------------------------------------
# Quiet-machine check for the timed renders
# ---------------------------------------------------------------------------------------

HEAVY = ("rtrace", "oconv", "rpict", "cargo", "rustc", "jnd", "xtask", "python")


def heavy_processes():
    """Other processes that would steal CPU: the listed names, or anything above 20 % CPU."""
    out = subprocess.run(["ps", "-eo", "pid,ppid,pcpu,comm,args"], capture_output=True, text=True).stdout
    me = os.getpid()
    busy = []
    for line in out.splitlines()[1:]:
        parts = line.split(None, 4)
        if len(parts) < 4:
            continue
        pid, ppid, pcpu, comm = int(parts[0]), int(parts[1]), float(parts[2]), parts[3]
        args = parts[4] if len(parts) > 4 else ""
        if pid == me or ppid == me or comm in ("ps",):
            continue
        name_hit = any(h in comm for h in HEAVY)
        if name_hit or pcpu > 20.0:
            busy.append(f"{pid} {pcpu}% {comm} {args[:100]}")
    return busy


def wait_quiet(log, quiet_polls=2, poll=30):
    """Wait until the machine has been quiet for `quiet_polls` consecutive polls `poll` s
    apart: no heavy process at each poll, and between polls the machine's CPU use other
    than ours below 5 % of one core. Returns the seconds waited beyond the quiet period."""
    waited = 0.0
    quiet = 0
    while True:
        m0, c0 = machine_busy_seconds(), own_cpu_seconds()
        busy = heavy_processes()
        if not busy:
            quiet += 1
            if quiet >= quiet_polls:
                return waited
            time.sleep(poll)
            others = (machine_busy_seconds() - m0) - (own_cpu_seconds() - c0)
            if others > 0.05 * poll:
                quiet = 0
                msg = f"{time.strftime('%H:%M:%S')} other processes used {others:.1f} CPU s in {poll} s"
                log.write(msg + "\n")
                log.flush()
                waited += poll
            continue
        quiet = 0
        msg = f"{time.strftime('%H:%M:%S')} busy, waiting {poll} s: " + " | ".join(busy)
        print(msg, flush=True)
        log.write(msg + "\n")
        log.flush()
        time.sleep(poll)
        waited += poll


def machine_busy_seconds():
    """CPU seconds spent so far by the whole machine (all cores), from /proc/stat."""
    with open("/proc/stat") as f:
        v = [int(x) for x in f.readline().split()[1:]]
    user, nice, system, idle, iowait, irq, softirq, steal = (v + [0] * 8)[:8]
    return (user + nice + system + irq + softirq + steal) / os.sysconf("SC_CLK_TCK")


def own_cpu_seconds():
    t = os.times()
    return t.user + t.system


def timed_render_on_quiet_machine(scene, spp, seed, log):
    """Render when no other heavy process runs; repeat if anything else took CPU meanwhile.

    Returns (image, seconds, waited seconds, retries, own CPU / wall)."""
    waited, retries = 0.0, 0
    while True:
        waited += wait_quiet(log)
        m0, c0 = machine_busy_seconds(), own_cpu_seconds()
        img, t = render(scene, spp, seed)
        m1, c1 = machine_busy_seconds(), own_cpu_seconds()
        others = (m1 - m0) - (c1 - c0)  # CPU seconds that other processes used meanwhile
        busy = heavy_processes()
        if others <= 0.03 + 0.03 * t and not busy:
            return img, t, waited, retries, (c1 - c0) / t
        retries += 1
        msg = (f"{time.strftime('%H:%M:%S')} spp {spp}: render of {t:.3f} s disturbed "
               f"(other processes used {others:.2f} CPU s; now running: {busy}); again")
        print(msg, flush=True)
        log.write(msg + "\n")
        log.flush()


# ---------------------------------------------------------------------------------------
# Comparison with jnd
# ---------------------------------------------------------------------------------------


def read_rgb(path):
    import numpy as np

    bmp = mi.Bitmap(path)
    layers = dict(bmp.split())
    if "beauty" in layers:
        bmp = layers["beauty"]
    elif len(layers) == 1:
        (bmp,) = layers.values()
        name = bmp.metadata().get("name") if hasattr(bmp.metadata(), "get") else None
        if name not in (None, "beauty"):
            raise SystemExit(f"{path}: first part is {name!r}, not 'beauty'")
    bmp = bmp.convert(mi.Bitmap.PixelFormat.RGB, mi.Struct.Type.Float32, srgb_gamma=False)
    return np.array(bmp, dtype=np.float64)


def compare(ref_path, jnd_path):
    import numpy as np

    a = read_rgb(ref_path)
    b = read_rgb(jnd_path)
    print(f"{ref_path} vs {jnd_path}: shapes {a.shape} {b.shape}")
    for name, img in (("mitsuba", a), ("jnd", b)):
        m = img.reshape(-1, 3).mean(0)
        lum = 0.2126 * m[0] + 0.7152 * m[1] + 0.0722 * m[2]
        print(f"  {name:8s} mean RGB = {m[0]:.4f} {m[1]:.4f} {m[2]:.4f}  mean luminance {lum:.4f}")
    ma, mb = a.reshape(-1, 3).mean(0), b.reshape(-1, 3).mean(0)
    print("  jnd / mitsuba per channel:", " ".join(f"{x:.4f}" for x in mb / ma))

    def lum(img):
        return 0.2126 * img[..., 0] + 0.7152 * img[..., 1] + 0.0722 * img[..., 2]

    la, lb = lum(a), lum(b)
    # Edge profiles: the mean absolute gradient of log luminance, over rows (a function of x)
    # and over columns (a function of y); their cross-correlation peak (sub-pixel, parabolic)
    # gives the shift between the two images.
    def profiles(l):
        ll = np.log(np.maximum(l, 1e-6))
        gx = np.abs(np.diff(ll, axis=1)).mean(0)
        gy = np.abs(np.diff(ll, axis=0)).mean(1)
        return gx, gy

    def shift(p, q):
        p = p - p.mean()
        q = q - q.mean()
        lags = range(-5, 6)
        c = [np.sum(p[max(0, k) : len(p) + min(0, k)] * q[max(0, -k) : len(q) + min(0, -k)]) for k in lags]
        i = int(np.argmax(c))
        if 0 < i < len(c) - 1:
            y0, y1, y2 = c[i - 1], c[i], c[i + 1]
            frac = 0.5 * (y0 - y2) / (y0 - 2 * y1 + y2)
        else:
            frac = 0.0
        return list(lags)[i] + frac

    gxa, gya = profiles(la)
    gxb, gyb = profiles(lb)
    print(f"  edge-profile shift (jnd relative to mitsuba): x {shift(gxb, gxa):+.3f} px, y {shift(gyb, gya):+.3f} px")
    for name, img in (("mitsuba", a), ("jnd", b)):
        gx, gy = profiles(lum(img))
        print(f"  {name:8s} mean |d log L/dx| {gx.mean():.5f}, mean |d log L/dy| {gy.mean():.5f}")
    light_edges(a, b)
    return a, b


def light_edges(a, b, scene_path=os.path.join(HERE, "cornell-box.gltf")):
    """Sub-pixel edges of the light's image, from the partial coverage of its border pixels
    (red channel), against the analytic projection with jnd's camera formula."""
    import numpy as np

    g = Gltf(scene_path)
    prims, cam = scene_geometry(g)
    H, W = a.shape[:2]
    o, f, u = cam["origin"], cam["forward"], cam["up"]
    r = cross(f, u)
    t = math.tan(cam["yfov"] / 2)
    aspect = W / H

    def project(p):
        d = sub(p, o)
        z = dot(d, f)
        return ((dot(d, r) / z) / (t * aspect) + 1) * W / 2, (1 - (dot(d, u) / z) / t) * H / 2

    light = [tris for name, tris, mat in prims if material_of(g.doc, mat)[1] is not None][0]
    corners = {tuple(v) for tri in light for v in tri}
    pts = [project(list(c)) for c in corners]
    top = min(p[1] for p in pts)
    bottom = max(p[1] for p in pts)
    # The light's two slanted sides in the image: the left pair and the right pair of corners.
    by_x = sorted(pts)
    left_pair, right_pair = by_x[:2], by_x[2:]

    def x_at(pair, y):
        (x0, y0), (x1, y1) = pair
        return x0 + (x1 - x0) * (y - y0) / (y1 - y0)

    rows = range(int(math.ceil(top)) + 1, int(math.floor(bottom)) - 1)
    cols = range(int(math.ceil(max(left_pair[0][0], left_pair[1][0]))) + 2,
                 int(math.floor(min(right_pair[0][0], right_pair[1][0]))) - 2)
    y_lo, y_hi = int(top) - 6, int(bottom) + 7
    x_lo, x_hi = int(by_x[0][0]) - 6, int(by_x[-1][0]) + 7

    def measure(img):
        R = img[y_lo:y_hi, x_lo:x_hi, 0]
        bg = float(np.median(R[R < 0.05 * R.max()]))
        full = float(np.median(R[R > 0.9 * R.max()]))
        c = np.clip((R - bg) / (full - bg), 0.0, 1.0)
        ys = np.arange(y_lo, y_hi) + 0.5
        xs = np.arange(x_lo, x_hi) + 0.5
        cc = c[:, [k - x_lo for k in cols]]
        T = cc.sum(0)
        cen = (cc * ys[:, None]).sum(0) / T
        tops, bots = (cen - T / 2).mean(), (cen + T / 2).mean()
        rr = c[[k - y_lo for k in rows], :]
        T = rr.sum(1)
        cen = (rr * xs[None, :]).sum(1) / T
        lefts, rights = cen - T / 2, cen + T / 2
        return tops, bots, lefts, rights, bg, full

    exp_l = np.array([x_at(left_pair, k + 0.5) for k in rows])
    exp_r = np.array([x_at(right_pair, k + 0.5) for k in rows])
    print(f"  light edges (px; analytic with jnd's camera formula: top {top:.3f}, bottom {bottom:.3f}, "
          f"left {exp_l.mean():.3f}, right {exp_r.mean():.3f} averaged over rows {rows.start}..{rows.stop - 1})")
    for name, img in (("mitsuba", a), ("jnd", b)):
        tp, bt, lf, rt, bg, full = measure(img)
        print(f"  {name:8s} top {tp:.3f} ({tp - top:+.3f}), bottom {bt:.3f} ({bt - bottom:+.3f}), "
              f"left {lf.mean():.3f} ({(lf - exp_l).mean():+.3f}), right {rt.mean():.3f} ({(rt - exp_r).mean():+.3f}); "
              f"light pixel R {full:.1f}, ceiling around it R {bg:.2f}")


# ---------------------------------------------------------------------------------------


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scene", default=os.path.join(HERE, "cornell-box.gltf"))
    ap.add_argument("--width", type=int, default=256)
    ap.add_argument("--height", type=int, default=256)
    ap.add_argument("--spp", type=int, default=4096)
    ap.add_argument("--seed", type=int, default=None)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--out", default=None)
    ap.add_argument("--sweep", action="store_true", help="time-to-quality sweep, spp 1 .. 2048")
    ap.add_argument("--no-wait", action="store_true", help="sweep without waiting for a quiet machine")
    ap.add_argument("--compare", metavar="JND_EXR", help="compare the reference with jnd's image")
    args = ap.parse_args()

    if args.compare:
        compare(args.out or os.path.join(HERE, f"cornell-mitsuba-{args.spp}.exr"), args.compare)
        return

    dr.set_thread_count(args.threads)
    mi.set_log_level(mi.LogLevel.Warn)
    print(f"Mitsuba {mi.__version__}, drjit {dr.__version__}, variant {mi.variant()}, threads {dr.thread_count()}")

    if not args.sweep:
        seed = REFERENCE_SEED if args.seed is None else args.seed
        out = args.out or os.path.join(HERE, f"cornell-mitsuba-{args.spp}.exr")
        t0 = time.perf_counter()
        scene = build_scene(args.scene, args.width, args.height, args.spp)
        t_load = time.perf_counter() - t0
        if not args.no_wait:  # not timed; waits only so as not to disturb others' timings
            wait_quiet(open(os.devnull, "w"))
        img, t = render(scene, args.spp, seed)
        write_exr(out, img)
        print(f"wrote {out}: {actual_spp(scene)} spp, seed {seed}, load {t_load:.3f} s, render {t:.2f} s")
        return

    seed = SWEEP_SEED if args.seed is None else args.seed
    log = open(os.path.join(HERE, "sweep-wait.log"), "a")
    log.write(f"--- sweep started {time.strftime('%Y-%m-%d %H:%M:%S')}\n")
    rows = []
    total_wait, total_retries = 0.0, 0
    # One untimed warm-up render, so that no timed render pays for first-use costs.
    render(build_scene(args.scene, args.width, args.height, 1, verbose=False), 1, seed + 1000)
    for n in SWEEP_SPP:
        t0 = time.perf_counter()
        scene = build_scene(args.scene, args.width, args.height, n, verbose=False)
        t_load = time.perf_counter() - t0
        if args.no_wait:
            img, t = render(scene, n, seed)
            waited, retries, util = 0.0, 0, float("nan")
        else:
            img, t, waited, retries, util = timed_render_on_quiet_machine(scene, n, seed, log)
        total_wait += waited
        total_retries += retries
        write_exr(os.path.join(HERE, f"mitsuba-spp-{n}.exr"), img)
        rows.append((n, actual_spp(scene), t, t_load, util, waited, retries))
        msg = (f"spp {n} (sampler: {actual_spp(scene)}): render {t:.3f} s, scene load {t_load:.3f} s, "
               f"own CPU/wall {util:.2f}, waited {waited:.0f} s, retries {retries}")
        print(msg, flush=True)
        log.write(msg + "\n")
        log.flush()
    log.write(f"waited {total_wait:.0f} s in all, {total_retries} disturbed renders redone\n")
    with open(os.path.join(HERE, "mitsuba-times.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["spp", "seconds"])
        for n, _, t, *_ in rows:
            w.writerow([n, f"{t:.4f}"])
    with open(os.path.join(HERE, "mitsuba-times-detail.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["spp", "sampler_spp", "seconds", "load_seconds", "cpu_per_wall", "waited_s", "retries"])
        for n, a, t, l, u, wt, r in rows:
            w.writerow([n, a, f"{t:.4f}", f"{l:.4f}", f"{u:.3f}", f"{wt:.0f}", r])
    print(f"waited {total_wait:.0f} s for a quiet machine")


if __name__ == "__main__":
    main()
