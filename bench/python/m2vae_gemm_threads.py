#!/usr/bin/python3
"""How far two threads can speed up the GEMMs of one M2VAE train step at batch 1024.

Runs every GEMM of BM_M2VAETrainStep's Linear layers (the SPEC sizes: trunks 96/64/64 -> 256 ->
128, the seven subset heads 128 * |S| -> 64 -> 4, the twelve decodes 2 -> 128 -> 256 -> D as four
per modality), each as its forward, input-gradient and weight-gradient product, on one and on two
threads, and prints the time of the whole set. Those products are 5.415 GFLOP, the step's own
count (bench/python/m2vae_step.py), so their two-thread speed-up bounds the step's. Debian's
python3-torch calls the same system BLAS as the m2as command:
    /usr/bin/python3 bench/python/m2vae_gemm_threads.py
"""
import time

import torch

BATCH = 1024
SIZES = (96, 64, 64)


def layers():
    out = []
    for d in SIZES:
        out += [(d, 256), (256, 128)]
    for members in (1, 1, 1, 2, 2, 2, 3):
        out += [(128 * members, 64), (64, 4)]
    for d in SIZES:
        out += [(2, 128), (128, 256), (256, d)] * 4
    return out


def products():
    """(m, k, n) of the forward, input-gradient and weight-gradient GEMM of every layer."""
    out = []
    for k, n in layers():
        out += [(BATCH, k, n), (BATCH, n, k), (k, BATCH, n)]
    return out


def seconds(operands, threads, repetitions=5, rounds=10):
    torch.set_num_threads(threads)
    for a, b, c in operands:
        torch.mm(a, b, out=c)
    best = float("inf")
    for _ in range(repetitions):
        start = time.perf_counter()
        for _ in range(rounds):
            for a, b, c in operands:
                torch.mm(a, b, out=c)
        best = min(best, (time.perf_counter() - start) / rounds)
    return best


def main():
    shapes = products()
    operands = [(torch.randn(m, k), torch.randn(k, n), torch.empty(m, n)) for m, k, n in shapes]
    gflop = sum(2 * m * k * n for m, k, n in shapes) / 1e9
    print(f"torch {torch.__version__}: {len(shapes)} GEMMs, {gflop:.3f} GFLOP per step")
    for threads in (1, 2):
        s = seconds(operands, threads)
        print(f"threads {threads}: {s * 1e3:6.1f} ms, {gflop / s:6.1f} GFLOP/s")


if __name__ == "__main__":
    main()
