"""The batch command in Blender 4.3: `blender -b -c curve_morph --blend ... --out ...`."""

from __future__ import annotations

import json

SOURCE, TARGET = "A", "B"
MORPH = f"{SOURCE} → {TARGET}"


def inspect(chroot, blend: str, name: str) -> dict:
    chroot.blender_python("inspect_blend.py", blend, f"/scratch/{name}.json", timeout=120)
    return json.loads((chroot.scratch / f"{name}.json").read_text())


def test_cli_batch(chroot, installed: str, scene_blend: str) -> None:
    """The command registered by the installed extension, enabled from the user preferences
    the install wrote (no --addons, no script), bakes the morph into the output .blend and
    leaves the source and target as they were."""
    result = chroot.run(
        [
            *"blender -b -c curve_morph --blend".split(),
            scene_blend,
            *f"--source {SOURCE} --target {TARGET} --out /scratch/out.blend".split(),
        ],
        timeout=600,
    )
    assert (chroot.scratch / "out.blend").is_file(), result.stdout
    before = inspect(chroot, scene_blend, "before")
    after = inspect(chroot, "/scratch/out.blend", "after")

    bake = after["bake"]
    assert bake is not None, f"no object {MORPH!r}: {after['snapshot']['datablocks']['objects']}"
    assert bake["type"] == "CURVE"
    assert len(bake["splines"]) == 1 and bake["splines"][0][2], "one cyclic spline"
    n_points = bake["splines"][0][1]
    # Absolute shape keys, a basis and one per step, every key one position per point.
    assert bake["use_relative"] is False
    assert len(bake["keys"]) >= 3, bake["keys"]
    assert bake["key_lengths"] == [n_points]
    frames = bake["eval_time_frames"]
    assert len(frames) >= 2 and frames[0] < frames[-1], frames

    for name in (SOURCE, TARGET):
        assert after["snapshot"]["objects"][name] == before["snapshot"]["objects"][name], name
    added = set(after["snapshot"]["datablocks"]["objects"]) - set(
        before["snapshot"]["datablocks"]["objects"]
    )
    assert added == {MORPH}
