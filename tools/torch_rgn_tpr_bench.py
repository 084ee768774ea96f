#!/usr/bin/env python3
"""The RGN-TPR network of src/model/rgn_tpr.rs, layer for layer, in PyTorch,
timed the way `gapless bench` times the candle one (src/model/bench.rs):
the forward pass over the 62 windows of a 2000-frame take in batches of 32,
and one training step (batch 16: forward, loss, backward, AdamW), fresh
weights. Configuration and body-part layout come from the shipped model's
metadata, so both sides build the same network.

    python3 tools/torch_rgn_tpr_bench.py [--threads N] [--repeats R]

Only for the speed comparison in docs/benchmarks.md; Gapless itself does not
use PyTorch.
"""
import argparse
import json
import math
import os
import time

import torch
import torch.nn as nn
import torch.nn.functional as F

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TAKE_WINDOWS, FILL_BATCH, TRAIN_BATCH = 62, 32, 16


class PartLinear(nn.Module):
    """K weight matrices applied batch-wise: (K, N, din) -> (K, N, dout)."""

    def __init__(self, k, din, dout):
        super().__init__()
        b = 1.0 / math.sqrt(din)
        self.w = nn.Parameter(torch.empty(k, din, dout).uniform_(-b, b))
        self.b = nn.Parameter(torch.zeros(k, 1, dout))

    def forward(self, x):
        return torch.matmul(x, self.w) + self.b


class LocalGraphEncoder(nn.Module):
    def __init__(self, cfg, layout, l2):
        super().__init__()
        k, p, c = cfg["parts"], cfg["part_size"], cfg["joint_dim"]
        self.k, self.p, self.c, self.l2 = k, p, c, l2
        self.embed = PartLinear(k, 4, c)
        self.w1, self.w2, self.w3 = PartLinear(k, c, c), PartLinear(k, c, c), PartLinear(k, c, c)
        adj = torch.zeros(k, 1, p, p)
        pres = torch.zeros(k, 1, p, 1)
        for ki, edges in enumerate(layout["edges"]):
            for a, b in edges:
                adj[ki, 0, a, b] = adj[ki, 0, b, a] = 1.0
            for pi, j in enumerate(layout["parts"][ki]):
                if j is not None:
                    pres[ki, 0, pi, 0] = 1.0
        self.register_buffer("adj", adj)
        self.register_buffer("pres", pres)

    def forward(self, x):  # (K, N, P, 4) -> (N, K, P*c)
        k, n, p, _ = x.shape
        c = self.c
        vf = self.embed(x.reshape(k, n * p, 4))  # eq 3.2
        a = self.w1(vf).reshape(k * n, p, c)
        b = self.w2(vf).reshape(k * n, p, c)
        e = F.relu(torch.bmm(a, b.transpose(1, 2)) / math.sqrt(c)).reshape(k, n, p, p) * self.adj  # eq 3.3
        m = self.w3(vf).reshape(k * n, p, c)
        v2 = F.relu(torch.bmm(e.reshape(k * n, p, p), m) + vf.reshape(k * n, p, c)).reshape(k, n, p, c)  # eq 3.4
        if self.l2:  # eq 3.5
            v2 = v2 / torch.sqrt((v2 * v2).sum(-1, keepdim=True) + 1e-6)
        return (v2 * self.pres).reshape(k, n, p * c).transpose(0, 1).contiguous()


class GlobalGraphEncoder(nn.Module):
    def __init__(self, cfg, part_in):
        super().__init__()
        k, h = cfg["parts"], cfg["part_dim"]
        self.h = h
        self.project = PartLinear(k, part_in, h)
        self.w4, self.w5, self.w6 = nn.Linear(h, h), nn.Linear(h, h), nn.Linear(h, h)
        self.f_s = nn.Linear(k * h, cfg["d_model"])
        self.register_buffer("off", 1.0 - torch.eye(k).unsqueeze(0))

    def forward(self, u):  # (N, K, P*c) -> (N, d)
        n, k, _ = u.shape
        g = self.project(u.transpose(0, 1)).transpose(0, 1)  # eq 3.6
        e = F.relu(torch.bmm(self.w4(g), self.w5(g).transpose(1, 2)) / math.sqrt(self.h)) * self.off  # eq 3.7
        g2 = F.relu(torch.bmm(e, self.w6(g)) + g)  # eq 3.8
        return self.f_s(g2.reshape(n, k * self.h))  # eq 3.9


class TransformerLayer(nn.Module):
    def __init__(self, d, heads):
        super().__init__()
        self.h = heads
        self.ln1, self.ln2 = nn.LayerNorm(d), nn.LayerNorm(d)
        self.qkv, self.out = nn.Linear(d, 3 * d), nn.Linear(d, d)
        self.fc1, self.fc2 = nn.Linear(d, 4 * d), nn.Linear(4 * d, d)

    def forward(self, x):
        b, t, d = x.shape
        h, dh = self.h, d // self.h
        qkv = self.qkv(self.ln1(x)).reshape(b, t, 3, h, dh)
        q, k, v = (qkv[:, :, i].transpose(1, 2) for i in range(3))
        att = torch.softmax(q @ k.transpose(-1, -2) / math.sqrt(dh), dim=-1)
        x = x + self.out((att @ v).transpose(1, 2).reshape(b, t, d))  # eq 3.12
        return x + self.fc2(F.gelu(self.fc1(self.ln2(x))))  # eq 3.13


class RgnTpr(nn.Module):
    def __init__(self, cfg, layout, plus):
        super().__init__()
        self.cfg, self.plus = cfg, plus
        j, d = cfg["joints"], cfg["d_model"]
        idx = [j if s is None else s for part in layout["parts"] for s in part]
        self.register_buffer("gather", torch.tensor(idx))
        self.local = LocalGraphEncoder(cfg, layout, l2=not plus)
        self.glob = GlobalGraphEncoder(cfg, cfg["part_size"] * cfg["joint_dim"])
        self.encoder = nn.ModuleList(TransformerLayer(d, cfg["heads"]) for _ in range(cfg["encoder_layers"]))
        self.decoder = nn.ModuleList(TransformerLayer(d, cfg["heads"]) for _ in range(cfg["decoder_layers"]))
        self.enc_ln, self.dec_ln = nn.LayerNorm(d), nn.LayerNorm(d)
        self.head = nn.Linear(d, j * 3)
        t = cfg["window"]
        pos = torch.arange(t, dtype=torch.float64).unsqueeze(1)
        i = torch.arange(d // 2, dtype=torch.float64)
        f = pos / torch.pow(10000.0, 2.0 * i / d)
        pe = torch.zeros(t, d, dtype=torch.float64)
        pe[:, 0::2], pe[:, 1::2] = torch.sin(f), torch.cos(f)
        self.register_buffer("pe", pe.float())

    def forward(self, x, m):  # X_rec from (B, T, J, 3) and (B, T, J)
        b, t, j, _ = x.shape
        k, p = self.cfg["parts"], self.cfg["part_size"]
        n = b * t
        inp = torch.cat([x, m.unsqueeze(3)], 3).reshape(n, j, 4)
        inp = torch.cat([inp, torch.zeros(n, 1, 4)], 1)
        parts = inp.index_select(1, self.gather).reshape(n, k, p, 4).transpose(0, 1).contiguous()
        h = self.glob(self.local(parts)).reshape(b, t, -1) + self.pe[:t]  # eq 3.10
        for layer in self.encoder:
            h = layer(h)
        h = self.enc_ln(h)
        for layer in self.decoder:
            h = layer(h)
        out = self.head(self.dec_ln(h)).reshape(b, t, j, 3)
        # rgn-tpr-plus's network differs only by (1), no l2-normalisation; its
        # change (4), bone projection, runs after the network (not timed here)
        return out


def loss(rec, truth, m, bones, lam=1.0):  # eqs 3.19-3.21
    mm = m.unsqueeze(3)
    missing = 1.0 - mm
    count = torch.clamp(missing.sum() * 3.0, min=1.0)
    rec_loss = ((rec - truth) ** 2 * missing).sum() / count
    xstar = mm * truth + missing * rec
    ia, ib = bones

    def length(x):
        return torch.sqrt(((x[:, :, ia] - x[:, :, ib]) ** 2).sum(-1) + 1e-9)

    return rec_loss + lam * ((length(xstar) - length(truth)) ** 2).mean()


def random_batch(g, b, t, j):
    truth = torch.rand(b, t, j, 3, generator=g) * 2 - 1
    m = (torch.rand(b, t, j, generator=g) < 0.8).float()
    return truth * m.unsqueeze(3), m, truth


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--threads", type=int, default=int(os.environ.get("CANDLE_NUM_THREADS", os.cpu_count())))
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--meta", default=os.path.join(ROOT, "assets/rgn_tpr/rgn_tpr.json"))
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    meta = json.load(open(a.meta))
    cfg, layout = meta["config"], meta["layout"]
    t, j = cfg["window"], cfg["joints"]
    print(
        f"network benchmark (PyTorch {torch.__version__}, {a.threads} threads, fresh weights, T={t}): "
        f"forward = {TAKE_WINDOWS} windows in batches of {FILL_BATCH}, "
        f"step = batch {TRAIN_BATCH} forward + loss + backward + AdamW"
    )
    bones = (torch.arange(1, j), torch.arange(0, j - 1))
    for name, plus in [("rgn-tpr", False), ("rgn-tpr-plus", True)]:
        torch.manual_seed(7)
        g = torch.Generator().manual_seed(7)
        model = RgnTpr(cfg, layout, plus)
        params = sum(p.numel() for p in model.parameters())
        chunks, left = [], TAKE_WINDOWS
        while left > 0:
            b = min(left, FILL_BATCH)
            x, m, _ = random_batch(g, b, t, j)
            chunks.append((x, m))
            left -= b
        best = math.inf
        with torch.no_grad():
            for _ in range(max(a.repeats, 1)):
                t0 = time.perf_counter()
                for x, m in chunks:
                    model(x, m).numpy()
                best = min(best, time.perf_counter() - t0)
        opt = torch.optim.AdamW(model.parameters(), lr=1e-4)
        x, m, truth = random_batch(g, TRAIN_BATCH, t, j)

        def step():
            opt.zero_grad()
            lo = loss(model(x, m), truth, m, bones)
            lo.backward()
            opt.step()
            lo.item()

        step()
        steps = max(a.repeats, 1) * 2
        t0 = time.perf_counter()
        for _ in range(steps):
            step()
        st = (time.perf_counter() - t0) / steps
        print(f"{name:<12} {params:>8} params  forward {best * 1e3:>8.1f} ms  step {st * 1e3:>8.1f} ms")


if __name__ == "__main__":
    main()
