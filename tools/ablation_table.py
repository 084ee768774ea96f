#!/usr/bin/env python3
"""Held-out loss of each RGN-TPR network at matched training steps, read from
the `train_log.csv` files `gapless train` writes (every run in a table uses
the same data, seed, batches, masks and learning-rate schedule, so a step is
the same budget for each). Prints markdown tables for docs/ablation.md: the
8,000-step pair, the shipped 20,000-step plus network, then the earlier
4,500-step schedule.

    python3 tools/ablation_table.py
"""
import csv
import json
import os

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TABLES = [
    (
        "8,000-step schedule (the paper's network as shipped, and the plus network at the same budget)",
        [
            ("assets/rgn_tpr", "`rgn-tpr`: the paper's network"),
            ("assets/ablation/plus_8000", "+ (1) no l2-normalisation (eq 3.5)"),
        ],
        [250, 500, 1000, 2000, 3000, 4000, 6000, 8000],
    ),
    (
        "(6) the shipped plus network: the same run with 20,000 steps (its own cosine schedule, so matched steps differ in learning rate)",
        [
            ("assets/rgn_tpr_plus", "`rgn-tpr-plus`'s network"),
        ],
        [250, 500, 1000, 2000, 4000, 8000, 12000, 16000, 20000],
    ),
    (
        "4,500-step schedule (earlier runs, kept for changes 2 and 3)",
        [
            ("assets/ablation/paper_4500", "the paper's network"),
            ("assets/ablation/l2", "+ (1) no l2-normalisation (eq 3.5)"),
            ("assets/ablation/interp", "+ (2) interpolated input, predicted correction"),
            ("assets/ablation/l2_interp", "+ (1) + (2)"),
            ("assets/ablation/plus_interp_scale", "+ (1) + (2) + (3) output scaled to 0.1 m"),
        ],
        [250, 500, 1000, 1500, 2000, 3000, 4500],
    ),
]


def held_out(path):
    out = {}
    with open(os.path.join(ROOT, path, "train_log.csv")) as f:
        for row in csv.DictReader(f):
            if row.get("held_out_loss"):
                out[int(row["step"])] = float(row["held_out_loss"])
    return out


def table(title, runs, steps):
    print(f"{title}:\n")
    print("| network | " + " | ".join(f"step {s}" for s in steps) + " |")
    print("|---|" + "---|" * len(steps))
    interp = None
    for path, what in runs:
        if not os.path.exists(os.path.join(ROOT, path, "train_log.csv")):
            continue
        h = held_out(path)
        cells = [f"{h[s]:.5f}" if s in h else "" for s in steps]
        print(f"| {what} (`{path}`) | " + " | ".join(cells) + " |")
        m = json.load(open(os.path.join(ROOT, path, "manifest.json")))
        interp = interp or m.get("interpolation_held_out_loss")
    if interp:
        print("| linear interpolation alone (the interpolated-input networks' input) | "
              + " | ".join(f"{interp:.5f}" for _ in steps) + " |")
    print()


def main():
    for t in TABLES:
        table(*t)


if __name__ == "__main__":
    main()
