"""The same DDPM denoiser as seaway's diffusion.rs in PyTorch: training steps per second on one
fixed batch, and the time to generate N tracks with DDIM. Prints one JSON object.

    python bench/dm_torch.py LEN BATCH STEPS N DDIM_STEPS THREADS
"""
import json
import math
import sys
import time

import torch
import torch.nn as nn
import torch.nn.functional as F

T, B, steps, n, k, threads = (int(a) for a in sys.argv[1:7])
torch.set_num_threads(threads)
C, BLOCKS, N, EMB = 64, 4, 500, 64


class Block(nn.Module):
    # Dilations 1, 2, 4, 8 as seaway's default denoiser (DmConfig::dilated).
    def __init__(self, d):
        super().__init__()
        self.c1 = nn.Conv1d(C, C, 3, padding=d, dilation=d)
        self.c2 = nn.Conv1d(C, C, 3, padding=d, dilation=d)
        self.emb = nn.Linear(C, C)

    def forward(self, h, e):
        y = F.relu(self.c1(F.relu(h)) + self.emb(e)[:, :, None])
        return h + self.c2(y)


class Denoiser(nn.Module):
    def __init__(self):
        super().__init__()
        self.inp = nn.Conv1d(3, C, 1)
        self.e1, self.e2 = nn.Linear(EMB, C), nn.Linear(C, C)
        self.blocks = nn.ModuleList(Block(2 ** (i % 4)) for i in range(BLOCKS))
        self.out = nn.Conv1d(C, 3, 1)

    def forward(self, x, t):
        half = EMB // 2
        f = torch.exp(-math.log(10000.0) * torch.arange(half) / half)
        a = t[:, None].float() * f[None]
        e = torch.cat([a.sin(), a.cos()], 1)
        e = F.relu(self.e2(F.relu(self.e1(e))))
        h = self.inp(x.transpose(1, 2))
        for b in self.blocks:
            h = b(h, e)
        return self.out(F.relu(h)).transpose(1, 2)


betas = torch.linspace(1e-4, 0.02, N)
ab = torch.cumprod(1 - betas, 0)
model = Denoiser()
opt = torch.optim.Adam(model.parameters(), lr=2e-4)
x0 = torch.sin(torch.arange(B * T * 3).float() * 0.013).reshape(B, T, 3) * 0.8


def step():
    t = torch.randint(0, N, (B,))
    eps = torch.randn_like(x0)
    a = ab[t][:, None, None]
    xt = a.sqrt() * x0 + (1 - a).sqrt() * eps
    loss = (model(xt, t) - eps).pow(2).mean()
    opt.zero_grad()
    loss.backward()
    opt.step()


step()
t0 = time.perf_counter()
for _ in range(steps):
    step()
train = steps / (time.perf_counter() - t0)

taus = [i * (N - 1) // (k - 1) for i in range(k)]
t0 = time.perf_counter()
with torch.no_grad():
    left = n
    while left > 0:
        b = min(left, 256)
        left -= b
        x = torch.randn(b, T, 3)
        for i in reversed(range(k)):
            t = taus[i]
            e = model(x, torch.full((b,), t))
            a, ap = ab[t], (ab[taus[i - 1]] if i > 0 else torch.tensor(1.0))
            x0p = ((x - (1 - a).sqrt() * e) / a.sqrt()).clamp(-1.5, 1.5)
            x = ap.sqrt() * x0p + (1 - ap).sqrt() * e
sample = time.perf_counter() - t0
print(json.dumps({"torch": torch.__version__, "threads": threads, "train_steps_per_s": train,
                  "sample_s": sample, "len": T, "batch_size": B, "sample_n": n, "ddim_steps": k}))
