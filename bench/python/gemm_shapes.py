#!/usr/bin/python3
"""GEMM rates of the DQN update's shapes on this machine's BLAS (what bounds BM_DQNUpdate).

Times torch.addmm(bias, x, W^T, out=...) for the layer shapes of a batch of 64 (trunk 12 -> 128 ->
128, a head's 128 -> 64 -> 5 on a third of the rows, and the three heads' first layers stacked
into one 128 -> 192) and of 256, on one thread. Debian's python3-torch calls the same system BLAS
as the m2as command:
    /usr/bin/python3 bench/python/gemm_shapes.py
"""
import time

import torch


def microseconds(f, n=20000):
    for _ in range(200):
        f()
    start = time.perf_counter()
    for _ in range(n):
        f()
    return (time.perf_counter() - start) / n * 1e6


def main():
    torch.set_num_threads(1)
    print(f"torch {torch.__version__}, threads {torch.get_num_threads()}")
    for m, k, n in [(64, 12, 128), (64, 128, 128), (21, 128, 64), (21, 64, 5), (64, 128, 192),
                    (256, 128, 128), (85, 128, 64)]:
        x, w, bias, out = torch.randn(m, k), torch.randn(n, k), torch.randn(n), torch.empty(m, n)
        us = microseconds(lambda: torch.addmm(bias, x, w.t(), out=out))
        print(f"{m:4d} x {k:3d} x {n:3d}: {us:7.2f} us, {2 * m * k * n / us / 1e3:6.1f} GFLOP/s")


if __name__ == "__main__":
    main()
