#!/usr/bin/python3
"""M2VAE train step of docs/design.md#benchmarks in PyTorch: the same program as BM_M2VAETrainStep in bench/bench_m2vae.cpp.

M = 3 modalities (camera 96, lidar 64, proximity 64, inputs uniform in [0, 1) as at::rand), one
trunk per modality D_m -> 256 -> 128 (ReLU after every layer, run once per modality and shared by
all subsets), one head per non-empty subset S (7) on the concatenated trunk outputs of its
members 128|S| -> 64 -> 2 D_z (ReLU between, linear output split into mu, logvar), D_z = 2,
z = mu + exp(logvar / 2) eps with eps from an explicit generator, one decoder per modality
D_z -> 128 -> 256 -> D_m called once on the stacked z of the 4 subsets holding the modality
(12 decodes in 3 calls), Gaussian likelihood sum (sigmoid(logits) - x)^2, beta_S = beta_norm
sum_{m in S} D_m / D_z, derived weights w_S = 1 / (|S| C(M, |S|)), the 9 mutual terms
alpha KL(q(z|B) || q(z|A)) with A subset of B, |A| = |B| - 1, alpha = beta_norm = 0.01, no
re-encoding loss; Adam lr 1e-3. As M2VAEImpl::loss in torch_modules/src/m2vae.cpp, op for op.

Run with Debian's python3-torch (not a pyenv python without torch):
    /usr/bin/python3 bench/python/m2vae_step.py --threads 1 --batch 128 1024
It prints steps/s, samples/s (= batch x steps/s, the C++ benchmark's items/s), ms/step and the
GEMM FLOP rate. BM_M2VAETrainStep does not set the thread count (it runs at LibTorch's default
and reports it as its `threads` counter): compare at the same count, e.g. OMP_NUM_THREADS=1.

FLOPs of one step (multiply-adds of the Linear layers' GEMMs; biases, activations, the KL and
loss arithmetic and Adam are elementwise and left out). Forward multiply-adds per sample:
    trunks   once per modality on the B rows:  (D_m*256 + 256*128)
             camera 57 344, lidar 49 152, proximity 49 152                  = 155 648
    heads    once per subset on the B rows:    (128|S|*64 + 64*2*D_z)
             3 singletons 8 448, 3 pairs 16 640, the triple 24 832          = 100 096
    decoders once per modality on 4B rows (the stacked z of the 4 subsets holding m, 12 decodes):
             4 * (D_z*128 + 128*256 + 256*D_m) = 4 * (57 600 + 49 408 + 49 408) = 625 664
    total                                                                   = 881 408
FLOP/step = 2 (FLOP per multiply-add) * 3 (forward, input grads, weight grads) * 881 408 * B
          = 5 288 448 * B: 0.677 GFLOP at B = 128, 5.415 GFLOP at B = 1024.
This is the conventional 3x. Autograd skips the input gradient of the trunks' first layers (the
inputs x need no gradient), so the GEMM work really executed is 2 * (3 * 881 408 - 224 * 256) * B
= 5 173 760 * B, 2.2 % less. The 12 decodes are from the 7 subsets' own z samples (z_S decodes
every m in S: 3 * 1 + 3 * 2 + 1 * 3 = 12); the re-encoding loss (off at the default) would add
trunk and head passes and is not counted. The program checks the forward count against the
Linear layers it really runs (forward hooks) before timing.
"""
import argparse
import math
import os
import time

import torch
import torch.nn as nn

MODALITIES = (("camera", 96), ("lidar", 64), ("proximity", 64))


def popcount(s):
    return bin(s).count("1")


def members(s):
    return [m for m in range(32) if s >> m & 1]


def enumerate_subsets(num):
    """Non-empty subsets as bit masks, by size, then by member indices (subsets.cpp)."""
    return sorted(range(1, 1 << num), key=lambda s: (popcount(s), members(s)))


def subset_weight(s, num):
    """Derived weighting w_S = 1 / (|S| C(M, |S|))."""
    k = popcount(s)
    return 1.0 / (k * math.comb(num, k))


def mutual_pairs(num):
    """(B, A) with A subset of B, |A| = |B| - 1 >= 1, ordered by B then A in enumerate order."""
    subsets = enumerate_subsets(num)
    return [(b, a) for b in subsets if popcount(b) >= 2
            for a in subsets if a & b == a and popcount(a) == popcount(b) - 1]


def make_mlp(inp, hidden, out):
    sizes = [inp, *hidden] + ([out] if out > 0 else [])
    return nn.ModuleList(nn.Linear(a, b) for a, b in zip(sizes, sizes[1:]))


def mlp_forward(layers, x, activate_last):
    for i, layer in enumerate(layers):
        x = layer(x)
        if activate_last or i + 1 < len(layers):
            x = torch.relu(x)
    return x


def kl_to_standard_normal(mu, logvar):
    return 0.5 * (logvar.exp() + mu.pow(2) - 1.0 - logvar).sum(-1)


def kl_divergence(q, p):
    (mu_q, logvar_q), (mu_p, logvar_p) = q, p
    var_ratio = (logvar_q - logvar_p).exp()
    mahalanobis = (mu_q - mu_p).pow(2) * (-logvar_p).exp()
    return 0.5 * (var_ratio + mahalanobis - 1.0 - (logvar_q - logvar_p)).sum(-1)


def reparameterize(mu, logvar, gen):
    eps = torch.randn(mu.shape, generator=gen, dtype=mu.dtype)
    return mu + (0.5 * logvar).exp() * eps


class M2VAE(nn.Module):
    """M2VAEImpl with fusion kSubsetEncoders, Gaussian likelihoods, derived weights, no re-encoding."""

    def __init__(self, modalities=MODALITIES, latent=2, trunk=(256, 128), fusion=(64,), decoder=(128, 256),
                 alpha=0.01, beta_norm=0.01):
        super().__init__()
        self.names = [n for n, _ in modalities]
        self.sizes = [d for _, d in modalities]
        self.latent, self.alpha, self.beta_norm = latent, alpha, beta_norm
        self.subsets = enumerate_subsets(len(modalities))
        self.subset_names = ["_".join(self.names[m] for m in members(s)) for s in self.subsets]
        # Construction (and so initialisation from the global generator) in the C++ order:
        # trunks, heads, decoders; LibTorch's Linear init is PyTorch's.
        self.trunks = nn.ModuleList(make_mlp(d, trunk, 0) for d in self.sizes)
        self.heads = nn.ModuleList(make_mlp(trunk[-1] * popcount(s), fusion, 2 * latent) for s in self.subsets)
        self.decoders = nn.ModuleList(make_mlp(latent, decoder, d) for d in self.sizes)

    def beta(self, s):
        return self.beta_norm * sum(self.sizes[m] for m in members(s)) / self.latent

    def head_forward(self, idx, features):
        parts = [features[m] for m in members(self.subsets[idx])]
        out = mlp_forward(self.heads[idx], torch.cat(parts, 1), activate_last=False)
        return out.chunk(2, 1)

    def loss(self, x, gen):
        M, B, P = len(self.sizes), x[0].size(0), len(self.subsets)
        features = [mlp_forward(self.trunks[m], x[m], activate_last=True) for m in range(M)]
        q, z = [], []
        for i in range(P):
            q.append(self.head_forward(i, features))
            z.append(reparameterize(*q[-1], gen))
        # One decoder call per modality on the stacked z of the subsets holding it.
        recon = [None] * P
        recon_mean = [[None] * M for _ in range(P)]
        for m in range(M):
            users = [i for i in range(P) if self.subsets[i] >> m & 1]
            logits = mlp_forward(self.decoders[m], torch.cat([z[i] for i in users], 0), activate_last=False).split(B, 0)
            for j, i in enumerate(users):
                r = (torch.sigmoid(logits[j]) - x[m]).pow(2).sum(1)
                recon[i] = r if recon[i] is None else recon[i] + r
                recon_mean[i][m] = torch.sigmoid(logits[j])  # as the C++ (only re-encoding reads it)
        terms = {}
        total = torch.zeros((), dtype=x[0].dtype)
        block = [None] * P
        for i, s in enumerate(self.subsets):
            kl = kl_to_standard_normal(*q[i])
            elbo = -recon[i] - self.beta(s) * kl
            name = self.subset_names[i]
            terms["recon/" + name] = recon[i].mean()
            terms["kl/" + name] = kl.mean()
            terms["elbo/" + name] = elbo.mean()
            block[i] = -elbo
        for b, a in mutual_pairs(M):
            ib, ia = self.subsets.index(b), self.subsets.index(a)
            mutual = kl_divergence(q[ib], q[ia])
            terms["mutual/" + self.subset_names[ib] + "|" + self.subset_names[ia]] = mutual.mean()
            block[ib] = block[ib] + self.alpha * mutual
        for i, s in enumerate(self.subsets):
            total = total + subset_weight(s, M) * block[i].mean()
        return total, terms


def forward_macs_per_sample(vae):
    """Multiply-adds of the Linear layers of one loss() per sample (see the top of the file)."""
    lin = lambda layers: sum(l.in_features * l.out_features for l in layers)
    M = len(vae.sizes)
    trunks = sum(lin(t) for t in vae.trunks)
    heads = sum(lin(h) for h in vae.heads)
    decodes = sum(lin(vae.decoders[m]) * sum(s >> m & 1 for s in vae.subsets) for m in range(M))
    return trunks + heads + decodes


def measured_forward_macs(vae, x, gen):
    """Multiply-adds of the Linear layers loss() really runs, by forward hooks."""
    count = [0]
    hook = lambda mod, inp, out: count.__setitem__(0, count[0] + inp[0].size(0) * mod.in_features * mod.out_features)
    handles = [mod.register_forward_hook(hook) for mod in vae.modules() if isinstance(mod, nn.Linear)]
    with torch.no_grad():
        vae.loss(x, gen)
    for h in handles:
        h.remove()
    return count[0]


def blas():
    try:
        with open("/proc/self/maps") as f:
            libs = {line.split()[-1] for line in f if "libblas" in line.split()[-1]}
        return ", ".join(sorted(os.path.realpath(l) for l in libs)) or "none mapped"
    except OSError:
        return "unknown"


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--batch", type=int, nargs="+", default=[128, 1024])
    parser.add_argument("--seconds", type=float, default=3.0, help="minimum timed seconds per measurement")
    parser.add_argument("--repetitions", type=int, default=3, help="timed runs per batch size (best is reported)")
    parser.add_argument("--warmup", type=int, default=5, help="untimed steps per batch size")
    parser.add_argument("--foreach", action="store_true", help="Adam's multi-tensor (foreach) implementation")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    print(f"torch {torch.__version__}, threads {torch.get_num_threads()}, Adam foreach={args.foreach}, "
          f"blas {blas()}")
    for batch in args.batch:
        # As BM_M2VAETrainStep: global seed 0 for the parameters, a generator seeded 1 for x and eps.
        torch.manual_seed(0)
        vae = M2VAE()
        opt = torch.optim.Adam(vae.parameters(), lr=1e-3, foreach=args.foreach)
        gen = torch.Generator().manual_seed(1)
        x = [torch.rand(batch, d, generator=gen) for d in vae.sizes]
        macs = forward_macs_per_sample(vae)
        measured = measured_forward_macs(vae, x, torch.Generator().manual_seed(2))
        if measured != macs * batch:
            raise RuntimeError(f"Linear multiply-adds run {measured}, counted {macs * batch}")
        gflop = 2 * 3 * macs * batch / 1e9

        def step():
            total, _ = vae.loss(x, gen)
            opt.zero_grad()
            total.backward()
            opt.step()
            return total

        first = step().item()  # the loss before any update, with the C++ benchmark's seeds
        if not math.isfinite(first):
            raise RuntimeError("loss is %g" % first)
        for _ in range(args.warmup):
            step()
        best = 0.0
        for _ in range(args.repetitions):
            n, start = 0, time.perf_counter()
            while time.perf_counter() - start < args.seconds:
                step()
                n += 1
            best = max(best, n / (time.perf_counter() - start))
        print(f"batch {batch:4d}: {best:8.2f} steps/s, {best * batch:10.0f} samples/s, "
              f"{1e3 / best:8.2f} ms/step, {gflop:6.3f} GFLOP/step, {gflop * best:6.1f} GFLOP/s "
              f"(first loss {first:.6g})")


if __name__ == "__main__":
    main()
