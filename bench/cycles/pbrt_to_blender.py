# pbrt_to_blender: rebuilds a pbrt-v3 scene in Blender and renders it with
# Cycles, for bench section 8 (shadowlayers against Cycles at equal error).
#
#   blender -b --factory-startup --python bench/cycles/pbrt_to_blender.py -- \
#       SCENE.pbrt [--width W] [--height H] [--threads N] [--filter box] \
#       [--render SPP:SEED:OUT.exr]...
#
# Reads the subset of pbrt-v3 the bench scenes use: Camera "perspective"
# (fov) and the transform before it (Transform, ConcatTransform, LookAt,
# Translate, Rotate, Scale, Identity), Film resolution, Integrator maxdepth,
# Shape "trianglemesh" / "plymesh" / "sphere", Material and MakeNamedMaterial /
# NamedMaterial of type matte, plastic, metal, conductor, AreaLightSource
# "diffuse", AttributeBegin/End, TransformBegin/End, ReverseOrientation,
# Include. Anything else that changes the image stops with file:line.
#
# Cycles is set to what shadowlayers does: CPU, N threads, max bounces from
# maxdepth, no clamping, no adaptive sampling, no denoising, no glossy
# filter, no light threshold, box pixel filter of one pixel, fixed seed,
# black world that is not sampled. Each render's time is measured around
# bpy.ops.render.render() alone; the first render of a session is a warm-up
# at 1 spp (not timed) so that the scene sync and BVH build, which
# shadowlayers' --stats seconds also leave out, are done before (persistent
# data keeps them). Prints "CYCLES_RENDER spp seed seconds cpu-seconds file"
# per render (cpu: the whole process's CPU time over the render, all threads).
import math
import os
import struct
import sys
import time

import bpy
import mathutils


class PbrtError(Exception):
    pass


# ---------------------------------------------------------------- tokens
def tokenize(path):
    """Yields (token, line, col); strings keep their quotes."""
    try:
        with open(path, "r", encoding="utf-8") as f:
            text = f.read()
    except OSError as e:
        raise PbrtError("%s: %s" % (path, e.strerror))
    i, n, line, lstart = 0, len(text), 1, 0
    while i < n:
        c = text[i]
        if c == "\n":
            line += 1
            lstart = i + 1
            i += 1
        elif c.isspace():
            i += 1
        elif c == "#":
            while i < n and text[i] != "\n":
                i += 1
        elif c in "[]":
            yield c, line, i - lstart + 1
            i += 1
        elif c == '"':
            j = text.find('"', i + 1)
            if j < 0:
                raise PbrtError("%s:%d:%d: unterminated string" % (path, line, i - lstart + 1))
            yield text[i : j + 1], line, i - lstart + 1
            i = j + 1
        else:
            j = i
            while j < n and not text[j].isspace() and text[j] not in '[]"#':
                j += 1
            yield text[i:j], line, i - lstart + 1
            i = j


def is_string(tok):
    return tok.startswith('"')


def number(tok, where):
    try:
        return float(tok)
    except ValueError:
        raise PbrtError("%s: expected a number, not %s" % (where, tok))


# ---------------------------------------------------------------- matrices
def mat_identity():
    return mathutils.Matrix.Identity(4)


def mat_from_pbrt(v):
    # pbrt lists the 16 values column by column.
    return mathutils.Matrix([[v[c * 4 + r] for c in range(4)] for r in range(4)])


def mat_look_at(e, l, u):
    eye, look, up = mathutils.Vector(e), mathutils.Vector(l), mathutils.Vector(u)
    d = (look - eye).normalized()
    right = up.normalized().cross(d)
    if right.length == 0:
        raise PbrtError("LookAt: up is parallel to the view direction")
    right.normalize()
    new_up = d.cross(right)
    cam_to_world = mathutils.Matrix(
        [
            [right.x, new_up.x, d.x, eye.x],
            [right.y, new_up.y, d.y, eye.y],
            [right.z, new_up.z, d.z, eye.z],
            [0, 0, 0, 1],
        ]
    )
    return cam_to_world.inverted()


def mat_rotate(deg, x, y, z):
    a = mathutils.Vector((x, y, z)).normalized()
    s, c = math.sin(math.radians(deg)), math.cos(math.radians(deg))
    m = mat_identity()
    m[0][0] = a.x * a.x + (1 - a.x * a.x) * c
    m[0][1] = a.x * a.y * (1 - c) - a.z * s
    m[0][2] = a.x * a.z * (1 - c) + a.y * s
    m[1][0] = a.x * a.y * (1 - c) + a.z * s
    m[1][1] = a.y * a.y + (1 - a.y * a.y) * c
    m[1][2] = a.y * a.z * (1 - c) - a.x * s
    m[2][0] = a.x * a.z * (1 - c) - a.y * s
    m[2][1] = a.y * a.z * (1 - c) + a.x * s
    m[2][2] = a.z * a.z + (1 - a.z * a.z) * c
    return m


# ---------------------------------------------------------------- parser
# Directives with their number of positional arguments (numbers or strings
# before the parameter list).
POSITIONAL = {
    "Translate": 3,
    "Scale": 3,
    "Rotate": 4,
    "LookAt": 9,
    "Camera": 1,
    "Film": 1,
    "Sampler": 1,
    "PixelFilter": 1,
    "Integrator": 1,
    "Accelerator": 1,
    "Shape": 1,
    "Material": 1,
    "MakeNamedMaterial": 1,
    "NamedMaterial": 1,
    "AreaLightSource": 1,
    "LightSource": 1,
    "Include": 1,
    "Texture": 3,
    "CoordinateSystem": 1,
    "CoordSysTransform": 1,
    "ObjectBegin": 1,
    "ObjectInstance": 1,
    "MakeNamedMedium": 1,
    "MediumInterface": 2,
}
NO_ARGS = {
    "WorldBegin",
    "WorldEnd",
    "AttributeBegin",
    "AttributeEnd",
    "TransformBegin",
    "TransformEnd",
    "ReverseOrientation",
    "Identity",
    "ObjectEnd",
}
MATRIX_ARGS = {"Transform", "ConcatTransform"}
# Directives that do not change what this importer builds.
IGNORED = {"Sampler", "Accelerator", "PixelFilter", "CoordinateSystem", "CoordSysTransform"}


class Directive:
    def __init__(self, name, where, args, params):
        self.name, self.where, self.args, self.params = name, where, args, params


def parse_params(toks, where):
    """Parameter list: {name: (type, values)}; stops at the next directive."""
    params = {}
    while toks and is_string(toks[0][0]):
        decl, line, col = toks.pop(0)
        parts = decl[1:-1].split()
        if len(parts) != 2:
            raise PbrtError("%s:%d:%d: bad parameter %s" % (where, line, col, decl))
        ptype, pname = parts
        if not toks:
            raise PbrtError("%s:%d:%d: %s has no value" % (where, line, col, decl))
        vals = []
        if toks[0][0] == "[":
            toks.pop(0)
            while toks and toks[0][0] != "]":
                vals.append(toks.pop(0)[0])
            if not toks:
                raise PbrtError("%s:%d:%d: missing ]" % (where, line, col))
            toks.pop(0)
        else:
            vals.append(toks.pop(0)[0])
        ploc = "%s:%d:%d" % (where, line, col)
        if ptype in ("string", "texture", "bool"):
            vals = [v[1:-1] if is_string(v) else v for v in vals]
        else:
            vals = [number(v, ploc) for v in vals]
        params[pname] = (ptype, vals, ploc)
    return params


def parse_file(path, out):
    toks = list(tokenize(path))
    while toks:
        tok, line, col = toks.pop(0)
        where = "%s:%d:%d" % (path, line, col)
        if tok in NO_ARGS:
            out.append(Directive(tok, where, [], {}))
        elif tok in MATRIX_ARGS:
            if not toks or toks.pop(0)[0] != "[":
                raise PbrtError("%s: %s needs [ 16 numbers ]" % (where, tok))
            vals = []
            while toks and toks[0][0] != "]":
                vals.append(number(toks.pop(0)[0], where))
            if not toks or len(vals) != 16:
                raise PbrtError("%s: %s needs 16 numbers" % (where, tok))
            toks.pop(0)
            out.append(Directive(tok, where, vals, {}))
        elif tok in POSITIONAL:
            args = []
            for _ in range(POSITIONAL[tok]):
                if not toks:
                    raise PbrtError("%s: %s is missing arguments" % (where, tok))
                a = toks.pop(0)[0]
                args.append(a[1:-1] if is_string(a) else number(a, where))
            params = parse_params(toks, path)
            if tok == "Include":
                inc = args[0]
                if not os.path.isabs(inc):
                    inc = os.path.join(os.path.dirname(path), inc)
                parse_file(inc, out)
            else:
                out.append(Directive(tok, where, args, params))
        else:
            raise PbrtError("%s: unknown or unsupported directive %s" % (where, tok))
    return out


def p_get(params, name, default):
    if name not in params:
        return default
    ptype, vals, _ = params[name]
    if ptype in ("rgb", "color", "spectrum") and len(vals) == 3:
        return tuple(vals)
    if ptype in ("rgb", "color"):
        raise PbrtError("%s: %s needs 3 values" % (params[name][2], name))
    if ptype == "spectrum":
        raise PbrtError("%s: spectra are not supported, give rgb" % params[name][2])
    if ptype == "bool":
        return vals[0] in ("true", True)
    if len(vals) == 1:
        return vals[0]
    return vals


def p_rgb(params, name, default):
    v = p_get(params, name, default)
    if isinstance(v, (int, float)):
        return (v, v, v)
    return tuple(v)


# ---------------------------------------------------------------- materials
def roughness_to_alpha(r):
    # pbrt-v3's TrowbridgeReitzDistribution::RoughnessToAlpha.
    x = math.log(max(r, 1e-3))
    return (
        1.62142
        + 0.819955 * x
        + 0.1734 * x * x
        + 0.0171201 * x * x * x
        + 0.000640711 * x * x * x * x
    )


def conductor_f0(eta, k):
    """Normal-incidence reflectance of a conductor, per channel."""
    return tuple(((n - 1) ** 2 + kk * kk) / ((n + 1) ** 2 + kk * kk) for n, kk in zip(eta, k))


COPPER_ETA = (0.200438, 0.924033, 1.10221)
COPPER_K = (3.91295, 2.45285, 2.14219)


class Material:
    """A pbrt material reduced to what the node tree needs."""

    def __init__(self, mtype, params, where):
        self.kind, self.where = mtype, where
        if mtype == "matte":
            self.kd = p_rgb(params, "Kd", 0.5)
            if p_get(params, "sigma", 0.0) != 0.0:
                raise PbrtError("%s: matte with sigma > 0 (Oren-Nayar) is not mapped" % where)
        elif mtype == "plastic":
            self.kd = p_rgb(params, "Kd", 0.25)
            self.ks = p_rgb(params, "Ks", 0.25)
            r = p_get(params, "roughness", 0.1)
            self.alpha = roughness_to_alpha(r) if p_get(params, "remaproughness", True) else r
        elif mtype in ("metal", "conductor"):
            eta = p_rgb(params, "eta", COPPER_ETA)
            k = p_rgb(params, "k", COPPER_K)
            self.f0 = conductor_f0(eta, k)
            r = p_get(params, "roughness", 0.01 if mtype == "metal" else 0.0)
            if "uroughness" in params or "vroughness" in params:
                raise PbrtError("%s: anisotropic roughness is not mapped" % where)
            self.alpha = roughness_to_alpha(r) if p_get(params, "remaproughness", True) else r
        else:
            raise PbrtError("%s: material \"%s\" is not mapped to Cycles" % (where, mtype))


def build_material(mat, emit, name):
    """A Blender material: the BSDF of mat, plus one-sided (or two-sided)
    emission when emit = (rgb, twosided)."""
    bm = bpy.data.materials.new(name)
    bm.use_nodes = True
    nt = bm.node_tree
    for node in list(nt.nodes):
        nt.nodes.remove(node)
    out = nt.nodes.new("ShaderNodeOutputMaterial")
    if mat.kind == "matte":
        # Lambert: the Diffuse BSDF with roughness 0 is exactly Kd / pi.
        bsdf = nt.nodes.new("ShaderNodeBsdfDiffuse")
        bsdf.inputs["Color"].default_value = (*mat.kd, 1)
        bsdf.inputs["Roughness"].default_value = 0.0
        shader = bsdf.outputs[0]
    elif mat.kind == "plastic":
        # pbrt-v3's plastic: Lambert Kd plus a Trowbridge-Reitz (GGX) lobe Ks
        # times FresnelDielectric(1.5, 1), added without energy balance.
        # Cycles' GGX glossy lobe has no Fresnel, so its colour is Ks times
        # the Fresnel node's value; IOR 1/1.5 keeps pbrt-v3's arguments
        # (1.5 outside, 1 inside: total reflection past 41.8 degrees). The
        # node takes the angle to the shading normal, pbrt the half vector's.
        diff = nt.nodes.new("ShaderNodeBsdfDiffuse")
        diff.inputs["Color"].default_value = (*mat.kd, 1)
        diff.inputs["Roughness"].default_value = 0.0
        glossy = nt.nodes.new("ShaderNodeBsdfGlossy")
        glossy.distribution = "GGX"
        glossy.inputs["Roughness"].default_value = math.sqrt(max(mat.alpha, 0.0))
        fres = nt.nodes.new("ShaderNodeFresnel")
        fres.inputs["IOR"].default_value = 1.0 / 1.5
        mul = nt.nodes.new("ShaderNodeVectorMath")
        mul.operation = "SCALE"
        mul.inputs[0].default_value = mat.ks
        nt.links.new(fres.outputs[0], mul.inputs["Scale"])
        nt.links.new(mul.outputs[0], glossy.inputs["Color"])
        add = nt.nodes.new("ShaderNodeAddShader")
        nt.links.new(diff.outputs[0], add.inputs[0])
        nt.links.new(glossy.outputs[0], add.inputs[1])
        shader = add.outputs[0]
    else:
        # metal / conductor: GGX with the conductor's Fresnel. Cycles 3.4 has
        # no conductor Fresnel; the Principled BSDF's metallic lobe starts at
        # the normal-incidence reflectance computed from eta and k and goes to
        # white at grazing (its Fresnel, at the half vector).
        p = nt.nodes.new("ShaderNodeBsdfPrincipled")
        p.distribution = "GGX"
        p.inputs["Base Color"].default_value = (*mat.f0, 1)
        p.inputs["Metallic"].default_value = 1.0
        p.inputs["Roughness"].default_value = math.sqrt(max(mat.alpha, 0.0))
        p.inputs["Specular"].default_value = 0.5
        p.inputs["Sheen"].default_value = 0.0
        p.inputs["Clearcoat"].default_value = 0.0
        shader = p.outputs[0]
    if emit is not None:
        rgb, twosided = emit
        em = nt.nodes.new("ShaderNodeEmission")
        em.inputs["Color"].default_value = (*rgb, 1)
        if twosided:
            em.inputs["Strength"].default_value = 1.0
        else:
            # Mesh emission of strength 1 is radiance 1; the back side emits
            # nothing, as pbrt's one-sided diffuse area light.
            geo = nt.nodes.new("ShaderNodeNewGeometry")
            inv = nt.nodes.new("ShaderNodeMath")
            inv.operation = "SUBTRACT"
            inv.inputs[0].default_value = 1.0
            nt.links.new(geo.outputs["Backfacing"], inv.inputs[1])
            nt.links.new(inv.outputs[0], em.inputs["Strength"])
        add = nt.nodes.new("ShaderNodeAddShader")
        nt.links.new(shader, add.inputs[0])
        nt.links.new(em.outputs[0], add.inputs[1])
        shader = add.outputs[0]
    nt.links.new(shader, out.inputs["Surface"])
    return bm


# ---------------------------------------------------------------- shapes
PLY_TYPES = {
    "char": "b",
    "int8": "b",
    "uchar": "B",
    "uint8": "B",
    "short": "h",
    "int16": "h",
    "ushort": "H",
    "uint16": "H",
    "int": "i",
    "int32": "i",
    "uint": "I",
    "uint32": "I",
    "float": "f",
    "float32": "f",
    "double": "d",
    "float64": "d",
}


def read_ply(path, where):
    """Positions, normals (or None) and triangles of a PLY file."""
    try:
        with open(path, "rb") as f:
            data = f.read()
    except OSError as e:
        raise PbrtError("%s: %s: %s" % (where, path, e.strerror))
    end = data.find(b"end_header")
    if not data.startswith(b"ply") or end < 0:
        raise PbrtError("%s: %s is not a PLY file" % (where, path))
    header = data[:end].decode("ascii", "replace").splitlines()
    body = data[data.index(b"\n", end) + 1 :]
    fmt, elements = None, []
    for h in header:
        w = h.split()
        if not w:
            continue
        if w[0] == "format":
            fmt = w[1]
        elif w[0] == "element":
            elements.append((w[1], int(w[2]), []))
        elif w[0] == "property" and elements:
            if w[1] == "list":
                elements[-1][2].append((w[4], "list", PLY_TYPES[w[2]], PLY_TYPES[w[3]]))
            else:
                elements[-1][2].append((w[2], PLY_TYPES[w[1]], None, None))
    if fmt not in ("ascii", "binary_little_endian", "binary_big_endian"):
        raise PbrtError("%s: %s: PLY format %s is not supported" % (where, path, fmt))
    endian = ">" if fmt == "binary_big_endian" else "<"
    rows = {}
    if fmt == "ascii":
        words = body.decode("ascii", "replace").split()
        wi = 0
        for name, count, props in elements:
            rows[name] = []
            for _ in range(count):
                row = {}
                for pname, ptype, ctype, itype in props:
                    if ptype == "list":
                        cnt = int(words[wi])
                        wi += 1
                        row[pname] = [float(x) for x in words[wi : wi + cnt]]
                        wi += cnt
                    else:
                        row[pname] = float(words[wi])
                        wi += 1
                rows[name].append(row)
    else:
        off = 0
        for name, count, props in elements:
            rows[name] = []
            for _ in range(count):
                row = {}
                for pname, ptype, ctype, itype in props:
                    if ptype == "list":
                        (cnt,) = struct.unpack_from(endian + ctype, body, off)
                        off += struct.calcsize(ctype)
                        row[pname] = list(struct.unpack_from(endian + itype * cnt, body, off))
                        off += struct.calcsize(itype) * cnt
                    else:
                        (row[pname],) = struct.unpack_from(endian + ptype, body, off)
                        off += struct.calcsize(ptype)
                rows[name].append(row)
    verts = rows.get("vertex", [])
    P = [(v["x"], v["y"], v["z"]) for v in verts]
    N = None
    if verts and "nx" in verts[0]:
        N = [(v["nx"], v["ny"], v["nz"]) for v in verts]
    tris = []
    for face in rows.get("face", []):
        idx = [int(i) for i in face.get("vertex_indices", face.get("vertex_index", []))]
        for j in range(1, len(idx) - 1):
            tris.append((idx[0], idx[j], idx[j + 1]))
    return P, N, tris


def sphere_mesh(radius, nu=128, nv=64):
    """A UV sphere with radial normals, fine enough that its silhouette and
    shading differ from the exact sphere by well under a pixel at the bench's
    sizes."""
    P, N, tris = [], [], []
    for j in range(nv + 1):
        th = math.pi * j / nv
        for i in range(nu):
            ph = 2 * math.pi * i / nu
            n = (math.sin(th) * math.cos(ph), math.sin(th) * math.sin(ph), math.cos(th))
            P.append(tuple(radius * c for c in n))
            N.append(n)
    for j in range(nv):
        for i in range(nu):
            a, b = j * nu + i, j * nu + (i + 1) % nu
            c, d = a + nu, b + nu
            if j > 0:
                tris.append((a, b, d))
            if j < nv - 1:
                tris.append((a, d, c))
    return P, N, tris


# ---------------------------------------------------------------- scene
class Scene:
    def __init__(self):
        self.width, self.height = 640, 480
        self.fov = 90.0
        self.cam_to_world = None
        self.maxdepth = 5
        self.meshes = []  # (name, P, N, tris, material, emit, outward sign)


def load(path):
    ds = parse_file(path, [])
    sc = Scene()
    ctm = mat_identity()
    reverse = False
    material = Material("matte", {}, path)
    area = None
    named = {}
    stack = []
    in_world = False
    for d in ds:
        n = d.name
        if n == "Identity":
            ctm = mat_identity()
        elif n == "Translate":
            ctm = ctm @ mathutils.Matrix.Translation(d.args)
        elif n == "Scale":
            ctm = ctm @ mathutils.Matrix.Diagonal((*d.args, 1.0))
        elif n == "Rotate":
            ctm = ctm @ mat_rotate(*d.args)
        elif n == "LookAt":
            a = d.args
            ctm = ctm @ mat_look_at(a[0:3], a[3:6], a[6:9])
        elif n == "Transform":
            ctm = mat_from_pbrt(d.args)
        elif n == "ConcatTransform":
            ctm = ctm @ mat_from_pbrt(d.args)
        elif n == "Camera":
            if d.args[0] != "perspective":
                raise PbrtError("%s: only the perspective camera is mapped" % d.where)
            sc.fov = p_get(d.params, "fov", 90.0)
            if p_get(d.params, "lensradius", 0.0) != 0.0:
                raise PbrtError("%s: depth of field is not mapped" % d.where)
            sc.cam_to_world = ctm.inverted()
        elif n == "Film":
            sc.width = int(p_get(d.params, "xresolution", 640))
            sc.height = int(p_get(d.params, "yresolution", 480))
        elif n == "Integrator":
            if d.args[0] not in ("path", "bdpt", "volpath"):
                raise PbrtError("%s: integrator %s is not mapped" % (d.where, d.args[0]))
            sc.maxdepth = int(p_get(d.params, "maxdepth", 5))
        elif n in IGNORED:
            pass
        elif n == "WorldBegin":
            ctm = mat_identity()
            in_world = True
        elif n == "WorldEnd":
            in_world = False
        elif n == "AttributeBegin":
            stack.append((ctm, reverse, material, area))
        elif n == "AttributeEnd":
            if not stack:
                raise PbrtError("%s: AttributeEnd without AttributeBegin" % d.where)
            ctm, reverse, material, area = stack.pop()
        elif n == "TransformBegin":
            stack.append((ctm, None, None, None))
        elif n == "TransformEnd":
            if not stack:
                raise PbrtError("%s: TransformEnd without TransformBegin" % d.where)
            ctm = stack.pop()[0]
        elif n == "ReverseOrientation":
            reverse = not reverse
        elif n == "Material":
            material = Material(d.args[0], d.params, d.where)
        elif n == "MakeNamedMaterial":
            named[d.args[0]] = Material(p_get(d.params, "type", "matte"), d.params, d.where)
        elif n == "NamedMaterial":
            if d.args[0] not in named:
                raise PbrtError("%s: no material named \"%s\"" % (d.where, d.args[0]))
            material = named[d.args[0]]
        elif n == "AreaLightSource":
            if d.args[0] != "diffuse":
                raise PbrtError("%s: area light %s is not mapped" % (d.where, d.args[0]))
            L = p_rgb(d.params, "L", 1.0)
            s = p_rgb(d.params, "scale", 1.0)
            area = (tuple(a * b for a, b in zip(L, s)), p_get(d.params, "twosided", False))
        elif n == "Shape":
            if not in_world:
                raise PbrtError("%s: Shape outside the world block" % d.where)
            sc.meshes.append(shape_mesh(d, path, ctm, reverse, material, area))
        else:
            raise PbrtError("%s: %s is not mapped to Cycles" % (d.where, n))
    if sc.cam_to_world is None:
        raise PbrtError("%s: no Camera" % path)
    return sc


def shape_mesh(d, path, ctm, reverse, material, area):
    """World-space positions, normals and triangles of a Shape, and the sign
    that turns each triangle's winding normal into pbrt's surface normal."""
    kind = d.args[0]
    if kind == "trianglemesh":
        P = p_get(d.params, "P", None)
        idx = p_get(d.params, "indices", None)
        if not isinstance(P, list) or len(P) % 3 or (idx is not None and len(idx) % 3):
            raise PbrtError("%s: trianglemesh needs P and indices" % d.where)
        P = [tuple(P[i : i + 3]) for i in range(0, len(P), 3)]
        if idx is None:
            idx = list(range(len(P)))
        tris = [tuple(int(v) for v in idx[i : i + 3]) for i in range(0, len(idx), 3)]
        N = p_get(d.params, "N", None)
        N = [tuple(N[i : i + 3]) for i in range(0, len(N), 3)] if isinstance(N, list) else None
    elif kind == "plymesh":
        f = p_get(d.params, "filename", "")
        if not os.path.isabs(f):
            f = os.path.join(os.path.dirname(path), f)
        P, N, tris = read_ply(f, d.where)
    elif kind == "sphere":
        for unsupported in ("zmin", "zmax", "phimax"):
            if unsupported in d.params:
                raise PbrtError("%s: partial spheres are not mapped" % d.where)
        P, N, tris = sphere_mesh(p_get(d.params, "radius", 1.0))
    else:
        raise PbrtError("%s: shape %s is not mapped" % (d.where, kind))
    for t in tris:
        if max(t) >= len(P) or min(t) < 0:
            raise PbrtError("%s: vertex index out of range" % d.where)
    m3 = ctm.to_3x3()
    nm = m3.inverted().transposed()
    Pw = [tuple(ctm @ mathutils.Vector(p)) for p in P]
    Nw = [tuple((nm @ mathutils.Vector(v)).normalized()) for v in N] if N else None
    # pbrt's surface normal: the winding's, turned to the shading normal when
    # there is one, else flipped by ReverseOrientation and by a transform that
    # swaps handedness (spheres: outward, the same rule).
    flip = reverse != (m3.determinant() < 0)
    name = "%s_%s" % (kind, d.where.rsplit(":", 2)[-2])
    return (name, Pw, Nw, tris, material, area, flip, kind == "sphere")


def oriented_tris(Pw, Nw, tris, flip, sphere, F):
    """Triangles in Blender's (mirrored) world whose winding normal is pbrt's
    surface normal, so that Cycles' backfacing agrees with pbrt's sides."""
    out = []
    for t in tris:
        a, b, c = (mathutils.Vector(Pw[i]) for i in t)
        n = (b - a).cross(c - a)
        if sphere:
            if Nw is not None:
                ns = mathutils.Vector(Nw[t[0]]) + mathutils.Vector(Nw[t[1]]) + mathutils.Vector(Nw[t[2]])
                if n.dot(ns) < 0:
                    n = -n
            if flip:
                n = -n
        elif Nw is not None:
            ns = mathutils.Vector(Nw[t[0]]) + mathutils.Vector(Nw[t[1]]) + mathutils.Vector(Nw[t[2]])
            if n.dot(ns) < 0:
                n = -n
        elif flip:
            n = -n
        want = F @ n
        fa, fb, fc = F @ a, F @ b, F @ c
        if (fb - fa).cross(fc - fa).dot(want) < 0:
            out.append((t[0], t[2], t[1]))
        else:
            out.append(t)
    return out


def build(sc, args):
    """The Blender scene, Cycles' settings included."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    # pbrt's world is left-handed: mirror z so that the camera's frame is a
    # rotation in Blender's right-handed one (unless the camera transform
    # already swaps handedness, as the Cornell box's does).
    C = sc.cam_to_world.copy()
    F = mathutils.Matrix.Diagonal((1.0, 1.0, -1.0 if C.to_3x3().determinant() > 0 else 1.0))
    F4 = F.to_4x4()
    mats = {}
    for name, Pw, Nw, tris, material, area, flip, sphere in sc.meshes:
        key = (id(material), area)
        if key not in mats:
            mats[key] = build_material(material, area, "m%d" % len(mats))
        mesh = bpy.data.meshes.new(name)
        verts = [tuple(F @ mathutils.Vector(p)) for p in Pw]
        faces = oriented_tris(Pw, Nw, tris, flip, sphere, F)
        mesh.from_pydata(verts, [], faces)
        mesh.materials.append(mats[key])
        if Nw is not None:
            mesh.polygons.foreach_set("use_smooth", [True] * len(mesh.polygons))
            mesh.use_auto_smooth = True
            mesh.normals_split_custom_set_from_vertices(
                [tuple(F @ mathutils.Vector(v)) for v in Nw]
            )
        mesh.validate()
        obj = bpy.data.objects.new(name, mesh)
        scene.collection.objects.link(obj)
    # Camera: Blender's looks down its -z with +y up; pbrt's down +z.
    cam = bpy.data.cameras.new("camera")
    w = args.width or sc.width
    h = args.height or sc.height
    cam.sensor_fit = "VERTICAL" if w >= h else "HORIZONTAL"
    if w >= h:
        cam.angle_y = math.radians(sc.fov)
    else:
        cam.angle_x = math.radians(sc.fov)
    cam.clip_start = 1e-4
    cam.clip_end = 1e6
    cobj = bpy.data.objects.new("camera", cam)
    M = F4 @ C @ mathutils.Matrix.Diagonal((1.0, 1.0, -1.0, 1.0))
    rot = M.to_3x3()
    for i in range(3):
        rot.col[i] = rot.col[i].normalized()
    cobj.matrix_world = mathutils.Matrix.Translation(M.translation) @ rot.to_4x4()
    scene.collection.objects.link(cobj)
    scene.camera = cobj
    # A black world that Cycles neither shows nor samples.
    world = bpy.data.worlds.new("black")
    world.use_nodes = True
    bg = world.node_tree.nodes.get("Background")
    bg.inputs["Color"].default_value = (0, 0, 0, 1)
    bg.inputs["Strength"].default_value = 0.0
    world.cycles.sampling_method = "NONE"
    scene.world = world

    r = scene.render
    r.engine = "CYCLES"
    r.resolution_x, r.resolution_y, r.resolution_percentage = w, h, 100
    r.pixel_aspect_x = r.pixel_aspect_y = 1.0
    r.threads_mode = "FIXED"
    r.threads = args.threads
    r.use_persistent_data = True
    r.film_transparent = False
    r.use_compositing = False
    r.use_sequencer = False
    r.image_settings.file_format = "OPEN_EXR"
    r.image_settings.color_mode = "RGB"
    r.image_settings.color_depth = "32"
    r.image_settings.exr_codec = "ZIP"
    scene.view_settings.view_transform = "Standard"
    scene.view_settings.look = "None"
    scene.view_settings.exposure = 0.0
    scene.view_settings.gamma = 1.0
    c = scene.cycles
    c.device = "CPU"
    c.use_adaptive_sampling = False
    c.use_denoising = False
    c.sample_clamp_direct = 0.0
    c.sample_clamp_indirect = 0.0
    c.blur_glossy = 0.0
    c.light_sampling_threshold = 0.0
    c.caustics_reflective = True
    c.caustics_refractive = True
    # pbrt's maxdepth counts scattering events of a path; Cycles' max bounces
    # likewise (0 = direct light only is pbrt's maxdepth 1).
    b = max(sc.maxdepth - 1, 0)
    c.max_bounces = b
    c.diffuse_bounces = b
    c.glossy_bounces = b
    c.transmission_bounces = b
    c.transparent_max_bounces = b
    c.volume_bounces = 0
    c.min_light_bounces = 0
    c.min_transparent_bounces = 0
    c.use_animated_seed = False
    c.filter_width = 1.0
    c.pixel_filter_type = "BOX"
    c.film_exposure = 1.0
    c.use_auto_tile = False
    scene.view_layers[0].use_pass_combined = True
    return scene


def render(scene, spp, seed, outpath):
    # With persistent data Cycles keeps the scene's sample count of the first
    # render; the view layer's count is read again for every render.
    scene.cycles.samples = spp
    scene.cycles.use_layer_samples = "USE"
    scene.view_layers[0].samples = spp
    scene.cycles.seed = seed
    t0, c0 = time.perf_counter(), time.process_time()
    bpy.ops.render.render(write_still=False)
    t, c = time.perf_counter() - t0, time.process_time() - c0
    img = bpy.data.images["Render Result"]
    tmp = outpath + ".tmp.exr"
    img.save_render(tmp, scene=scene)
    os.replace(tmp, outpath)
    return t, c


class Args:
    pass


def parse_args(argv):
    a = Args()
    a.scene, a.width, a.height, a.threads, a.renders = None, 0, 0, 2, []
    i = 0
    while i < len(argv):
        o = argv[i]
        if o in ("--width", "--height", "--threads") and i + 1 < len(argv):
            setattr(a, o[2:], int(argv[i + 1]))
            i += 2
        elif o == "--filter" and i + 1 < len(argv):
            if argv[i + 1] != "box":
                raise PbrtError("--filter takes box")
            i += 2
        elif o == "--render" and i + 1 < len(argv):
            spp, seed, out = argv[i + 1].split(":", 2)
            a.renders.append((int(spp), int(seed), out))
            i += 2
        elif a.scene is None and not o.startswith("--"):
            a.scene = o
            i += 1
        else:
            raise PbrtError("pbrt_to_blender: bad option %s" % o)
    if a.scene is None:
        raise PbrtError("usage: ... -- SCENE.pbrt [--width W] [--height H] [--threads N] "
                        "[--render SPP:SEED:OUT.exr]...")
    return a


def main():
    argv = sys.argv[sys.argv.index("--") + 1 :] if "--" in sys.argv else []
    try:
        args = parse_args(argv)
        sc = load(args.scene)
        scene = build(sc, args)
    except PbrtError as e:
        print("pbrt_to_blender: %s" % e, file=sys.stderr)
        sys.stdout.flush()
        os._exit(1)
    ntri = sum(len(m[3]) for m in sc.meshes)
    print("CYCLES_SCENE %s %dx%d maxdepth %d meshes %d triangles %d sampler %s"
          % (args.scene, scene.render.resolution_x, scene.render.resolution_y, sc.maxdepth,
             len(sc.meshes), ntri, scene.cycles.sampling_pattern))
    if args.renders:
        warm = os.path.join(os.path.dirname(os.path.abspath(args.renders[0][2])), "cycles_warm.exr")
        render(scene, 1, 0, warm)
        os.remove(warm)
    for spp, seed, out in args.renders:
        t, c = render(scene, spp, seed, out)
        print("CYCLES_RENDER %d %d %.6f %.6f %s" % (spp, seed, t, c, out))
        sys.stdout.flush()
    sys.stdout.flush()
    os._exit(0)


main()
