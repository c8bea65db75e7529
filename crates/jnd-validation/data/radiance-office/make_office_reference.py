#!/usr/bin/env python3
"""Radiance reference illuminance for the jnd office validation scene.

Self-contained: Python standard library + pyradiance (which bundles the Radiance
binaries: oconv, rtrace, ies2rad, xform).  Run from anywhere; everything is read from
and written to the directory of this script:

    office.gltf, office.bin, office-downlight.ies, office-sensors.csv   (inputs, copies)
    office-materials-geometry.rad   glTF meshes -> Radiance polygons
    office-lights.rad               point light, spot (brightfunc), luminous panel
    office-downlights.rad           ies2rad output placed by xform, one per glTF node
    ies-office-downlight.rad/.dat   raw ies2rad output (the profile, untransformed)
    spot.cal                        the glTF KHR_lights_punctual spot falloff
    office.oct                      octree
    radiance-office.csv             the reference (mean over runs, spread, direct-only)
    runs/                           raw rtrace output of every run

Conventions (see REPORT.md): glTF coordinates are used unchanged as Radiance
coordinates (both right-handed; Radiance has no built-in 'up' that matters for
rtrace -I).  Radiance radiance = (cd/m^2) / 179 and lux = 179 * irradiance, the same
luminous efficacy ies2rad uses (WHTEFFICACY = 179), so the convention cancels exactly.

Usage:
    python3 make_office_reference.py                  # scene + direct run + reference runs
    python3 make_office_reference.py --scene-only     # write the scene and octree only
    python3 make_office_reference.py --checks         # analytic sanity checks (a), (b)
    python3 make_office_reference.py --moderate       # one ~1 % run, compared to the reference
"""

import argparse
import datetime
import json
import math
import os
import shutil
import statistics
import struct
import subprocess
import sys
import time

import pyradiance  # noqa: F401  (sets PATH and RAYPATH to the bundled binaries and lib/)

HERE = os.path.dirname(os.path.abspath(__file__))
GLTF = "office.gltf"
SENSORS = "office-sensors.csv"
EFFICACY = 179.0            # lm/W, Radiance's white-light efficacy (ies2rad's WHTEFFICACY)
POINT_RADIUS = 0.0005       # m, sphere standing in for a KHR_lights_punctual light (as ies2rad's 1 mm)
PANEL_SPLIT = 2             # a rectangular emitter is split into PANEL_SPLIT^2 light sources

# Direct-light options shared by every run (justified in REPORT.md).
def direct_opts(dr=3):
    return ["-dj", "1", "-ds", "0.02", "-dt", "0", "-dc", "1", "-dr", str(dr), "-dp", "0",
            "-dv+", "-st", "0", "-ss", "1"]


DIRECT_OPTS = direct_opts()
# Reference indirect options: pure Monte Carlo path tracing, no irradiance cache.
REF_AB = 16
REF_AD = 6144
REF_LW = 1e-6
REF_RUNS = 8
DIRECT_REPEATS = int(os.environ.get("DIRECT_REPEATS", 1024))
CHECK_REPEATS = 256


def ref_opts(ab=REF_AB, ad=REF_AD, lw=REF_LW):
    return ["-aa", "0", "-ab", str(ab), "-ad", str(ad), "-as", "0", "-lr", "0", "-lw", "%g" % lw,
            "-av", "0", "0", "0", "-aw", "0", "-u+"]


# ----------------------------------------------------------------------------- glTF

COMPONENTS = {5120: ("b", 1), 5121: ("B", 1), 5122: ("h", 2), 5123: ("H", 2), 5125: ("I", 4),
              5126: ("f", 4)}
NCOMP = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}


def read_accessor(doc, buffers, index):
    acc = doc["accessors"][index]
    view = doc["bufferViews"][acc["bufferView"]]
    data = buffers[view["buffer"]]
    fmt, size = COMPONENTS[acc["componentType"]]
    n = NCOMP[acc["type"]]
    stride = view.get("byteStride") or size * n
    base = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
    out = []
    for i in range(acc["count"]):
        vals = struct.unpack_from("<%d%s" % (n, fmt), data, base + i * stride)
        out.append(vals if n > 1 else vals[0])
    return out


def mat_mul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(4)) for j in range(4)] for i in range(4)]


def quat_matrix(q):
    x, y, z, w = q
    n = math.sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x / n, y / n, z / n, w / n
    return [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]


def node_matrix(node):
    if "matrix" in node:
        m = node["matrix"]  # column-major
        return [[m[c * 4 + r] for c in range(4)] for r in range(4)]
    t = node.get("translation", [0, 0, 0])
    r = quat_matrix(node.get("rotation", [0, 0, 0, 1]))
    s = node.get("scale", [1, 1, 1])
    return [[r[i][0] * s[0], r[i][1] * s[1], r[i][2] * s[2], t[i]] for i in range(3)] + [[0, 0, 0, 1]]


def apply(m, p, w=1.0):
    return [m[i][0] * p[0] + m[i][1] * p[1] + m[i][2] * p[2] + m[i][3] * w for i in range(3)]


def sub(a, b):
    return [a[0] - b[0], a[1] - b[1], a[2] - b[2]]


def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def norm(a):
    return math.sqrt(dot(a, a))


def unit(a):
    n = norm(a)
    return [a[0] / n, a[1] / n, a[2] / n]


def load_scene(path):
    """World-space triangles per material, and the lights, of the glTF's default scene."""
    doc = json.load(open(path))
    base = os.path.dirname(path)
    buffers = [open(os.path.join(base, b["uri"]), "rb").read() for b in doc["buffers"]]
    tris_by_mat = {}
    lights = []
    punctual = doc.get("extensions", {}).get("KHR_lights_punctual", {}).get("lights", [])
    ies_profiles = doc.get("extensions", {}).get("EXT_lights_ies", {}).get("lights", [])

    def visit(ni, parent):
        node = doc["nodes"][ni]
        m = mat_mul(parent, node_matrix(node))
        if "mesh" in node:
            det = (m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
                   - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
                   + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]))
            for prim in doc["meshes"][node["mesh"]]["primitives"]:
                if prim.get("mode", 4) != 4:
                    raise SystemExit("only triangle primitives are supported")
                pos = [apply(m, p) for p in read_accessor(doc, buffers, prim["attributes"]["POSITION"])]
                idx = (read_accessor(doc, buffers, prim["indices"]) if "indices" in prim
                       else list(range(len(pos))))
                out = tris_by_mat.setdefault(prim.get("material"), [])
                for k in range(0, len(idx), 3):
                    t = [pos[idx[k]], pos[idx[k + 1]], pos[idx[k + 2]]]
                    if det < 0:  # a mirroring transform flips the winding
                        t = [t[0], t[2], t[1]]
                    out.append(t)
        ext = node.get("extensions", {})
        rot = [[m[i][j] for j in range(3)] for i in range(3)]
        # Lights ignore node scale: orthonormalise the columns.
        cols = [unit([rot[0][j], rot[1][j], rot[2][j]]) for j in range(3)]
        rot = [[cols[j][i] for j in range(3)] for i in range(3)]
        pos = [m[0][3], m[1][3], m[2][3]]
        if "KHR_lights_punctual" in ext:
            light = dict(punctual[ext["KHR_lights_punctual"]["light"]])
            light.update(node_name=node.get("name", ""), position=pos, rotation=rot)
            lights.append(light)
        if "EXT_lights_ies" in ext:
            e = ext["EXT_lights_ies"]
            lights.append({"type": "ies", "profile": ies_profiles[e["light"]],
                           "multiplier": e.get("multiplier", 1.0), "color": e.get("color", [1, 1, 1]),
                           "node_name": node.get("name", ""), "position": pos, "rotation": rot})
        for c in node.get("children", []):
            visit(c, m)

    ident = [[1.0 if i == j else 0.0 for j in range(4)] for i in range(4)]
    for ni in doc["scenes"][doc.get("scene", 0)]["nodes"]:
        visit(ni, ident)
    return doc, tris_by_mat, lights


def classify(mat):
    """('light', L_rgb) | ('mirror', rgb) | ('lambert', rgb) for a glTF material."""
    pbr = mat.get("pbrMetallicRoughness", {})
    base = pbr.get("baseColorFactor", [1, 1, 1, 1])[:3]
    metallic = pbr.get("metallicFactor", 1.0)
    rough = pbr.get("roughnessFactor", 1.0)
    emis = mat.get("emissiveFactor", [0, 0, 0])
    strength = mat.get("extensions", {}).get("KHR_materials_emissive_strength", {}).get("emissiveStrength", 1.0)
    if max(emis) > 0:
        if max(base) > 0:
            raise SystemExit("an emitter with non-zero reflectance cannot be a Radiance 'light'")
        return "light", [e * strength for e in emis]
    if metallic == 1.0 and rough == 0.0:
        return "mirror", base
    if metallic == 0.0 and rough == 1.0:
        return "lambert", base
    raise SystemExit("material %r is neither Lambertian nor a perfect mirror" % mat.get("name"))


def merge_pairs(tris):
    """Pairs of coplanar triangles sharing an edge -> convex planar quads (exactly the same
    surface, one Radiance polygon: one light source / one virtual-source mirror instead of
    two).  Unpaired triangles are returned as they are."""
    out, used = [], [False] * len(tris)
    key = lambda p: tuple(round(c, 9) for c in p)
    for i, t in enumerate(tris):
        if used[i]:
            continue
        ni = unit(cross(sub(t[1], t[0]), sub(t[2], t[0])))
        for j in range(i + 1, len(tris)):
            if used[j]:
                continue
            u = tris[j]
            nj = unit(cross(sub(u[1], u[0]), sub(u[2], u[0])))
            if dot(ni, nj) < 1 - 1e-9:
                continue
            ks = {key(p) for p in u}
            for e in range(3):
                a, b, c = t[e], t[(e + 1) % 3], t[(e + 2) % 3]
                if key(a) in ks and key(b) in ks:
                    d = [p for p in u if key(p) not in (key(a), key(b))]
                    if len(d) != 1:
                        continue
                    quad = [a, d[0], b, c]
                    # convex and consistently wound?
                    if all(dot(cross(sub(quad[(k + 1) % 4], quad[k]), sub(quad[(k + 2) % 4], quad[(k + 1) % 4])), ni) > 0
                           for k in range(4)):
                        out.append(quad)
                        used[i] = used[j] = True
                    break
            if used[i]:
                break
        if not used[i]:
            out.append(t)
            used[i] = True
    return out


def split_parallelogram(quad, n):
    p0, p1, p2, p3 = quad
    e1, e2 = sub(p1, p0), sub(p3, p0)
    if norm(sub(sub(p2, p0), [e1[k] + e2[k] for k in range(3)])) > 1e-6 or n <= 1:
        return [quad]
    at = lambda u, v: [p0[k] + u / n * e1[k] + v / n * e2[k] for k in range(3)]
    return [[at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)] for i in range(n) for j in range(n)]


def poly(mod, name, pts):
    s = "%s polygon %s\n0\n0\n%d\n" % (mod, name, 3 * len(pts))
    return s + "".join("\t%.9g %.9g %.9g\n" % tuple(p) for p in pts)


def euler_for_xform(r):
    """Angles (deg) a, b, c with R = Rz(c) Ry(b) Rx(a), i.e. `xform -rx a -ry b -rz c`."""
    b = math.asin(max(-1.0, min(1.0, -r[2][0])))
    if abs(r[2][0]) < 1 - 1e-9:
        a = math.atan2(r[2][1], r[2][2])
        c = math.atan2(r[1][0], r[0][0])
    else:
        a, c = 0.0, math.atan2(-r[0][1], r[1][1])
    ca, sa, cb, sb, cc, sc = math.cos(a), math.sin(a), math.cos(b), math.sin(b), math.cos(c), math.sin(c)
    rx = [[1, 0, 0], [0, ca, -sa], [0, sa, ca]]
    ry = [[cb, 0, sb], [0, 1, 0], [-sb, 0, cb]]
    rz = [[cc, -sc, 0], [sc, cc, 0], [0, 0, 1]]
    m3 = lambda x, y: [[sum(x[i][k] * y[k][j] for k in range(3)) for j in range(3)] for i in range(3)]
    back = m3(rz, m3(ry, rx))
    err = max(abs(back[i][j] - r[i][j]) for i in range(3) for j in range(3))
    assert err < 1e-9, "Euler decomposition failed (%g)" % err
    return [math.degrees(a), math.degrees(b), math.degrees(c)]


SPOT_CAL = """{ spot.cal -- glTF KHR_lights_punctual spot falloff for a Radiance light source.
  a(theta) = clamp((cos(theta) - cos_outer) / (cos_inner - cos_outer), 0, 1)^2
  Use: brightfunc with real arguments
     A1 A2 A3  unit emission axis (world coordinates)
     A4        cos(outerConeAngle)
     A5        cos(innerConeAngle)
  (Dx,Dy,Dz) is the direction of the ray arriving at the source, so the emission
  direction is -D and cos(theta) = -D . axis. }
spot_cos = -(Dx*A1 + Dy*A2 + Dz*A3);
spot_t = (spot_cos - A4) / (A5 - A4);
spot_a = if(spot_t - 1, 1, if(spot_t, spot_t*spot_t, 0));
"""


def run(cmd, **kw):
    return subprocess.run(cmd, cwd=HERE, check=True, **kw)


def write_scene(only=None):
    """Writes the .rad files and office.oct.  `only` restricts the lights (for the checks):
    None = all; otherwise a set of glTF light node names (the panel is 'panel')."""
    doc, tris_by_mat, lights = load_scene(os.path.join(HERE, GLTF))
    geo, light_rad = [], []
    geo.append("# %s -> Radiance by make_office_reference.py; glTF coordinates (Y up, metres)\n" % GLTF)
    for mi, tris in sorted(tris_by_mat.items(), key=lambda kv: kv[0]):
        mat = doc["materials"][mi]
        kind, val = classify(mat)
        mname = "m%d" % mi
        if kind == "lambert":
            geo.append("\n# material %d %r: Lambertian\nvoid plastic %s\n0\n0\n5 %.9g %.9g %.9g 0 0\n\n"
                       % (mi, mat.get("name"), mname, *val))
            for k, t in enumerate(tris):
                geo.append(poly(mname, "%s.t%d" % (mname, k), t))
        elif kind == "mirror":
            geo.append("\n# material %d %r: perfect mirror, black behind (Radiance mirror)\n"
                       "void mirror %s\n0\n0\n3 %.9g %.9g %.9g\n\n" % (mi, mat.get("name"), mname, *val))
            for k, q in enumerate(merge_pairs(tris)):
                geo.append(poly(mname, "%s.q%d" % (mname, k), q))
        else:
            if only is not None and "panel" not in only:
                continue
            L = [v / EFFICACY for v in val]
            light_rad.append("\n# material %d %r: Lambertian emitter, %s cd/m2, front side only,\n"
                             "# reflectance 0; radiance = luminance / %g\nvoid light %s\n0\n0\n3 %.9g %.9g %.9g\n\n"
                             % (mi, mat.get("name"), val, EFFICACY, mname, *L))
            k = 0
            for q in merge_pairs(tris):
                for piece in (split_parallelogram(q, PANEL_SPLIT) if len(q) == 4 else [q]):
                    light_rad.append(poly(mname, "%s.p%d" % (mname, k), piece))
                    k += 1
    downlights = ["# EXT_lights_ies luminaires: ies2rad output placed by xform (see REPORT.md)\n"]
    ies_done = {}
    nspot = npoint = 0
    for li, light in enumerate(lights):
        if only is not None and light["node_name"] not in only:
            continue
        pos, rot = light["position"], light["rotation"]
        if light["type"] == "ies":
            key = (light["profile"]["uri"], light["multiplier"], tuple(light["color"]))
            if key not in ies_done:
                stem = "ies-" + os.path.splitext(os.path.basename(light["profile"]["uri"]))[0]
                if len(ies_done):
                    stem += "-%d" % len(ies_done)
                # -dm: metres; -t default -c: white, no lamp-table colour or depreciation;
                # -m: the node multiplier (the file's candela multiplier and ballast factor
                # are applied by ies2rad itself).
                run(["ies2rad", "-dm", "-t", "default", "-c", "%g" % light["color"][0], "%g" % light["color"][1],
                     "%g" % light["color"][2], "-m", "%.9g" % light["multiplier"], "-o", stem,
                     light["profile"]["uri"]])
                ies_done[key] = stem
            stem = ies_done[key]
            a, b, c = euler_for_xform(rot)
            cmd = ["xform", "-n", "dl%d" % li, "-rx", "%.12g" % a, "-ry", "%.12g" % b, "-rz", "%.12g" % c,
                   "-t", "%.9g" % pos[0], "%.9g" % pos[1], "%.9g" % pos[2], stem + ".rad"]
            out = run(cmd, capture_output=True, text=True).stdout
            # give each instance's modifiers their own names (Radiance would resolve the
            # repeated names correctly, to the latest definition, but this reads better)
            for suffix in ("_dist", "_light"):
                out = out.replace(stem + suffix, "dl%d.%s%s" % (li, stem, suffix))
            downlights.append("\n# node %r\n%s\n" % (light["node_name"], out))
            continue
        I = light["intensity"]
        col = light.get("color", [1, 1, 1])
        L = [I * ci / (math.pi * POINT_RADIUS ** 2) / EFFICACY for ci in col]
        if light["type"] == "point":
            name = "point%d" % npoint
            npoint += 1
            light_rad.append("\n# %r: isotropic point light %g cd, a sphere of r = %g m, I = L pi r^2\n"
                             "void light %s.mat\n0\n0\n3 %.9g %.9g %.9g\n\n%s.mat sphere %s\n0\n0\n4 %.9g %.9g %.9g %g\n"
                             % (light["node_name"], I, POINT_RADIUS, name, *L, name, name, *pos, POINT_RADIUS))
        elif light["type"] == "spot":
            name = "spot%d" % nspot
            nspot += 1
            axis = unit([-rot[0][2], -rot[1][2], -rot[2][2]])  # node's -Z
            spot = light.get("spot", {})
            ci = math.cos(spot.get("innerConeAngle", 0.0))
            co = math.cos(spot.get("outerConeAngle", math.pi / 4))
            light_rad.append("\n# %r: spot %g cd on the axis %s, inner/outer %g/%g rad,\n"
                             "# a(theta) = clamp((cos t - cos o)/(cos i - cos o), 0, 1)^2 (spot.cal)\n"
                             "void brightfunc %s.fall\n2 spot_a spot.cal\n0\n5 %.12g %.12g %.12g %.12g %.12g\n\n"
                             "%s.fall light %s.mat\n0\n0\n3 %.9g %.9g %.9g\n\n%s.mat sphere %s\n0\n0\n4 %.9g %.9g %.9g %g\n"
                             % (light["node_name"], I, ["%.6f" % v for v in axis], spot.get("innerConeAngle", 0.0),
                                spot.get("outerConeAngle", math.pi / 4), name, *axis, co, ci,
                                name, name, *L, name, name, *pos, POINT_RADIUS))
        else:
            raise SystemExit("unsupported light type %r" % light["type"])
    open(os.path.join(HERE, "spot.cal"), "w").write(SPOT_CAL)
    suffix = "" if only is None else "-" + "-".join(sorted(only)).replace(" ", "_")
    files = {"office-materials-geometry.rad": "".join(geo), "office-lights%s.rad" % suffix: "".join(light_rad),
             "office-downlights%s.rad" % suffix: "".join(downlights)}
    for name, text in files.items():
        open(os.path.join(HERE, name), "w").write(text)
    octname = "office%s.oct" % suffix
    with open(os.path.join(HERE, octname), "wb") as f:
        run(["oconv"] + list(files), stdout=f)
    return octname, list(files), lights


# ----------------------------------------------------------------------------- rtrace

def read_sensors():
    rows = []
    with open(os.path.join(HERE, SENSORS)) as f:
        header = f.readline().strip().split(",")
        assert header == ["x", "y", "z", "nx", "ny", "nz"], header
        for line in f:
            if line.strip():
                rows.append([float(v) for v in line.split(",")])
    return rows


def rtrace_lux(octree, opts, sensors, nproc=2, tag=None):
    """Runs rtrace -I -h; returns (lux list, wall seconds, command)."""
    cmd = ["rtrace", "-I", "-h", "-n", str(nproc)] + opts + [octree]
    inp = "".join("%r %r %r %r %r %r\n" % tuple(s) for s in sensors)
    t0 = time.time()
    out = run(cmd, input=inp, capture_output=True, text=True).stdout
    dt = time.time() - t0
    lux = []
    for line in out.split("\n"):
        if line.strip():
            r, g, b = (float(v) for v in line.split())
            y = 0.265074126 * r + 0.670114631 * g + 0.064811243 * b
            assert abs(r - g) <= 1e-5 * max(y, 1e-30) + 1e-30 and abs(b - g) <= 1e-5 * max(y, 1e-30) + 1e-30, line
            lux.append(EFFICACY * y)
    assert len(lux) == len(sensors), (len(lux), len(sensors))
    if tag:
        os.makedirs(os.path.join(HERE, "runs"), exist_ok=True)
        with open(os.path.join(HERE, "runs", tag + ".txt"), "w") as f:
            f.write("# %s\n# started %s, %.1f s\n" % (" ".join(cmd), datetime.datetime.fromtimestamp(t0).isoformat(), dt))
            f.write(out)
    return lux, dt, cmd


def rtrace_mean(octree, opts, sensors, k, nproc=2):
    """Mean and standard error over k repeats of every sensor in one run."""
    lux, dt, cmd = rtrace_lux(octree, opts, [s for s in sensors for _ in range(k)], nproc=nproc)
    mean = [statistics.fmean(lux[i * k:(i + 1) * k]) for i in range(len(sensors))]
    se = [statistics.stdev(lux[i * k:(i + 1) * k]) / math.sqrt(k) for i in range(len(sensors))]
    return mean, se, cmd


def radiance_version():
    return subprocess.run(["rtrace", "-version"], capture_output=True, text=True).stdout.strip()


def reference(args):
    octree, rads, _ = write_scene()
    sensors = read_sensors()
    # Direct only: -dj 1 makes the source sampling unbiased but random, so every sensor is
    # traced DIRECT_REPEATS times in one run (the random stream runs on, so the repeats are
    # independent samples) and averaged.
    rep = [s for s in sensors for _ in range(DIRECT_REPEATS)]
    dall, tdir, dcmd = rtrace_lux(octree, ["-ab", "0"] + DIRECT_OPTS, rep, tag="direct")
    direct, direct_se = [], []
    for i in range(len(sensors)):
        v = dall[i * DIRECT_REPEATS:(i + 1) * DIRECT_REPEATS]
        direct.append(statistics.fmean(v))
        direct_se.append(statistics.stdev(v) / math.sqrt(len(v)))
    print("direct-only run: %.1f s" % tdir, flush=True)
    opts = ref_opts(args.ab, args.ad, args.lw) + DIRECT_OPTS
    runs, times, starts = [], [], []
    for k in range(args.runs):
        # rtrace -u+ seeds its generator with time(0) (seconds) at start-up, and each
        # -n child re-seeds from the parent's stream: make sure every run starts in a new
        # second so that no two runs share a seed.
        if starts:
            while int(time.time()) <= starts[-1]:
                time.sleep(0.05)
        starts.append(int(time.time()))
        lux, dt, cmd = rtrace_lux(octree, opts, sensors, tag="ref-%02d" % k)
        runs.append(lux)
        times.append(dt)
        print("run %d/%d: %.1f s, seed second %d" % (k + 1, args.runs, dt, starts[-1]), flush=True)
    summary = {"runs": runs, "times": times, "seeds": starts, "direct": direct, "direct_se": direct_se,
               "direct_time": tdir, "cmd": cmd, "direct_cmd": dcmd, "rads": rads, "octree": octree,
               "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")}
    with open(os.path.join(HERE, "runs", "summary.json"), "w") as f:
        json.dump(summary, f, indent=1)
    write_csv(summary)


def write_csv(summary):
    """radiance-office.csv from the runs (also: --csv-only, from runs/summary.json)."""
    runs, times, starts = summary["runs"], summary["times"], summary["seeds"]
    direct, direct_se, cmd, dcmd = summary["direct"], summary["direct_se"], summary["cmd"], summary["direct_cmd"]
    rads, octree = summary["rads"], summary["octree"]
    sensors = read_sensors()
    for a in range(len(runs)):
        for b in range(a):
            assert runs[a] != runs[b], "runs %d and %d are identical: not independent" % (a, b)
    n = len(runs)
    mean = [statistics.fmean(col) for col in zip(*runs)]
    sd = [statistics.stdev(col) for col in zip(*runs)]
    sem = [s / math.sqrt(n) for s in sd]
    lit = [i for i, m in enumerate(mean) if m > 0.01]  # the sensor inside the cabinet gets ~1e-5 lux
    dark = [i for i in range(len(mean)) if i not in lit]
    rel = [sd[i] / mean[i] for i in lit]
    hdr = [
        "Radiance reference illuminance for %s (+ office.bin, office-downlight.ies), sensors %s" % (GLTF, SENSORS),
        "written by make_office_reference.py; runs finished %s (UTC)" % summary["date"],
        "Radiance: %s (pyradiance %s, binaries bundled in the wheel)" % (radiance_version(), pyradiance.__version__),
        "scene files: %s, spot.cal, ies2rad output ies-office-downlight.rad/.dat; octree: oconv %s > %s"
        % (", ".join(rads), " ".join(rads), octree),
        "units: lux = 179 * (0.265 R + 0.670 G + 0.065 B) of rtrace -I irradiance (grey scene: R = G = B);",
        "  Radiance lights have radiance (cd/m^2)/179, so the efficacy cancels exactly",
        "lux: mean over %d independent runs of: %s < sensors" % (n, " ".join(cmd)),
        "  each sensor line: x y z nx ny nz (origin = position, direction = normal)",
        "  runs made independent by rtrace's -u+ seeding from time(0): each started in a different second"
        " (seeds %s)" % " ".join(str(s) for s in starts),
        "  wall time per run: %s s; total %.0f s (-n 2 gave no parallelism for 47 rays: ~1 core busy)"
        % (" ".join("%.0f" % t for t in times), sum(times)),
        "spread_lux: STANDARD DEVIATION across the %d runs (one run's uncertainty); the standard error of"
        " the mean lux is spread_lux / sqrt(%d)" % (n, n),
        "direct_lux: mean of %d samples per sensor (each sensor line repeated %d times in one run) of: %s"
        % (DIRECT_REPEATS, DIRECT_REPEATS, " ".join(dcmd)),
        "  direct = light from the sources with no diffuse bounce, INCLUDING source->mirror->sensor"
        " (Radiance virtual sources, -dr); max standard error/direct_lux %.4f %%"
        % (100 * max(e / d for e, d in zip(direct_se, direct) if d > 0)),
        "spread_lux/lux over the %d lit sensors: max %.3f %%, median %.3f %%; standard error of the mean: max %.3f %%"
        % (len(lit), 100 * max(rel), 100 * statistics.median(rel), 100 * max(rel) / math.sqrt(n)),
        "sensor(s) %s at (%s) lie inside the closed cabinet block: lux ~ 0 (%s)"
        % (",".join(str(i) for i in dark), "; ".join(" ".join("%g" % v for v in sensors[i][:3]) for i in dark),
           ", ".join("%.1e" % mean[i] for i in dark)),
    ]
    with open(os.path.join(HERE, "radiance-office.csv"), "w") as f:
        for h in hdr:
            f.write("# " + h + "\n")
        f.write("x,y,z,nx,ny,nz,lux,spread_lux,direct_lux\n")
        for s, m, d, di in zip(sensors, mean, sd, direct):
            f.write("%s,%.6g,%.4g,%.6g\n" % (",".join("%g" % v for v in s), m, d, di))
    print("\n".join(hdr))


# ----------------------------------------------------------------------------- checks

def read_ies(path):
    words = []
    with open(path) as f:
        lines = f.read().split("\n")
    i = next(k for k, l in enumerate(lines) if l.startswith("TILT="))
    assert lines[i].strip() == "TILT=NONE"
    words = " ".join(lines[i + 1:]).split()
    vals = [float(w) for w in words]
    nl, lm, mult, nv, nh, ptype, units, w, l, h, ballast, _, watts = vals[:13]
    nv, nh = int(nv), int(nh)
    v = vals[13:13 + nv]
    hz = vals[13 + nv:13 + nv + nh]
    cd = vals[13 + nv + nh:]
    table = [cd[j * nv:(j + 1) * nv] for j in range(nh)]
    assert ptype == 1 and len(cd) == nv * nh
    return v, hz, table, mult * ballast


def ies_candela(ies, gamma, c):
    """Bilinear in the file's (C, gamma) grid; full 0..360 C range assumed (as in this file)."""
    v, hz, table, scale = ies
    if gamma > v[-1]:
        return 0.0
    c = c % 360.0
    j = max(k for k in range(len(hz) - 1) if hz[k] <= c)
    i = max(k for k in range(len(v) - 1) if v[k] <= gamma)
    fc = (c - hz[j]) / (hz[j + 1] - hz[j])
    fg = (gamma - v[i]) / (v[i + 1] - v[i])
    val = ((1 - fc) * ((1 - fg) * table[j][i] + fg * table[j][i + 1])
           + fc * ((1 - fg) * table[j + 1][i] + fg * table[j + 1][i + 1]))
    return scale * val


def segment_blocked(tris, p, q, skip=()):
    """True if the open segment p->q hits any triangle (Moller-Trumbore)."""
    d = sub(q, p)
    for t in tris:
        e1, e2 = sub(t[1], t[0]), sub(t[2], t[0])
        h = cross(d, e2)
        a = dot(e1, h)
        if abs(a) < 1e-12:
            continue
        f = 1.0 / a
        s = sub(p, t[0])
        u = f * dot(s, h)
        if u < 0 or u > 1:
            continue
        qq = cross(s, e1)
        v = f * dot(d, qq)
        if v < 0 or u + v > 1:
            continue
        tt = f * dot(e2, qq)
        if 1e-9 < tt < 1 - 1e-9:
            return True
    return False


def lambert_polygon(p, n, polygon):
    """Exact illuminance / luminance at p (normal n) from a uniform Lambertian polygon wholly
    in front of p: (1/2) sum_i gamma_i n . unit(r_i x r_i+1) (the Lambert contour formula)."""
    s = 0.0
    for i in range(len(polygon)):
        a, b = sub(polygon[i], p), sub(polygon[(i + 1) % len(polygon)], p)
        g = math.acos(max(-1.0, min(1.0, dot(a, b) / norm(a) / norm(b))))
        s += g * dot(n, unit(cross(a, b)))
    return abs(s) / 2


def clip_convex(polygon, clipper, normal):
    """Sutherland-Hodgman: polygon clipped to the convex polygon `clipper` (same plane)."""
    c = [sum(q[k] for q in clipper) / len(clipper) for k in range(3)]
    for i in range(len(clipper)):
        a, b = clipper[i], clipper[(i + 1) % len(clipper)]
        side = lambda q: dot(cross(sub(b, a), sub(q, a)), normal)
        ref = side(c)
        out = []
        for j in range(len(polygon)):
            P, Q = polygon[j], polygon[(j + 1) % len(polygon)]
            sp, sq = side(P) * ref, side(Q) * ref
            if sp >= 0:
                out.append(P)
            if (sp >= 0) != (sq >= 0):
                t = sp / (sp - sq)
                out.append([P[k] + t * (Q[k] - P[k]) for k in range(3)])
        polygon = out
        if len(polygon) < 3:
            return []
    return polygon


def panel_check(doc, tris_by_mat, sensors, occluders):
    """The luminous panel, direct and by its mirror image, against exact polygon formulas."""
    panel = mirror = None
    for mi, tris in tris_by_mat.items():
        kind, val = classify(doc["materials"][mi])
        if kind == "light":
            panel, L = merge_pairs(tris), val[1]
        elif kind == "mirror":
            mirror, rho = merge_pairs(tris), val[1]
    assert len(panel) == 1 and len(mirror) == 1, "the check expects one panel quad and one mirror quad"
    panel, mirror = panel[0], mirror[0]
    mn = unit(cross(sub(mirror[1], mirror[0]), sub(mirror[2], mirror[0])))
    off = dot(mn, mirror[0])
    image = [[q[k] - 2 * (dot(mn, q) - off) * mn[k] for k in range(3)] for q in panel]
    octree, _, _ = write_scene(only={"panel"})
    with_img, se_img, _ = rtrace_mean(octree, ["-ab", "0"] + DIRECT_OPTS, sensors, CHECK_REPEATS)
    real, se_real, cmd = rtrace_mean(octree, ["-ab", "0"] + direct_opts(0), sensors, CHECK_REPEATS)
    pts = lambda poly: [[poly[0][k] + (a + .5) / 8 * (poly[1][k] - poly[0][k]) + (b + .5) / 8 * (poly[3][k] - poly[0][k])
                         for k in range(3)] for a in range(8) for b in range(8)]
    rows = []
    for si, s in enumerate(sensors):
        p, n = s[:3], s[3:]
        row = {"sensor": si, "pos": p, "radiance_direct": real[si], "radiance_direct_se": se_real[si],
               "radiance_image": with_img[si] - real[si], "radiance_image_se": se_img[si]}
        blocked = sum(segment_blocked(occluders, p, q) for q in pts(panel))
        row["direct_exact"] = L * lambert_polygon(p, n, panel) if blocked == 0 and all(
            dot(sub(q, p), n) > 0 for q in panel) else None
        row["direct_blocked_of_64"] = blocked
        exact = 0.0
        if dot(mn, p) - off > 0:
            proj = []
            for q in image:
                v = sub(q, p)
                t = (off - dot(mn, p)) / dot(mn, v)
                proj.append([p[k] + t * v[k] for k in range(3)])
            vis = clip_convex(proj, mirror, mn)
            if vis:
                # occlusion of either leg, sensor -> mirror -> panel, on an 8 x 8 grid of the image
                blocked = 0
                for qi in pts(image):
                    v = sub(qi, p)
                    t = (off - dot(mn, p)) / dot(mn, v)
                    hit = [p[k] + t * v[k] for k in range(3)]
                    on_mirror = any(segment_blocked([tr], [hit[k] - 1e-4 * mn[k] for k in range(3)],
                                                    [hit[k] + 1e-4 * mn[k] for k in range(3)])
                                    for tr in (mirror[:3], [mirror[0], mirror[2], mirror[3]]))
                    if on_mirror:
                        real_q = [qi[k] - 2 * (dot(mn, qi) - off) * mn[k] for k in range(3)]
                        blocked += segment_blocked(occluders, p, hit) or segment_blocked(occluders, hit, real_q)
                exact = rho * L * lambert_polygon(p, n, vis) if blocked == 0 else None
        row["image_exact"] = exact
        rows.append(row)
    return {"rtrace": " ".join(cmd), "repeats": CHECK_REPEATS, "rows": rows}


def checks(args):
    doc, tris_by_mat, lights = load_scene(os.path.join(HERE, GLTF))
    sensors = read_sensors()
    occluders = []
    mirror_tris = []
    for mi, tris in tris_by_mat.items():
        kind, _ = classify(doc["materials"][mi])
        (mirror_tris if kind == "mirror" else occluders).extend(tris)
    report = {}
    # (a) one downlight, direct only, against E = I(gamma, C) cos(theta) / d^2.
    ies = read_ies(os.path.join(HERE, "office-downlight.ies"))
    dls = [l for l in lights if l["type"] == "ies"]
    dl = dls[args.downlight]
    octree, _, _ = write_scene(only={dl["node_name"]})
    # Radiance direct only, no mirror images (-dr 0), to compare with the bare formula.
    lux, lux_se, cmd = rtrace_mean(octree, ["-ab", "0"] + direct_opts(0), sensors, CHECK_REPEATS)
    R = dl["rotation"]
    rows = []
    for si, s in enumerate(sensors):
        p, n = s[:3], s[3:]
        vec = sub(p, dl["position"])
        d = norm(vec)
        w = [vec[k] / d for k in range(3)]
        loc = [sum(R[k][i] * w[k] for k in range(3)) for i in range(3)]  # R^T w: local frame
        gamma = math.degrees(math.acos(max(-1, min(1, -loc[2]))))
        C = math.degrees(math.atan2(loc[1], loc[0])) % 360
        I = ies_candela(ies, gamma, C)
        cos_t = -dot(w, n)
        E = I * max(cos_t, 0) / d ** 2
        if E > 0 and segment_blocked(occluders + mirror_tris, dl["position"], p):
            E = 0.0
        # the same with C measured the other way round (clockwise), to show the test discriminates
        Ecw = ies_candela(ies, gamma, (-C) % 360) * max(cos_t, 0) / d ** 2 if E > 0 else 0.0
        rows.append({"sensor": si, "pos": p, "normal": n, "gamma": gamma, "C": C, "I_cd": I, "d": d,
                     "cos": cos_t, "E_analytic": E, "E_if_C_clockwise": Ecw, "E_radiance": lux[si],
                     "E_radiance_se": lux_se[si]})
    report["a_downlight"] = {"node": dl["node_name"], "rtrace": " ".join(cmd),
                             "repeats": CHECK_REPEATS, "rows": rows}
    # (b) the spot, direct and by its mirror image.
    sp = next(l for l in lights if l["type"] == "spot")
    octree, _, _ = write_scene(only={sp["node_name"]})
    lux_dr, se_dr, cmd_dr = rtrace_mean(octree, ["-ab", "0"] + DIRECT_OPTS, sensors, CHECK_REPEATS)
    lux_d0, se_d0, cmd_d0 = rtrace_mean(octree, ["-ab", "0"] + direct_opts(0), sensors, CHECK_REPEATS)
    rot = sp["rotation"]
    axis = unit([-rot[0][2], -rot[1][2], -rot[2][2]])
    ci, co = math.cos(sp["spot"]["innerConeAngle"]), math.cos(sp["spot"]["outerConeAngle"])
    fall = lambda c: min(1.0, max(0.0, (c - co) / (ci - co))) ** 2
    mirror_mat = next(mi for mi, t in tris_by_mat.items() if classify(doc["materials"][mi])[0] == "mirror")
    rho = classify(doc["materials"][mirror_mat])[1][1]
    mt = tris_by_mat[mirror_mat]
    mn = unit(cross(sub(mt[0][1], mt[0][0]), sub(mt[0][2], mt[0][0])))
    moff = dot(mn, mt[0][0])
    S = sp["position"]
    img = [S[k] - 2 * (dot(mn, S) - moff) * mn[k] for k in range(3)]
    img_axis = [axis[k] - 2 * dot(mn, axis) * mn[k] for k in range(3)]
    rows = []
    for si, s in enumerate(sensors):
        p, n = s[:3], s[3:]
        out = {"sensor": si, "pos": p, "normal": n}
        # direct
        v = sub(p, S)
        d = norm(v)
        w = [x / d for x in v]
        c = -dot(w, n)
        Ed = sp["intensity"] * fall(dot(w, axis)) * max(c, 0) / d ** 2
        if Ed > 0 and segment_blocked(occluders + mirror_tris, S, p):
            Ed = 0.0
        # image source: the segment image->p must cross the mirror's plane inside a mirror
        # triangle, from the front, and both legs must be unobstructed.
        v = sub(p, img)
        d2 = norm(v)
        w = [x / d2 for x in v]
        c2 = -dot(w, n)
        a2 = fall(dot(w, img_axis))
        Em, why = 0.0, ""
        side_p = dot(mn, p) - moff
        if side_p <= 0:
            why = "behind the mirror plane"
        else:
            tpar = (moff - dot(mn, img)) / dot(mn, v)
            hit = [img[k] + tpar * v[k] for k in range(3)]
            inside = any(segment_blocked([t], [hit[k] - 1e-4 * mn[k] for k in range(3)],
                                         [hit[k] + 1e-4 * mn[k] for k in range(3)]) for t in mt)
            out["mirror_hit"] = hit
            if not inside:
                why = "reflection point off the mirror"
            elif a2 <= 0:
                why = "outside the reflected cone (theta' = %.4f rad)" % math.acos(min(1, dot(w, img_axis)))
            elif c2 <= 0:
                why = "sensor faces away"
            elif segment_blocked(occluders, S, hit) or segment_blocked(occluders, hit, p):
                why = "blocked"
            else:
                Em = rho * sp["intensity"] * a2 * c2 / d2 ** 2
        out.update(theta_img=math.acos(max(-1, min(1, dot(w, img_axis)))), a_img=a2, d_img=d2, cos_img=c2,
                   E_direct_analytic=Ed, E_mirror_analytic=Em, why_no_mirror=why,
                   E_radiance_total=lux_dr[si], E_radiance_direct=lux_d0[si],
                   E_radiance_mirror=lux_dr[si] - lux_d0[si], E_radiance_total_se=se_dr[si],
                   E_radiance_direct_se=se_d0[si])
        rows.append(out)
    report["b_spot"] = {"rtrace_with_images": " ".join(cmd_dr), "rtrace_no_images": " ".join(cmd_d0),
                        "image_source": img, "image_axis": img_axis, "mirror_rho": rho, "rows": rows}
    report["panel"] = panel_check(doc, tris_by_mat, sensors, occluders)
    json.dump(report, open(os.path.join(HERE, "sanity-checks.json"), "w"), indent=1)
    print("(a) %s: sensor, gamma, C, I(cd), analytic lux, Radiance lux, rel.diff, [lux if C ran clockwise]"
          % dl["node_name"])
    for r in report["a_downlight"]["rows"]:
        if r["E_analytic"] > 0 or r["E_radiance"] > 0:
            rel = (r["E_radiance"] / r["E_analytic"] - 1) if r["E_analytic"] > 0 else float("inf")
            print("  %2d %6.2f %6.2f %8.3f %9.4f %9.4f %+.2e [%9.4f]" % (r["sensor"], r["gamma"], r["C"], r["I_cd"],
                  r["E_analytic"], r["E_radiance"], rel, r["E_if_C_clockwise"]))
    print("(b) spot: sensor, theta', a(theta'), analytic direct, analytic mirror, Radiance direct, Radiance mirror, note")
    for r in report["b_spot"]["rows"]:
        print("  %2d %s %.4f %.4f %9.4f %9.4f %9.4f %9.4f %s" % (r["sensor"], r["pos"], r["theta_img"], r["a_img"],
              r["E_direct_analytic"], r["E_mirror_analytic"], r["E_radiance_direct"], r["E_radiance_mirror"],
              r["why_no_mirror"]))
    print("panel: sensor, exact direct, Radiance direct +- se, exact via mirror, Radiance via mirror +- se")
    for r in report["panel"]["rows"]:
        if r["direct_exact"] is None and r["radiance_direct"] == 0 and not r["image_exact"]:
            continue
        f = lambda v: "   (occl.)" if v is None else "%10.4f" % v
        print("  %2d %s %s %10.4f +- %.4f %s %10.4f +- %.4f" % (r["sensor"], r["pos"], f(r["direct_exact"]),
              r["radiance_direct"], r["radiance_direct_se"], f(r["image_exact"]), r["radiance_image"],
              r["radiance_image_se"]))
    write_scene()  # leave the full scene's octree as the last one written


def moderate(args):
    octree, _, _ = write_scene()
    sensors = read_sensors()
    opts = ref_opts(args.ab, args.ad, args.lw) + DIRECT_OPTS
    if args.aa > 0:  # irradiance cache instead of pure Monte Carlo
        i = opts.index("-aa")
        opts[i + 1] = "%g" % args.aa
        opts[opts.index("-as") + 1] = str(args.ad // 2)
        opts += ["-ar", str(args.ar)]
    tag = "moderate-ab%d-ad%d-aa%g" % (args.ab, args.ad, args.aa)
    lux, dt, cmd = rtrace_lux(octree, opts, sensors, tag=tag)
    ref = {}
    with open(os.path.join(HERE, "radiance-office.csv")) as f:
        for line in f:
            if line[0].isdigit() or line[0] == "-":
                v = line.strip().split(",")
                ref[tuple(v[:6])] = float(v[6])
    refs = [ref[tuple("%g" % x for x in s)] for s in sensors]
    devs = [lux[i] / r - 1 for i, r in enumerate(refs) if r > 0.01]  # not the sensor inside the cabinet
    rms = math.sqrt(statistics.fmean(d * d for d in devs))
    msg = ("moderate: %s\n  wall %.1f s; deviation from the reference: rms %.2f %%, max |.| %.2f %%"
           % (" ".join(cmd), dt, 100 * rms, 100 * max(abs(d) for d in devs)))
    print(msg)
    with open(os.path.join(HERE, "runs", tag + ".txt"), "a") as f:
        f.write("# " + msg.replace("\n", "\n# ") + "\n")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scene-only", action="store_true")
    ap.add_argument("--checks", action="store_true")
    ap.add_argument("--csv-only", action="store_true", help="rewrite the CSV from runs/summary.json")
    ap.add_argument("--moderate", action="store_true")
    ap.add_argument("--runs", type=int, default=REF_RUNS)
    ap.add_argument("--ab", type=int, default=REF_AB)
    ap.add_argument("--ad", type=int, default=REF_AD)
    ap.add_argument("--lw", type=float, default=REF_LW)
    ap.add_argument("--aa", type=float, default=0.0, help="--moderate only: ambient accuracy (cache)")
    ap.add_argument("--ar", type=int, default=512, help="--moderate only: ambient resolution")
    ap.add_argument("--downlight", type=int, default=0, help="which EXT_lights_ies node check (a) uses")
    args = ap.parse_args()
    for f in (GLTF, SENSORS):
        if not os.path.exists(os.path.join(HERE, f)):
            raise SystemExit("%s missing next to the script (copy it from the jnd scenes/ folder)" % f)
    if args.scene_only:
        print(write_scene()[0])
    elif args.csv_only:
        summary = json.load(open(os.path.join(HERE, "runs", "summary.json")))
        summary.setdefault("rads", ["office-materials-geometry.rad", "office-lights.rad", "office-downlights.rad"])
        summary.setdefault("octree", "office.oct")
        summary.setdefault("date", datetime.datetime.fromtimestamp(
            os.path.getmtime(os.path.join(HERE, "runs", "summary.json")), datetime.timezone.utc).isoformat(timespec="seconds"))
        write_csv(summary)
    elif args.checks:
        checks(args)
    elif args.moderate:
        moderate(args)
    else:
        reference(args)


if __name__ == "__main__":
    main()
