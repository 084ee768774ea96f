"""Read a C3D file with ezc3d and with py-c3d (readers nobody here wrote) and
print what each says as JSON: labels, rate, units, frames, the invalid mask
and the point values, so the Rust tests can compare Gapless against both."""
import json
import sys

import numpy as np


def with_ezc3d(path):
    import ezc3d

    c = ezc3d.c3d(path)
    pts = c["data"]["points"]  # 4 x N x T, invalid samples are NaN
    params = c["parameters"]["POINT"]
    labels = [s.strip() for s in params["LABELS"]["value"]]
    residuals = c["data"]["meta_points"]["residuals"][0]  # N x T
    invalid = residuals < 0
    return {
        "labels": labels,
        "rate": float(params["RATE"]["value"][0]),
        "units": params["UNITS"]["value"][0].strip(),
        "frames": int(pts.shape[2]),
        "invalid": invalid.T.astype(int).tolist(),  # T x N
        "xyz": np.nan_to_num(pts[:3].transpose(2, 1, 0)).tolist(),  # T x N x 3
    }


def with_py_c3d(path):
    import c3d

    with open(path, "rb") as f:
        r = c3d.Reader(f)
        labels = [s.strip() for s in r.point_labels]
        rate = float(r.point_rate)
        units = r.get("POINT:UNITS").string_value.strip()
        inv, xyz, res = [], [], []
        for _i, points, _analog in r.read_frames():
            inv.append((points[:, 3] < 0).astype(int).tolist())
            xyz.append(points[:, :3].tolist())
            res.append(points[:, 3].tolist())  # the residual in the file's unit, -1 where invalid
    out = {"labels": labels, "rate": rate, "units": units, "frames": len(inv), "invalid": inv, "xyz": xyz}
    out["residual"] = res
    return out


if __name__ == "__main__":
    which, path = sys.argv[1], sys.argv[2]
    out = with_ezc3d(path) if which == "ezc3d" else with_py_c3d(path)
    json.dump(out, sys.stdout)
