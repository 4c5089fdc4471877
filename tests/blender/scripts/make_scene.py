"""Write a .blend with the source "A" and the target "B" (argument: the output path)."""

import os
import sys

sys.path.insert(0, os.path.dirname(__file__))

import bpy
from _scene import make_pair

out = sys.argv[sys.argv.index("--") + 1]
make_pair()
bpy.ops.wm.save_as_mainfile(filepath=out)
