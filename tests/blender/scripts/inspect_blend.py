"""Open a .blend and write, as JSON, its snapshot and what was baked in it.

Arguments: the .blend, the JSON report to write.
"""

import json
import os
import sys

sys.path.insert(0, os.path.dirname(__file__))

import bpy
from _scene import describe_bake, snapshot

blend, report = sys.argv[sys.argv.index("--") + 1 :][:2]
bpy.ops.wm.open_mainfile(filepath=blend)
with open(report, "w") as f:
    json.dump({"snapshot": snapshot(), "bake": describe_bake()}, f, indent=1)
