#!/bin/sh
# The candle network against the same network in PyTorch, same threads, same
# shapes, back to back (docs/benchmarks.md). Needs a release build and torch.
#   tools/torch_compare.sh [THREADS] [REPEATS]
set -e
cd "$(dirname "$0")/.."
threads=${1:-1}
repeats=${2:-5}
export CANDLE_NUM_THREADS=$threads RAYON_NUM_THREADS=$threads
# gapless times its networks twice, the second time with freed memory kept (src/alloc.rs, as every other
# command runs): the ratios are of that second pass, the last lines read
target/release/gapless bench --network-only --repeats "$repeats" | tee /tmp/gapless_candle.txt
# PyTorch with the same allocator settings, through glibc's tunables
GLIBC_TUNABLES=glibc.malloc.mmap_threshold=33554432:glibc.malloc.trim_threshold=1073741824 \
  python3 tools/torch_rgn_tpr_bench.py --threads "$threads" --repeats "$repeats" | tee /tmp/gapless_torch.txt
python3 - <<'PY'
import re
def read(p):
    out = {}
    for line in open(p):
        m = re.match(r"(\S+)\s+\d+ params\s+forward\s+([\d.]+) ms\s+step\s+([\d.]+) ms", line.strip())
        if m:
            out[m.group(1)] = (float(m.group(2)), float(m.group(3)))
    return out
c, t = read("/tmp/gapless_candle.txt"), read("/tmp/gapless_torch.txt")
for k in c:
    print(f"{k:<12} candle/PyTorch: forward {c[k][0] / t[k][0]:.2f}x, training step {c[k][1] / t[k][1]:.2f}x")
PY
