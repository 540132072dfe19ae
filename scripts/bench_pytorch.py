#!/usr/bin/env python3
"""PyTorch reference for `simbench bench --what train`: the same CNN-LSTM, one training
mini-batch (forward, backward, Adam) of 100 windows x 300 steps, on the CPU.

The network is policies::cnn_lstm's: the slave's theta, theta-dot, tau (3 unit channels
x 3 joints) -> Conv1d across the joints -> BatchNorm -> ReLU -> append the frequency
-> LSTM -> Linear(9). Run it on the same machine, beside the Rust bench, with the same
thread count:

    pip install torch numpy
    python3 scripts/bench_pytorch.py --threads 2 --reps 10

Not part of CI (PyTorch is large); the numbers go in README's benchmark table.
"""
import argparse
import statistics
import time

import torch
from torch import nn


class CnnLstm(nn.Module):
    def __init__(self, channels=16, kernel=3, hidden=50, layers=1):
        super().__init__()
        self.conv = nn.Conv1d(3, channels, kernel)
        self.bn = nn.BatchNorm1d(channels)
        conv_len = 3 - kernel + 1
        self.lstm = nn.LSTM(channels * conv_len + 1, hidden, layers, batch_first=True)
        self.head = nn.Linear(hidden, 9)

    def forward(self, x):
        b, t, _ = x.shape
        slave = x[..., :9].reshape(b * t, 3, 3)
        freq = x[..., 9:].reshape(b * t, 1)
        y = torch.relu(self.bn(self.conv(slave))).flatten(1)
        y = torch.cat([y, freq], 1).reshape(b, t, -1)
        h, _ = self.lstm(y)
        return self.head(h)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--reps", type=int, default=10)
    ap.add_argument("--batch", type=int, default=100)
    ap.add_argument("--window", type=int, default=300)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    print(f"torch {torch.__version__}, {torch.get_num_threads()} threads, "
          f"mini-batch {args.batch} x {args.window}")
    print(f"{'network':<22}{'fwd ms':>9}{'bwd ms':>9}{'adam ms':>9}{'total ms':>10}{'best ms':>9}{'samples/s':>12}")
    for hidden, layers in [(50, 1), (64, 2)]:
        net = CnnLstm(hidden=hidden, layers=layers)
        opt = torch.optim.Adam(net.parameters(), lr=1e-3)
        x = torch.rand(args.batch, args.window, 10)
        y = torch.rand(args.batch, args.window, 9)
        f, b, u, t = [], [], [], []
        for rep in range(args.reps + 1):
            t0 = time.perf_counter()
            loss = nn.functional.mse_loss(net(x), y)
            loss.item()
            t1 = time.perf_counter()
            opt.zero_grad()
            loss.backward()
            t2 = time.perf_counter()
            opt.step()
            t3 = time.perf_counter()
            if rep > 0:
                f.append(t1 - t0)
                b.append(t2 - t1)
                u.append(t3 - t2)
                t.append(t3 - t0)
        med = lambda v: statistics.median(v) * 1e3
        total = med(t)
        name = f"CNN(16)+LSTM({hidden}x{layers})"
        print(f"{name:<22}{med(f):>9.1f}{med(b):>9.1f}{med(u):>9.2f}{total:>10.1f}{min(t) * 1e3:>9.1f}"
              f"{args.batch * args.window / total * 1e3:>12.0f}")


if __name__ == "__main__":
    main()
