"""The click path in a real Blender window (run under Xvfb by tests/blender/test_ui.py).

Started without `-b`, so timers fire and modal operators run. From a timer it does what a user
does: two curves, select the source then the target, click "Geodesic Morph" (the operator
invoked with 'INVOKE_DEFAULT' in the 3D view), watch the modal operator run, press Esc (a
simulated event; Blender is started with --enable-event-simulate) and check that the scene is
exactly as before, run again to the end and check the bake, click once more (the same curves and
settings: baked at once from that solve, with no modal run), then take a screenshot of the window
with the "Morph" sidebar tab open (`xwd -root`: `screen.screenshot` is black on OpenGL).

Arguments after `--`: --module NAME --report JSON --shots DIR [--timeout SECONDS]
It writes the JSON report and exits 0 when every check passed, 1 otherwise.
"""

import argparse
import json
import os
import subprocess
import sys
import time
import traceback

sys.path.insert(0, os.path.dirname(__file__))

import bpy
from _scene import MORPH, SOURCE, TARGET, describe_bake, make_pair, select_pair, snapshot

parser = argparse.ArgumentParser()
parser.add_argument("--module", required=True)
parser.add_argument("--report", required=True)
parser.add_argument("--shots", required=True)
parser.add_argument("--timeout", type=float, default=480)
ARGS = parser.parse_args(sys.argv[sys.argv.index("--") + 1 :])

# Before the first redraw, or the splash screen covers the window.
bpy.context.preferences.view.show_splash = False
T0 = time.monotonic()
REPORT: dict = {"ok": False, "steps": [], "blender": bpy.app.version_string}
POLL = 0.25


def log(message: str, **data) -> None:
    entry = {"t": round(time.monotonic() - T0, 2), "message": message, **data}
    REPORT["steps"].append(entry)
    print("ui_click:", json.dumps(entry, ensure_ascii=False), flush=True)


def check(condition: bool, message: str) -> None:
    if not condition:
        raise AssertionError(message)


def finish(ok: bool, error: str | None = None) -> None:
    REPORT["ok"] = ok
    REPORT["seconds"] = round(time.monotonic() - T0, 2)
    if error:
        REPORT["error"] = error
        print("ui_click: FAILED\n" + error, flush=True)
    with open(ARGS.report, "w") as f:
        json.dump(REPORT, f, indent=1, ensure_ascii=False)
    # Quit at once with the verdict as the exit code: wm.quit_blender always exits 0, and a
    # SystemExit raised in a timer is only printed.
    sys.stdout.flush()
    os._exit(0 if ok else 1)


def view3d():
    """The window, the largest 3D view in it, and its main and sidebar regions."""
    window = bpy.context.window_manager.windows[0]
    areas = [a for a in window.screen.areas if a.type == "VIEW_3D"]
    check(bool(areas), "no 3D view in the default screen")
    area = max(areas, key=lambda a: a.width * a.height)
    regions = {r.type: r for r in area.regions}
    return window, area, regions["WINDOW"], regions["UI"]


def morph_running(window) -> bool:
    return any("geodesic_morph" in op.bl_idname.lower() for op in window.modal_operators)


PROGRESS: list[dict] = []
RUNNING_HOOK: list = [None]


def sample_progress() -> None:
    """Note the running job's latest progress, read where the add-on's sidebar reads it
    (the operator module's RUNNING list of (label, job)); optional, as it is internal."""
    if RUNNING_HOOK[0] is None:
        name = f"{ARGS.module}.addon.operators.geodesic_morph"
        RUNNING_HOOK[0] = getattr(sys.modules.get(name), "RUNNING", None)
    for _, job in RUNNING_HOOK[0] or ():
        progress = getattr(job, "latest_progress", None)
        if progress is not None:
            sample = {k: getattr(progress, k, None) for k in ("stage", "iteration", "fraction")}
            if not PROGRESS or PROGRESS[-1] != sample:
                PROGRESS.append(sample)


def screenshot(name: str) -> str:
    """The whole X screen, as Blender last drew it, into an .xwd file."""
    path = os.path.join(ARGS.shots, name + ".xwd")
    subprocess.run(["xwd", "-root", "-silent", "-out", path], check=True, timeout=30)
    return path


def redraw(window, area) -> None:
    for region in area.regions:
        region.tag_redraw()
    with bpy.context.temp_override(window=window, area=area):
        bpy.ops.wm.redraw_timer(type="DRAW_WIN_SWAP", iterations=1)


def key_coordinates(name: str = MORPH) -> list[list[float]]:
    """Every shape key's point coordinates, in order."""
    values = []
    for block in bpy.data.objects[name].data.shape_keys.key_blocks:
        coordinates = [0.0] * (3 * len(block.data))
        block.data.foreach_get("co", coordinates)
        values.append(coordinates)
    return values


def invoke(window, area, region) -> set:
    with bpy.context.temp_override(window=window, area=area, region=region):
        return bpy.ops.curve_morph.geodesic_morph("INVOKE_DEFAULT")


def scenario():
    """The steps, as a generator: each `yield` waits that many seconds for Blender to run."""
    yield 0.5
    if ARGS.module not in bpy.context.preferences.addons:
        bpy.ops.preferences.addon_enable(module=ARGS.module)
    log("add-on enabled", module=ARGS.module)

    window, area, main, sidebar = view3d()
    with bpy.context.temp_override(window=window, area=area, region=main):
        source, target = make_pair()
        select_pair(source, target)
    area.spaces.active.show_region_ui = True
    yield 0.5
    window, area, main, sidebar = view3d()
    sidebar.active_panel_category = "Morph"
    redraw(window, area)
    yield 0.5
    check(sidebar.active_panel_category == "Morph", "the sidebar has no 'Morph' tab")
    before = snapshot()
    log("scene ready", objects=before["datablocks"]["objects"])

    # 1. Click, watch it run, press Esc.
    result = invoke(window, area, main)
    log("invoked", result=sorted(result))
    check("RUNNING_MODAL" in result, f"the operator did not start modally: {result}")
    # Esc after a few polls that saw it running: a warm solve takes only about 2 s here, so
    # waiting longer would race the end of the run.
    started = time.monotonic()
    for _ in range(3):
        yield POLL
        check(morph_running(window), "the modal operator ended before Esc could be pressed")
        sample_progress()
    log("running", seconds=round(time.monotonic() - started, 2), progress=PROGRESS[-1:])

    x, y = main.x + main.width // 2, main.y + main.height // 2
    window.event_simulate(type="ESC", value="PRESS", x=x, y=y)
    window.event_simulate(type="ESC", value="RELEASE", x=x, y=y)
    pressed = time.monotonic()
    while morph_running(window):
        check(time.monotonic() - pressed < 30, "Esc did not stop the operator within 30 s")
        yield POLL
    # A few more ticks, so a clean-up the operator leaves to a later timer has happened too.
    yield 1.0
    after_cancel = snapshot()
    check(after_cancel == before, f"Esc left the scene changed: {after_cancel} != {before}")
    log("cancelled, scene unchanged", seconds=round(time.monotonic() - pressed, 2))

    # 2. Click again and let it finish.
    window, area, main, sidebar = view3d()
    select_pair(bpy.data.objects[SOURCE], bpy.data.objects[TARGET])
    result = invoke(window, area, main)
    check("RUNNING_MODAL" in result, f"the second run did not start modally: {result}")
    started = time.monotonic()
    polls = 0
    PROGRESS.clear()
    while morph_running(window):
        polls += 1
        check(time.monotonic() - started < ARGS.timeout, "the solve did not finish in time")
        sample_progress()
        if polls == 2:
            REPORT["running_shot"] = screenshot("running")
        yield POLL
    seconds = round(time.monotonic() - started, 2)
    bake = describe_bake()
    log("finished", seconds=seconds, polls=polls, bake=bake)
    check(bake is not None, f"no {MORPH!r} after the run finished")
    check(bake["type"] == "CURVE" and bake.get("use_relative") is False, f"bad bake {bake}")
    check(len(bake.get("keys", [])) >= 3, f"too few shape keys: {bake}")
    check(len(bake.get("eval_time_frames", [])) >= 2, f"eval_time is not keyed: {bake}")
    after = snapshot()
    for name in (SOURCE, TARGET):
        check(after["objects"][name] == before["objects"][name], f"{name} was changed")
    added = set(after["datablocks"]["objects"]) - set(before["datablocks"]["objects"])
    check(added == {MORPH}, f"the run added {added}, not only {MORPH!r}")
    REPORT["bake"] = bake
    REPORT["progress"] = PROGRESS[:]
    # The operator's progress, as the add-on's job reports it to the status bar and sidebar.
    if RUNNING_HOOK[0] is not None:
        check(bool(PROGRESS), "the finished run reported no progress while it ran")
    REPORT["solve_seconds"] = seconds

    # 2b. The same click again: this session has solved these curves with these settings, so
    # the morph is baked anew from that solve at once, without a modal run.
    solved_keys = key_coordinates()
    select_pair(bpy.data.objects[SOURCE], bpy.data.objects[TARGET])
    result = invoke(window, area, main)
    check(result == {"FINISHED"}, f"the repeated click did not reuse the solve: {result}")
    check(not morph_running(window), "the repeated click started a modal run")
    check(describe_bake() == bake, f"the reused solve baked {describe_bake()}, not {bake}")
    check(key_coordinates() == solved_keys, "the reused solve baked other shape keys")
    log("repeated click baked at once from the same solve")

    # 3. Preview Pairing on the pair, then the sidebar "Morph" panel with the morph active,
    # for the docs.
    select_pair(bpy.data.objects[SOURCE], bpy.data.objects[TARGET])
    with bpy.context.temp_override(window=window, area=area, region=main):
        result = bpy.ops.curve_morph.preview_pairing()
    preview = bpy.context.scene.curve_morph.pairing_preview
    check(result == {"FINISHED"} and preview == "0→0", f"the preview gave {result}, {preview!r}")
    check(describe_bake() == bake, "the preview changed the morph")
    log("pairing previewed", preview=preview)
    bpy.context.view_layer.objects.active = bpy.data.objects[MORPH]
    window, area, main, sidebar = view3d()
    sidebar.active_panel_category = "Morph"
    redraw(window, area)
    yield 1.0
    redraw(window, area)
    yield 0.5
    REPORT["panel_shot"] = screenshot("panel")
    # Blender's region rectangles are in window pixels from the bottom left.
    REPORT["window"] = {"width": window.width, "height": window.height}
    REPORT["sidebar"] = {"x": sidebar.x, "y": sidebar.y, "w": sidebar.width, "h": sidebar.height}
    log("screenshot taken", sidebar=REPORT["sidebar"], window=REPORT["window"])


STEPS = scenario()


def tick():
    try:
        delay = next(STEPS)
    except StopIteration:
        finish(True)
    except Exception:
        finish(False, traceback.format_exc())
    if time.monotonic() - T0 > ARGS.timeout + 120:
        finish(False, "the whole scenario ran out of time")
    return delay


bpy.app.timers.register(tick, first_interval=1.0)
