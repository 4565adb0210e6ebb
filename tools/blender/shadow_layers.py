# shadow_layers.py: a Blender compositor node tree for a shadowlayers render.
#
#   blender -b --python tools/blender/shadow_layers.py -- render.exr [options]
#
# Loads the multi-layer EXR (channel names as `shadowlayers render` writes
# them by default: R G B, Shadow.<caster>[_Light<i>][_Direct|_Indirect].R,
# Scattered.<caster>.R, Samples.Y) and builds, in the scene's compositor:
#   - one Image node per EXR layer: the image (Blender's unnamed layer, whose
#     passes are Combined and Samples), "Shadow" (one pass per caster and
#     sub-layer) and "Scattered";
#   - per shadow layer P, a "Shadow edit" group node with a Strength k and a
#     Tint t control, wired as `shadowlayers composite` defines them
#     (src/tools/composite.h, without reshaping): its Contribution is
#     P - k t P per channel, its Ratio the shadow ratio 1 - k t P / (I + P)
#     (1 where I + P = 0), which is what `composite --ratio` writes;
#   - O = I + the sum of the contributions, in the file's layer order, into
#     the Composite and Viewer nodes.
# With every strength and tint 1, every contribution is 0 and O = I.
# As with `composite`, edit a caster or its sub-layers, not both (their
# light overlaps).
#
# Options (after "--"):
#   --strength LAYER=K      set a group's Strength (LAYER as composite takes it:
#                           Glass, Glass_Light0_Direct, Shadow.Glass, Glass.001)
#   --tint LAYER=R,G,B      set a group's Tint (also LAYER=V for grey)
#   --ratio LAYER           the Composite node shows LAYER's ratio instead of O
#   --save FILE.blend       save the .blend (default: render.exr with .blend)
#   --render OUT.exr        render the compositor headless to a float RGB EXR
#   --list                  print the layers and passes Blender reports, as
#                           "layer<TAB>pass<TAB>channels", and continue
import os
import re
import sys

import bpy

GROUP_NAME = "Shadow edit"


def fail(msg):
    print("shadow_layers.py: error: " + msg, file=sys.stderr)
    sys.exit(2)


def parse_args(argv):
    args = argv[argv.index("--") + 1:] if "--" in argv else []
    opts = {"exr": None, "strength": {}, "tint": {}, "ratio": None, "save": None,
            "render": None, "list": False}
    i = 0
    while i < len(args):
        a = args[i]
        if a in ("--strength", "--tint", "--ratio", "--save", "--render"):
            if i + 1 >= len(args):
                fail(a + " needs a value")
            v = args[i + 1]
            i += 2
            if a in ("--strength", "--tint"):
                if "=" not in v:
                    fail(a + " takes LAYER=VALUE, not " + v)
                name, val = v.split("=", 1)
                try:
                    nums = [float(x) for x in val.split(",")]
                except ValueError:
                    fail(a + ": not a number: " + val)
                if a == "--strength":
                    if len(nums) != 1:
                        fail("--strength takes one number")
                    opts["strength"][name] = nums[0]
                else:
                    if len(nums) == 1:
                        nums = nums * 3
                    if len(nums) != 3:
                        fail("--tint takes R,G,B or one grey value")
                    opts["tint"][name] = nums
            else:
                opts[a[2:]] = v
        elif a == "--list":
            opts["list"] = True
            i += 1
        elif a.startswith("--"):
            fail("unknown option " + a)
        else:
            if opts["exr"]:
                fail("one EXR only")
            opts["exr"] = a
            i += 1
    if not opts["exr"]:
        fail("usage: blender -b --python shadow_layers.py -- render.exr [options]")
    return opts


def exr_size(path):
    """Width and height of the EXR's data window, from its header (Blender
    reports 0 x 0 for multi-layer images)."""
    import struct
    with open(path, "rb") as f:
        head = f.read(1 << 16)
    if head[:4] != b"\x76\x2f\x31\x01":
        fail(path + ": not an OpenEXR file")
    pos = 8
    while pos < len(head) and head[pos] != 0:
        end = head.index(b"\0", pos)
        name = head[pos:end]
        tend = head.index(b"\0", end + 1)
        size = struct.unpack_from("<i", head, tend + 1)[0]
        if name == b"dataWindow":
            x0, y0, x1, y1 = struct.unpack_from("<4i", head, tend + 5)
            return x1 - x0 + 1, y1 - y0 + 1
        pos = tend + 5 + size
    fail(path + ": no dataWindow in the header")


def layers_of(node):
    """The layer names Blender offers for a multi-layer image, the unnamed one
    (index 0, which Python cannot name) left out."""
    try:
        node.layer = "\x01"
    except TypeError as e:
        msg = str(e)
        if "not found in (" in msg:
            inner = msg.split("not found in (", 1)[1].rsplit(")", 1)[0]
            return [s.strip().strip("'") for s in inner.split(",") if s.strip()]
    return []


def passes(node):
    return [o for o in node.outputs if o.enabled]


def edit_group():
    """The group node that edits one shadow layer: Contribution = P - k t P,
    Ratio = 1 - k t P / (I + P)."""
    g = bpy.data.node_groups.get(GROUP_NAME)
    if g:
        return g
    g = bpy.data.node_groups.new(GROUP_NAME, "CompositorNodeTree")
    g.inputs.new("NodeSocketColor", "Image")
    g.inputs.new("NodeSocketColor", "Shadow")
    s = g.inputs.new("NodeSocketFloat", "Strength")
    s.default_value = 1.0
    t = g.inputs.new("NodeSocketColor", "Tint")
    t.default_value = (1.0, 1.0, 1.0, 1.0)
    g.outputs.new("NodeSocketColor", "Contribution")
    g.outputs.new("NodeSocketColor", "Ratio")
    n = g.nodes
    gi = n.new("NodeGroupInput")
    go = n.new("NodeGroupOutput")
    gi.location, go.location = (-700, 0), (500, 0)

    def mix(op, x, y, label):
        m = n.new("CompositorNodeMixRGB")
        m.blend_type = op
        m.use_alpha = False
        m.use_clamp = False
        m.inputs[0].default_value = 1.0
        m.label = label
        m.location = (x, y)
        return m

    kt = mix("MULTIPLY", -450, 150, "k t")
    g.links.new(gi.outputs["Tint"], kt.inputs[1])
    g.links.new(gi.outputs["Strength"], kt.inputs[2])
    ktp = mix("MULTIPLY", -200, 150, "k t P")
    g.links.new(kt.outputs[0], ktp.inputs[1])
    g.links.new(gi.outputs["Shadow"], ktp.inputs[2])
    contrib = mix("SUBTRACT", 50, 150, "P - k t P")
    g.links.new(gi.outputs["Shadow"], contrib.inputs[1])
    g.links.new(ktp.outputs[0], contrib.inputs[2])
    g.links.new(contrib.outputs[0], go.inputs["Contribution"])
    # Ratio: U = I + P; P / U (Blender's divide keeps P = 0 where U = 0, so
    # the ratio is 1 there, as composite's); 1 - k t (P / U).
    u = mix("ADD", -450, -150, "U = I + P")
    g.links.new(gi.outputs["Image"], u.inputs[1])
    g.links.new(gi.outputs["Shadow"], u.inputs[2])
    pu = mix("DIVIDE", -200, -150, "P / U")
    g.links.new(gi.outputs["Shadow"], pu.inputs[1])
    g.links.new(u.outputs[0], pu.inputs[2])
    ktpu = mix("MULTIPLY", 50, -150, "k t P / U")
    g.links.new(kt.outputs[0], ktpu.inputs[1])
    g.links.new(pu.outputs[0], ktpu.inputs[2])
    ratio = mix("SUBTRACT", 300, -150, "ratio")
    ratio.inputs[1].default_value = (1.0, 1.0, 1.0, 1.0)
    g.links.new(ktpu.outputs[0], ratio.inputs[2])
    g.links.new(ratio.outputs[0], go.inputs["Ratio"])
    return g


def bare(name):
    """A layer as composite takes it -> its pass: without "Shadow.", dots
    (original caster names, the paper's sub-layers) as "_"."""
    name = name[len("Shadow."):] if name.startswith("Shadow.") else name
    return name.replace(".", "_")


def main():
    opts = parse_args(sys.argv)
    path = os.path.abspath(opts["exr"])
    if not os.path.isfile(path):
        fail("no such file: " + path)
    img = bpy.data.images.load(path, check_existing=True)
    img.reload()
    _ = len(img.pixels)  # decodes the file, so its layers are known
    if img.type != "MULTILAYER":
        fail(path + ": not a multi-layer EXR (Blender reads it as " + img.type + ")")
    width, height = exr_size(path)

    scene = bpy.context.scene
    scene.use_nodes = True
    tree = scene.node_tree
    tree.nodes.clear()
    scene.render.resolution_x, scene.render.resolution_y = width, height
    scene.render.resolution_percentage = 100
    scene.render.use_compositing = True
    scene.render.use_sequencer = False
    scene.render.dither_intensity = 0.0
    scene.view_settings.view_transform = "Standard"
    scene.view_settings.look = "None"
    scene.view_settings.exposure = 0.0
    scene.view_settings.gamma = 1.0

    image_node = tree.nodes.new("CompositorNodeImage")
    image_node.image = img
    image_node.label = "Image (R G B, Samples)"
    image_node.location = (-900, 300)
    names = layers_of(image_node)
    by_layer = {"": image_node}
    y = 0
    for lay in names:
        n = tree.nodes.new("CompositorNodeImage")
        n.image = img
        n.layer = lay
        n.label = lay
        n.location = (-900, y)
        y -= 400
        by_layer[lay] = n
    if opts["list"]:
        for lay, n in by_layer.items():
            for o in passes(n):
                print("LAYER\t%s\t%s\t%s" % (lay, o.name, o.type))

    group = edit_group()
    shadow = by_layer.get("Shadow")
    edits = []
    columns = {}  # one column (a frame) of group nodes per caster
    if shadow:
        for o in passes(shadow):
            caster = re.sub(r"(_Light[0-9]+)?(_Direct|_Indirect)?$", "", o.name) or o.name
            if caster not in columns:
                f = tree.nodes.new("NodeFrame")
                f.label = "caster " + caster
                f.label_size = 24
                columns[caster] = [f, 0]
            frame, row = columns[caster]
            col = list(columns).index(caster)
            columns[caster][1] += 1
            e = tree.nodes.new("CompositorNodeGroup")
            e.node_tree = group
            e.label = o.name
            e.name = "Shadow." + o.name
            e.width = 200
            e.parent = frame
            e.location = (-450 + 260 * col, 300 - 250 * row)
            tree.links.new(image_node.outputs["Combined"], e.inputs["Image"])
            tree.links.new(o, e.inputs["Shadow"])
            edits.append((o.name, e))
    known = {n for n, _ in edits}
    for table, sock in (("strength", "Strength"), ("tint", "Tint")):
        for name, v in opts[table].items():
            if bare(name) not in known:
                fail("unknown layer %s; the layers are: %s" % (name, ", ".join(sorted(known))))
            e = dict(edits)[bare(name)]
            e.inputs[sock].default_value = v if sock == "Strength" else (v[0], v[1], v[2], 1.0)

    # O = I + contributions, in the file's (sorted) layer order like composite.
    acc = image_node.outputs["Combined"]
    x, y = -450 + 260 * len(columns) + 80, 400
    for name, e in sorted(edits, key=lambda t: t[0]):
        m = tree.nodes.new("CompositorNodeMixRGB")
        m.blend_type = "ADD"
        m.use_alpha = False
        m.use_clamp = False
        m.inputs[0].default_value = 1.0
        m.label = "+ " + name
        m.location = (x, y)
        m.hide = True
        y -= 40
        tree.links.new(acc, m.inputs[1])
        tree.links.new(e.outputs["Contribution"], m.inputs[2])
        acc = m.outputs[0]
    if opts["ratio"]:
        name = bare(opts["ratio"])
        if name not in known:
            fail("unknown layer %s for --ratio" % opts["ratio"])
        acc = dict(edits)[name].outputs["Ratio"]
    comp = tree.nodes.new("CompositorNodeComposite")
    comp.use_alpha = False
    comp.location = (x + 250, 400)
    tree.links.new(acc, comp.inputs["Image"])
    viewer = tree.nodes.new("CompositorNodeViewer")
    viewer.location = (x + 250, 200)
    tree.links.new(acc, viewer.inputs["Image"])
    for n in tree.nodes:
        n.select = False

    save = opts["save"] or os.path.splitext(path)[0] + ".blend"
    bpy.ops.wm.save_as_mainfile(filepath=os.path.abspath(save))
    print("shadow_layers.py: %d shadow layers; saved %s" % (len(edits), save))
    if opts["render"]:
        out = os.path.abspath(opts["render"])
        r = scene.render
        r.image_settings.file_format = "OPEN_EXR"
        r.image_settings.color_depth = "32"
        r.image_settings.color_mode = "RGB"
        r.image_settings.exr_codec = "ZIP"
        r.filepath = out
        r.use_file_extension = False
        bpy.ops.render.render(write_still=True)
        if not os.path.isfile(out):
            fail("the render wrote no " + out)
        print("shadow_layers.py: rendered " + out)


main()
