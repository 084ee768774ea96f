#!/usr/bin/env python3
"""Write the bundled treadmill walk's 26 measured HBM2 markers, and nothing
else, to OUT_DIR/treadmill_hbm2.c3d, with ezc3d (a writer nobody here wrote).

The bundled file also holds Vicon Plug-in Gait's virtual markers and its
segment-frame points (LFEO, LFEA, ...), computed from those 26 markers; left
in, `gapless eval` would hide and score them too, and every fill would see
points that are functions of the ones it fills. Usage:

    python3 tools/treadmill_markers.py target/treadmill
    gapless eval target/treadmill --methods linear,spline,pca-seeded,kinematic,rgn-tpr-plus,auto --seed 1
"""
import os
import sys

import ezc3d

HBM2 = 26  # the file's first 26 points are the measured markers

out = sys.argv[1] if len(sys.argv) > 1 else "target/treadmill"
here = os.path.dirname(os.path.abspath(__file__))
c = ezc3d.c3d(os.path.join(here, "..", "assets", "samples", "treadmill_events.c3d"))
point = c["parameters"]["POINT"]
assert point["LABELS"]["value"][HBM2 - 1] == "JN" and point["LABELS"]["value"][HBM2] == "PELO"
point["LABELS"]["value"] = point["LABELS"]["value"][:HBM2]
point["DESCRIPTIONS"]["value"] = point["DESCRIPTIONS"]["value"][:HBM2]
for group in ["ANGLES", "FORCES", "MOMENTS", "POWERS", "MODELED_MARKERS", "TYPE_GROUPS"]:
    point.pop(group, None)
point["USED"]["value"] = [HBM2]
c["data"]["points"] = c["data"]["points"][:, :HBM2, :]
for key in list(c["data"]["meta_points"].keys()):
    c["data"]["meta_points"][key] = c["data"]["meta_points"][key][:, :HBM2, :]
os.makedirs(out, exist_ok=True)
c.write(os.path.join(out, "treadmill_hbm2.c3d"))
print(os.path.join(out, "treadmill_hbm2.c3d"))
