#!/usr/bin/env python3
"""Held-out loss of each RGN-TPR ablation network at matched training steps,
read from the `train_log.csv` files `gapless train` writes (every run uses
the same data, seed, batches, masks and learning-rate schedule, so a step is
the same budget for each). Prints a markdown table for docs/ablation.md.

    python3 tools/ablation_table.py
"""
import csv
import json
import os

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
RUNS = [
    ("assets/rgn_tpr", "`rgn-tpr`: the paper's network"),
    ("assets/ablation/l2", "+ (1) no l2-normalisation (eq 3.5)"),
    ("assets/ablation/interp", "+ (2) interpolated input, predicted correction"),
    ("assets/ablation/l2_interp", "+ (1) + (2)"),
    ("assets/rgn_tpr_plus", "`rgn-tpr-plus`: + (1) + (2) + (3) output scaled to 0.1 m"),
]
STEPS = [250, 500, 1000, 1500, 2000, 3000, 4500]


def held_out(path):
    out = {}
    with open(os.path.join(ROOT, path, "train_log.csv")) as f:
        for row in csv.DictReader(f):
            if row.get("held_out_loss"):
                out[int(row["step"])] = float(row["held_out_loss"])
    return out


def main():
    print("| network | " + " | ".join(f"step {s}" for s in STEPS) + " |")
    print("|---|" + "---|" * len(STEPS))
    interp = None
    for path, what in RUNS:
        h = held_out(path)
        cells = [f"{h[s]:.5f}" if s in h else "" for s in STEPS]
        print(f"| {what} (`{path}`) | " + " | ".join(cells) + " |")
        m = json.load(open(os.path.join(ROOT, path, "manifest.json")))
        interp = interp or m.get("interpolation_held_out_loss")
    if interp:
        print(f"| linear interpolation alone (the interpolated-input networks' input) | "
              + " | ".join(f"{interp:.5f}" for _ in STEPS) + " |")


if __name__ == "__main__":
    main()
