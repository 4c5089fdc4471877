"""Enable the installed extension in a fresh Blender and report what it registered, and where
JAX then imports from, as JSON.

Arguments: the add-on module, the JSON report to write.
"""

import json
import sys
import time

import bpy

module, report = sys.argv[sys.argv.index("--") + 1 :][:2]
start = time.perf_counter()
bpy.ops.preferences.addon_enable(module=module)
seconds = time.perf_counter() - start
panels = [
    cls.__name__
    for cls in bpy.types.Panel.__subclasses__()
    if getattr(cls, "bl_category", "") == "Morph" and cls.__module__.startswith(module)
]
try:
    bpy.ops.curve_morph.geodesic_morph.get_rna_type()
    operator = True
except (AttributeError, KeyError):
    operator = False
jax_loaded_on_enable = "jax" in sys.modules
# Then where JAX and numpy come from once the solver needs them.
import jax  # noqa: E402
import numpy  # noqa: E402

with open(report, "w") as f:
    json.dump(
        {
            "enabled": module in bpy.context.preferences.addons,
            "enable_seconds": seconds,
            "operator": operator,
            "morph_panels": panels,
            "jax_loaded_on_enable": jax_loaded_on_enable,
            "blender": bpy.app.version_string,
            "python": sys.version.split()[0],
            "numpy": numpy.__version__,
            "jax_file": jax.__file__,
        },
        f,
        indent=1,
    )
