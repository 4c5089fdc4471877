"""The click path in a real window: Blender 4.3 under Xvfb with Mesa's software OpenGL."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
from PIL import Image

REPO = Path(__file__).resolve().parents[2]
PANEL_PNG = REPO / "docs" / "images" / "panel.png"
SCREEN = "1280x800x24"


def read_xwd(path: Path) -> np.ndarray:
    """Read a 24/32-bit TrueColor ZPixmap .xwd (what `xwd -root` writes on Xvfb) as (h, w, 3)
    uint8 RGB: neither Pillow nor OpenImageIO reads XWD."""
    data = path.read_bytes()
    header = np.frombuffer(data, dtype=">u4", count=25)
    size, _, pixmap_format, _, width, height = (int(v) for v in header[:6])
    byte_order, bits_per_pixel, bytes_per_line = int(header[7]), int(header[11]), int(header[12])
    red_mask, n_colors = int(header[14]), int(header[19])
    assert pixmap_format == 2 and bits_per_pixel == 32, "only 32-bit ZPixmap dumps"
    offset = size + 12 * n_colors
    rows = np.frombuffer(data, dtype=np.uint8, count=height * bytes_per_line, offset=offset)
    pixels = rows.reshape(height, bytes_per_line)[:, : width * 4].reshape(height, width, 4)
    # In memory a pixel is its 32-bit value in the dump's byte order; with the usual masks
    # (red 0xff0000) that is B, G, R, X for LSB-first.
    assert red_mask == 0xFF0000, f"unexpected red mask {red_mask:#x}"
    order = [2, 1, 0] if byte_order == 0 else [1, 2, 3]
    return np.ascontiguousarray(pixels[..., order])


def test_click_path(chroot, installed: str) -> None:
    """Invoke the operator as a user would, watch its modal run, cancel it with Esc (the scene
    unchanged), run it to the end (the bake checked), and keep a screenshot of the sidebar."""
    shots = chroot.scratch / "shots"
    shots.mkdir()
    result = chroot.run(
        [
            *("xvfb-run", "-a", "-s", f"-screen 0 {SCREEN}"),
            *("blender", "--enable-event-simulate", "--python-exit-code", "1"),
            *("--python", "/repo/tests/blender/scripts/ui_click.py", "--"),
            *("--module", installed, "--report", "/scratch/ui.json", "--shots", "/scratch/shots"),
        ],
        timeout=600,
        check=False,
    )
    report_path = chroot.scratch / "ui.json"
    assert report_path.is_file(), f"no report; exit {result.returncode}\n{result.stdout}"
    report = json.loads(report_path.read_text())
    print(json.dumps(report, indent=1, ensure_ascii=False))
    assert report["ok"], report.get("error")
    assert result.returncode == 0

    # Keep the sidebar (and the strip of viewport next to it) for the docs.
    screen = read_xwd(shots / "panel.xwd")
    Image.fromarray(screen).save(chroot.scratch / "window.png")
    win, side = report["window"], report["sidebar"]
    # The window sits at the screen's top left; Blender's y runs up from the window's bottom.
    top = win["height"] - (side["y"] + side["h"])
    left = max(side["x"] - 40, 0)
    panel = screen[top : top + side["h"], left : side["x"] + side["w"]]
    assert panel.size and panel.std() > 5, "the screenshot is blank"
    # The docs' screenshot is refreshed only on request, so a test run leaves the tree clean.
    target = PANEL_PNG if os.environ.get("CURVE_MORPH_UPDATE_DOCS") else shots / "panel.png"
    target.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(panel).save(target)
