# screenshot.py: a PNG of Blender's compositor showing the node tree that
# shadow_layers.py saved in a .blend (the README's picture). Needs a display:
#   xvfb-run -a -s "-screen 0 1920x1200x24" blender --factory-startup FILE.blend \
#       --python tools/blender/screenshot.py -- OUT.png
# Steps run from timers, so that the window is drawn between them.
import sys

import bpy

out = sys.argv[sys.argv.index("--") + 1]


def node_area():
    win = bpy.context.window_manager.windows[0]
    areas = sorted(win.screen.areas, key=lambda a: a.width * a.height, reverse=True)
    return win, areas[0]


def to_compositor():
    win, area = node_area()
    area.type = "NODE_EDITOR"
    area.ui_type = "CompositorNodeTree"
    space = area.spaces.active
    space.show_backdrop = False
    space.show_region_ui = False
    space.show_region_toolbar = False
    with bpy.context.temp_override(window=win, area=area):
        bpy.ops.screen.screen_full_area(use_hide_panels=True)
    return None


def frame_all():
    """Zooms out and pans until the view holds every node (node.view_all
    leaves the view unchanged when run from a script under Xvfb)."""
    win, area = node_area()
    region = next(r for r in area.regions if r.type == "WINDOW")
    space = area.spaces.active
    if space.node_tree is None:
        space.node_tree = bpy.context.scene.node_tree
    tree = bpy.context.scene.node_tree
    xs = [n.location.x for n in tree.nodes if n.type != "FRAME"]
    ys = [n.location.y for n in tree.nodes if n.type != "FRAME"]
    x0, x1 = min(xs) - 60, max(xs) + 300
    y0, y1 = min(ys) - 320, max(ys) + 80
    with bpy.context.temp_override(window=win, screen=win.screen, area=area, region=region):
        for _ in range(40):
            v0 = region.view2d.region_to_view(0, 0)
            v1 = region.view2d.region_to_view(region.width, region.height)
            if v1[0] - v0[0] >= x1 - x0 and v1[1] - v0[1] >= y1 - y0:
                break
            bpy.ops.view2d.zoom_out()
        v0 = region.view2d.region_to_view(0, 0)
        v1 = region.view2d.region_to_view(region.width, region.height)
        # Pan so the centre of the nodes is the centre of the view.
        scale = region.width / (v1[0] - v0[0])
        dx = ((x0 + x1) / 2 - (v0[0] + v1[0]) / 2) * scale
        dy = ((y0 + y1) / 2 - (v0[1] + v1[1]) / 2) * scale
        bpy.ops.view2d.pan(deltax=int(dx), deltay=int(dy))
        v0 = region.view2d.region_to_view(0, 0)
        v1 = region.view2d.region_to_view(region.width, region.height)
        print("screenshot.py: view %s - %s, nodes %s - %s" % (v0, v1, (x0, y0), (x1, y1)))
    return None


def save():
    win, _ = node_area()
    with bpy.context.temp_override(window=win):
        bpy.ops.screen.screenshot(filepath=out)
    print("screenshot.py: wrote " + out)
    bpy.ops.wm.quit_blender()
    return None


bpy.context.preferences.view.smooth_view = 0
bpy.app.timers.register(to_compositor, first_interval=1.0)
bpy.app.timers.register(frame_all, first_interval=3.0)
bpy.app.timers.register(save, first_interval=5.5)
