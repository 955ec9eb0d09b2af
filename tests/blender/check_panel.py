# The voxrig panel in a real Blender window (under Xvfb), in two runs:
#   blender -b --factory-startup --python check_panel.py -- --prepare --zip Z --scan S:THR --blend B
#       installs and enables the add-on (saved in the user preferences), imports the scan, opens
#       the 3D view's sidebar and saves B;
#   blender B --python check_panel.py -- --out DIR
#       (a real window) writes DIR/region.json with where the sidebar's tab strip is, waits for
#       test_panel.sh to click the voxrig tab with xdotool (Blender 3.4 has no API to pick a
#       tab), then saves DIR/panel.png (bpy.ops.screen.screenshot) and DIR/panel.json: every text
#       the panel draws, its width at the UI's font size, and the room the default sidebar gives it.
import argparse
import json
import os
import sys
import time

import bpy

argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
ap = argparse.ArgumentParser()
ap.add_argument("--prepare", action="store_true")
ap.add_argument("--zip")
ap.add_argument("--scan")
ap.add_argument("--blend")
ap.add_argument("--out")
a = ap.parse_args(argv)

if a.prepare:
    bpy.ops.preferences.addon_install(filepath=a.zip, overwrite=True)
    bpy.ops.preferences.addon_enable(module="voxrig_blender")
    bpy.ops.wm.save_userpref()
    path, _, thr = a.scan.partition(":")
    assert bpy.ops.voxrig.import_volume(filepath=path, threshold=float(thr)) == {"FINISHED"}
    for screen in bpy.data.screens:
        for area in screen.areas:
            for space in area.spaces:
                if space.type == "VIEW_3D":
                    space.show_region_ui = True
    bpy.ops.wm.save_as_mainfile(filepath=a.blend)
    sys.exit(0)

import blf  # noqa: E402
import voxrig_blender.ui as ui  # noqa: E402

state = {"drawn": 0.0, "start": time.time(), "done": False}
original_draw = ui.VOXRIG_PT_panel.draw


def draw(self, context):
    state["drawn"] = time.time()
    original_draw(self, context)


ui.VOXRIG_PT_panel.draw = draw
# A panel class's draw is looked up on the registered type: register it again with the wrapper.
bpy.utils.unregister_class(ui.VOXRIG_PT_look)
bpy.utils.unregister_class(ui.VOXRIG_PT_cut)
bpy.utils.unregister_class(ui.VOXRIG_PT_panel)
for c in (ui.VOXRIG_PT_panel, ui.VOXRIG_PT_look, ui.VOXRIG_PT_cut):
    bpy.utils.register_class(c)


def view3d():
    win = bpy.context.window_manager.windows[0]
    for area in win.screen.areas:
        if area.type == "VIEW_3D":
            for region in area.regions:
                if region.type == "UI":
                    return win, area, region
    return win, None, None


class Recorder:
    """A stand-in for the panel's layout that keeps what each widget would show."""

    def __init__(self, texts):
        self.texts = texts
        self.active = True

    def _sub(self, *a, **k):
        return Recorder(self.texts)

    row = column = box = split = _sub

    def label(self, text="", icon="NONE", **k):
        self.texts.append(("label", text, icon != "NONE"))

    def operator(self, idname, text=None, icon="NONE", **k):
        if text is None:
            mod, name = idname.split(".")
            text = getattr(getattr(bpy.ops, mod), name).get_rna_type().name
        self.texts.append(("button", text, icon != "NONE"))

        class Props:
            def __setattr__(s, n, v):
                pass
        return Props()

    def prop(self, data, name, text=None, **k):
        p = data.bl_rna.properties[name]
        shown = p.name if text is None else text
        value = getattr(data, name)
        if p.type == "BOOLEAN":
            self.texts.append(("check", shown, True))
            return
        if p.type == "ENUM":
            shown = (shown + ": " if shown else "") + p.enum_items[value].name if value in p.enum_items else shown
        elif p.type == "FLOAT":
            shown = (shown + ": " if shown else "") + f"{value:.3f}"
        elif p.type == "INT":
            shown = (shown + ": " if shown else "") + f"{value}"
        elif p.type == "STRING":
            shown = (shown + ": " if shown else "") + str(value)
        self.texts.append(("field", shown, False))

    def template_list(self, *a, **k):
        pass

    def template_color_ramp(self, *a, **k):
        pass


def measure(region):
    texts = []
    panel = ui.VOXRIG_PT_panel
    fake = type("P", (), {"layout": Recorder(texts), "draw_import": panel.draw_import})()
    original_draw(fake, bpy.context)
    scale = bpy.context.preferences.system.ui_scale
    points = bpy.context.preferences.ui_styles[0].widget.points
    blf.size(0, points * scale, 72)
    # Room for a text in a box of the panel: the region less the tab strip, the panel's and the
    # box's margins, and an icon where there is one.
    room = region.width - scale * (20 + 2 * 10 + 2 * 8)
    rows = []
    for kind, text, icon in texts:
        w = blf.dimensions(0, text)[0] + (scale * 20 if icon or kind == "check" else 0)
        rows.append({"kind": kind, "text": text, "width": round(w, 1), "fits": w <= room})
    return {"room": round(room, 1), "region_width": region.width, "ui_scale": scale, "texts": rows}


def tick():
    win, area, region = view3d()
    if region is None:
        return 0.2
    if not os.path.exists(os.path.join(a.out, "region.json")):
        # The tab strip runs down the sidebar's right edge (window coordinates, origin bottom left).
        with open(os.path.join(a.out, "region.json"), "w") as f:
            json.dump({"window": [win.x, win.y, win.width, win.height],
                       "region": [region.x, region.y, region.width, region.height],
                       "tab_x": region.x + region.width - 12 * bpy.context.preferences.system.ui_scale}, f)
    if state["drawn"] and time.time() - state["drawn"] < 2 and not state["done"]:
        state["done"] = True
        with bpy.context.temp_override(window=win, area=area, region=region):
            bpy.ops.screen.screenshot(filepath=os.path.join(a.out, "panel.png"))
        with open(os.path.join(a.out, "panel.json"), "w") as f:
            json.dump(measure(region), f, indent=1)
        bpy.ops.wm.quit_blender()
        return None
    if time.time() - state["start"] > 60:
        print("voxrig's panel never drew", file=sys.stderr)
        bpy.ops.wm.quit_blender()
        return None
    return 0.2


bpy.app.timers.register(tick, first_interval=1.0)
