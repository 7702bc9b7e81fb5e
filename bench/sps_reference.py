"""PyTorch reference of the SPS trainer (SPEC section 5), for speed comparisons.

The same layers as sps/net.cc (docs/spec-summary.md, section 5): stem conv + 2
residual blocks (32 channels, batch norm, leaky ReLU 0.01), target /
next-position / belief map heads, next-action head. The loss is the paper's:
cross-entropy on target, next position and action, batch-mean KL for the
belief head (samples with a known belief), L1 0.005 + L2 0.001 summed over
every weight through autograd, Adam. One intra-op thread. Needs Debian's
python3-torch and numpy.

  python3 sps_reference.py serve BATCH [--warmup N] [--nobel]
      step server for build/bench/sps_step_bench: reads "<steps>" lines on
      stdin, answers "<cpu seconds> <wall seconds> <page faults per step>"
      after that many steps on
      the batch file; "0" ends it.
  python3 sps_reference.py train DIR [--nobel] [--lr 0.001] [--seed 1]
      a whole training run over the epochs build/bench/sps_epoch_dump wrote
      to DIR (the same samples, distractors, symmetries and order as
      `tomsweep train`): batches of 32, validation after every epoch,
      a checkpoint (model + optimiser) after every epoch and the best model
      at the end. Prints one line per epoch and a summary.
"""
import os
import resource
import sys
import time

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

SLOPE = 0.01


class Block(nn.Module):
    def __init__(self, c):
        super().__init__()
        self.c1 = nn.Conv2d(c, c, 3, padding=1)
        self.b1 = nn.BatchNorm2d(c)
        self.c2 = nn.Conv2d(c, c, 3, padding=1)
        self.b2 = nn.BatchNorm2d(c)

    def forward(self, x):
        h = F.leaky_relu(self.b1(self.c1(x)), SLOPE)
        return F.leaky_relu(self.b2(self.c2(h)) + x, SLOPE)


class MapHead(nn.Module):
    def __init__(self, cells):
        super().__init__()
        self.a = nn.Conv2d(32, 32, 3, padding=1)
        self.b = nn.Conv2d(32, 16, 3, padding=1)
        self.fc = nn.Linear(16 * cells, cells)
        self.c = nn.Conv2d(16, 4, 3, padding=1)
        self.d = nn.Conv2d(4, 1, 1)

    def forward(self, x):
        h = F.leaky_relu(self.b(F.leaky_relu(self.a(x), SLOPE)), SLOPE)
        return self.fc(h.flatten(1)) + self.d(F.leaky_relu(self.c(h), SLOPE)).flatten(1)


class SPS(nn.Module):
    def __init__(self, planes, cells, beliefs):
        super().__init__()
        self.stem = nn.Sequential(nn.Conv2d(planes, 32, 3, padding=1), nn.BatchNorm2d(32),
                                  nn.LeakyReLU(SLOPE))
        self.blocks = nn.Sequential(Block(32), Block(32))
        self.target = MapHead(cells)
        self.position = MapHead(cells)
        self.belief = MapHead(cells) if beliefs else None
        self.ac = nn.Conv2d(32, 32, 3, padding=1)
        self.af1 = nn.Linear(32, 32)
        self.af2 = nn.Linear(32, 9)

    def forward(self, x):
        h = self.blocks(self.stem(x))
        a = F.leaky_relu(self.ac(h), SLOPE).mean((2, 3))
        a = self.af2(F.leaky_relu(self.af1(a), SLOPE))
        b = self.belief(h) if self.belief is not None else None
        return self.target(h), self.position(h), b, a


def read_batch(path):
    """The raw file sps_step_bench / sps_epoch_dump write (see there)."""
    with open(path, "rb") as f:
        raw = f.read()
    b, c, h, w = np.frombuffer(raw, np.int64, 4, 0)
    off = 32
    out = {}
    for name, dtype, count in (("x", np.float32, b * c * h * w), ("target", np.int64, b),
                               ("action", np.int64, b), ("position", np.int64, b),
                               ("belief", np.float32, b * h * w), ("mask", np.float32, b)):
        out[name] = torch.from_numpy(np.frombuffer(raw, dtype, count, off).copy())
        off += count * np.dtype(dtype).itemsize
    out["x"] = out["x"].view(int(b), int(c), int(h), int(w))
    out["belief"] = out["belief"].view(int(b), int(h * w))
    return out


class Trainer:
    def __init__(self, planes, cells, beliefs, lr):
        self.net = SPS(planes, cells, beliefs)
        self.opt = torch.optim.Adam(self.net.parameters(), lr)
        self.weights = [p for n, p in self.net.named_parameters() if n.endswith("weight")]

    def step(self, x, target, action, position, belief, mask):
        self.opt.zero_grad()
        t, p, b, a = self.net(x)
        loss = F.cross_entropy(t, target) + F.cross_entropy(p, position) + \
            F.cross_entropy(a, action)
        if b is not None:
            kl = (torch.xlogy(belief, belief) - belief * F.log_softmax(b, 1)).sum(1)
            loss = loss + (kl * mask).sum() / mask.sum().clamp_min(1.0)
        loss = loss + 0.005 * sum(w.abs().sum() for w in self.weights) + \
            0.001 * sum((w * w).sum() for w in self.weights)
        loss.backward()
        self.opt.step()
        return loss


def serve(args):
    beliefs = "--nobel" not in args
    warmup = int(args[args.index("--warmup") + 1]) if "--warmup" in args else 30
    torch.set_num_threads(1)
    torch.manual_seed(0)
    d = read_batch(args[0])
    tr = Trainer(d["x"].shape[1], d["x"].shape[2] * d["x"].shape[3], beliefs, 1e-3)
    batch = (d["x"], d["target"], d["action"], d["position"], d["belief"], d["mask"])
    for _ in range(warmup):
        tr.step(*batch)
    print("ready", flush=True)
    for line in sys.stdin:
        n = int(line)
        if n <= 0:
            break
        f0 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
        c0, w0 = time.process_time(), time.perf_counter()
        for _ in range(n):
            tr.step(*batch)
        c1, w1 = time.process_time(), time.perf_counter()
        faults = resource.getrusage(resource.RUSAGE_SELF).ru_minflt - f0
        print(f"{c1 - c0:.6f} {w1 - w0:.6f} {faults / n:.1f}", flush=True)


def train(args):
    beliefs = "--nobel" not in args
    lr = float(args[args.index("--lr") + 1]) if "--lr" in args else 1e-3
    seed = int(args[args.index("--seed") + 1]) if "--seed" in args else 1
    root = args[0]
    torch.set_num_threads(1)
    torch.manual_seed(seed)
    val = read_batch(os.path.join(root, "val.bin"))
    epochs = sorted(f for f in os.listdir(root) if f.startswith("epoch"))
    planes, cells = val["x"].shape[1], val["x"].shape[2] * val["x"].shape[3]
    tr = Trainer(planes, cells, beliefs, lr)
    best_acc, best_state, bs = -1.0, None, 32
    c_start = time.process_time()
    samples = 0
    for e, name in enumerate(epochs, 1):
        d = read_batch(os.path.join(root, name))
        n = d["x"].shape[0]
        tr.net.train()
        total = 0.0
        for i in range(0, n, bs):
            s = slice(i, min(n, i + bs))
            total += tr.step(d["x"][s], d["target"][s], d["action"][s], d["position"][s],
                             d["belief"][s], d["mask"][s]).item()
        samples += n
        tr.net.eval()
        hits = 0
        with torch.no_grad():
            for i in range(0, val["x"].shape[0], 256):
                t = tr.net(val["x"][i:i + 256])[0]
                hits += (t.argmax(1) == val["target"][i:i + 256]).sum().item()
        acc = hits / val["x"].shape[0]
        if acc > best_acc:
            best_acc = acc
            best_state = {k: v.clone() for k, v in tr.net.state_dict().items()}
        torch.save({"model": tr.net.state_dict(), "optimizer": tr.opt.state_dict(), "epoch": e},
                   os.path.join(root, "checkpoint.pt.tmp"))
        os.replace(os.path.join(root, "checkpoint.pt.tmp"), os.path.join(root, "checkpoint.pt"))
        print(f"epoch {e} loss {total / ((n + bs - 1) // bs):.3f} val target {acc:.3f} "
              f"{samples / (time.process_time() - c_start):.1f} samples/CPU-s so far", flush=True)
    torch.save(best_state, os.path.join(root, "model.pt"))
    print(f"train: {len(epochs)} epochs, {samples} samples, best validation {best_acc:.3f}")


if __name__ == "__main__":
    if len(sys.argv) < 3 or sys.argv[1] not in ("serve", "train"):
        sys.exit(__doc__)
    (serve if sys.argv[1] == "serve" else train)(sys.argv[2:])
