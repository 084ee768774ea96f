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


def plain(v):
    """A parameter value as JSON: strings stripped, numbers as lists."""
    if isinstance(v, (list, tuple)):
        return [plain(x) for x in v]
    if isinstance(v, np.ndarray):
        return plain(v.tolist())
    if isinstance(v, (bytes, bytearray)):
        return v.decode("latin-1").strip()
    if isinstance(v, str):
        return v.strip()
    return float(v)


def extras_ezc3d(path):
    """What the file holds beside its points: analog values (after OFFSET,
    SCALE and GEN_SCALE), the first frame, and every parameter."""
    import ezc3d

    c = ezc3d.c3d(path)
    params = {}
    for g, group in c["parameters"].items():
        if g.startswith("__") or g == "header":
            continue
        for k, p in group.items():
            if not k.startswith("__"):
                params[f"{g}:{k}"] = plain(p["value"])
    return {
        "analog": c["data"]["analogs"][0].tolist(),  # channels x samples
        "first_frame": int(c["header"]["points"]["first_frame"]),
        "params": params,
    }


def extras_py_c3d(path):
    import c3d

    with open(path, "rb") as f:
        r = c3d.Reader(f)
        params = {}
        for gname, group in r.group_items():
            for pname, p in group.param_items():
                if p.bytes_per_element == -1:
                    dims = p.dimensions
                    v = p.string_array if len(dims) > 1 else [p.string_value]
                    v = plain(np.asarray(v).ravel().tolist())
                elif p.bytes_per_element == 4:
                    v = plain(p.float_array.ravel()) if p.dimensions else [p.float_value]
                elif p.bytes_per_element == 2:
                    v = plain(p.int16_array.ravel()) if p.dimensions else [float(p.int16_value)]
                else:
                    v = plain(p.int8_array.ravel()) if p.dimensions else [float(p.int8_value)]
                params[f"{gname}:{pname}"] = plain(v)
        frames = [a for _i, _p, a in r.read_frames()]
        analog = np.concatenate(frames, axis=1).tolist() if frames and frames[0].size else []
        return {"analog": analog, "first_frame": int(r.first_frame), "params": params}


def compare_extras(source, written):
    """Where `written` lost or changed what `source` held beside its points,
    by each reader: analog values, first frame, parameters (the point
    layout's DATA_START and SCALE aside). An empty list means nothing."""
    import warnings

    warnings.simplefilter("ignore")  # py-c3d's notes on the source files themselves
    out = []
    # where the two readers disagree on the source, the one that reads the
    # written file as the other read the source is right (py-c3d reads a DEC
    # float of four zero bytes, 0.0, as -1.7e38)
    ez = {k.upper(): v for k, v in extras_ezc3d(source)["params"].items()}
    for name, extras in [("ezc3d", extras_ezc3d), ("py-c3d", extras_py_c3d)]:
        a, b = extras(source), extras(written)
        aa, ba = np.asarray(a["analog"], dtype=float), np.asarray(b["analog"], dtype=float)
        if aa.size and (aa.shape != ba.shape or not np.allclose(aa, ba, rtol=1e-6, atol=1e-6)):
            out.append(f"{name}: analog {aa.shape} became {ba.shape if ba.size else 'none'}")
        if a["first_frame"] != b["first_frame"]:
            out.append(f"{name}: first frame {a['first_frame']} became {b['first_frame']}")
        for k, v in a["params"].items():
            w = b["params"].get(k)
            if k not in ("POINT:DATA_START", "POINT:SCALE") and w != v and w != ez.get(k.upper()):
                out.append(f"{name}: {k} {str(v)[:60]} became {str(b['params'].get(k))[:60]}")
    return out


if __name__ == "__main__":
    which, path = sys.argv[1], sys.argv[2]
    if which == "compare-extras":
        json.dump(compare_extras(path, sys.argv[3]), sys.stdout)
        sys.exit(0)
    out = {
        "ezc3d": with_ezc3d,
        "py-c3d": with_py_c3d,
        "extras-ezc3d": extras_ezc3d,
        "extras-py-c3d": extras_py_c3d,
    }[which](path)
    json.dump(out, sys.stdout)
