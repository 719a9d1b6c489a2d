#!/usr/bin/python3
"""Why the Q-network learns so little: what the state allows, probed on recorded decisions.

Reads the decision data sets of `m2as evaluate --policies dqn --decisions-out FILE` (state,
modality, mask, the evaluator's belief and privileged gain estimates, the action taken) and fits
small networks by regression, on three quarters of the decisions, to predict every candidate's
expected gain. On the other quarter it scores each the way the evaluator scores a policy: among
the decisions whose best belief gain exceeds 0.1 nats, the share whose chosen candidate (the
network's argmax over the valid candidates) has at least 0.95 of the best gain
(docs/design.md#evaluation). The steps from the first row to the last take away, one at a time,
what a Q-network trained by DQN lacks:

  per-candidate   one network scores each candidate from its own features and the modality
                  (the same weights for every slot)
  concatenated    the DQN's own shape: an MLP over the whole state (mu_1..mu_I, D_1..D_I), a
                  head per modality with one output per slot
  taken only      only the taken action's output gets a target, as in Q-learning
  privileged      that target is the privileged gain (the expected KL given the object's true
                  class): the scatter of a real observation's reward around its expectation,
                  less the sensor noise
and the policy's own decisions, and `nearest` (slot 0), on the same held-out decisions.
Every fit takes 4 640 Adam steps of 64 decisions (the default training's update count).
    /usr/bin/python3 scripts/probe_decisions.py runs/x/decisions.pt [more.pt ...]
"""
import argparse
import statistics

import torch

MODALITIES = 3
STEPS, BATCH = 4640, 64
THRESHOLD, RATIO = 0.1, 0.95


def layout(state_dim, I, latent):
    """Column slices of mu, D, sigma and visit bits (None when the state has none)."""
    mu, dist = slice(0, I * latent), slice(I * latent, I * (latent + 1))
    rest = state_dim - I * (latent + 1)
    sigma = visits = None
    if rest in (I * latent, I * (latent + MODALITIES)):
        sigma = slice(I * (latent + 1), I * (2 * latent + 1))
        rest -= I * latent
    if rest == I * MODALITIES:
        start = state_dim - rest
        visits = slice(start, state_dim)
    elif rest != 0:
        raise SystemExit(f"state of {state_dim} columns: not mu, D[, sigma][, visits] for I = {I}")
    return mu, dist, sigma, visits


def mlp(sizes):
    layers = []
    for a, b in zip(sizes, sizes[1:]):
        layers += [torch.nn.Linear(a, b), torch.nn.ReLU()]
    return torch.nn.Sequential(*layers[:-1])


class Concatenated(torch.nn.Module):
    """The MultiHeadDQN shape: trunk 128-128 over the state, a 64-unit head per modality."""

    def __init__(self, state_dim, I):
        super().__init__()
        self.trunk = torch.nn.Sequential(mlp([state_dim, 128, 128]), torch.nn.ReLU())
        self.heads = torch.nn.ModuleList(mlp([128, 64, I]) for _ in range(MODALITIES))

    def forward(self, state, modality):
        h = self.trunk(state)
        return torch.stack([head(h) for head in self.heads], 1)[torch.arange(state.shape[0]), modality]


class PerCandidate(torch.nn.Module):
    """One MLP scores every candidate slot from that candidate's features and the modality."""

    def __init__(self, features):
        super().__init__()
        self.net = mlp([features + MODALITIES, 128, 128, 1])

    def forward(self, feats, modality):
        onehot = torch.nn.functional.one_hot(modality, MODALITIES).float()
        onehot = onehot.unsqueeze(1).expand(-1, feats.shape[1], -1)
        return self.net(torch.cat([feats, onehot], 2)).squeeze(2)


def share_most_informative(scores, gain, valid):
    """The evaluator's rule on decisions with a best gain above THRESHOLD (candidates only)."""
    best = gain.masked_fill(~valid, -1.0).amax(1)
    counted = valid.any(1) & (best > THRESHOLD)
    choice = scores.masked_fill(~valid, float("-inf")).argmax(1, keepdim=True)
    chosen = gain.gather(1, choice).squeeze(1)
    return float((chosen >= RATIO * best)[counted].float().mean())


def fit(model, inputs, target, valid, taken, train, seed):
    """Adam regression of model(*inputs) on target: every valid slot, or only `taken`'s."""
    torch.manual_seed(seed)
    opt = torch.optim.Adam(model.parameters(), 1e-3)
    for _ in range(STEPS):
        idx = train[torch.randint(0, train.shape[0], (BATCH,))]
        out = model(*(x[idx] for x in inputs))
        if taken is None:
            loss = ((out - target[idx])[valid[idx]] ** 2).mean()
        else:
            a = taken[idx]
            keep = a < out.shape[1]  # NOP has no gain to regress
            pick = a[keep].unsqueeze(1)
            loss = ((out[keep].gather(1, pick) - target[idx][keep].gather(1, pick)) ** 2).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
    return model


def probe(path, latent, seed):
    d = torch.load(path)
    state, gain, privileged = d["state"], d["expected_gain"], d["expected_gain_privileged"]
    modality, action = d["modality"].long().squeeze(1), d["label"].long()
    n, I = gain.shape
    mu, dist, sigma, visits = layout(state.shape[1], I, latent)
    valid = gain >= 0
    per = {"mu": state[:, mu].view(n, I, latent), "D": state[:, dist].view(n, I, 1)}
    if sigma is not None:
        per["sigma"] = state[:, sigma].view(n, I, latent)
    if visits is not None:
        per["visits"] = state[:, visits].view(n, I, MODALITIES)
    paper = torch.cat([state[:, mu], state[:, dist]], 1)  # the paper's state, whatever else was on
    gen = torch.Generator().manual_seed(seed)
    order = torch.randperm(n, generator=gen)
    train, test = order[: 3 * n // 4], order[3 * n // 4:]

    def score(model, inputs):
        with torch.no_grad():
            return share_most_informative(model(*(x[test] for x in inputs)), gain[test], valid[test])

    rows = []
    for names in (["mu"], ["mu", "sigma", "visits"]):
        if not all(k in per for k in names):
            continue
        feats = torch.cat([per[k] for k in names], 2)
        model = fit(PerCandidate(feats.shape[2]), (feats, modality), gain, valid, None, train, seed)
        rows.append((f"per-candidate ({', '.join(names)}), belief gains", score(model, (feats, modality))))
    for label, target, taken in (("concatenated, every slot, belief gains", gain, None),
                                 ("concatenated, taken action only, belief gains", gain, action),
                                 ("concatenated, taken action only, privileged gains", privileged, action)):
        model = fit(Concatenated(paper.shape[1], I), (paper, modality), target, valid, taken, train, seed)
        rows.append((label, score(model, (paper, modality))))
    # The policy's own decisions: NOP where a candidate is worth > THRESHOLD counts as wrong.
    g, v, a = gain[test], valid[test], action[test]
    best = g.masked_fill(~v, -1.0).amax(1)
    counted = v.any(1) & (best > THRESHOLD)
    chosen = g.gather(1, a.clamp_max(I - 1).unsqueeze(1)).squeeze(1)
    rows.append(("the recorded policy's own decisions",
                 float(((a < I) & (chosen >= RATIO * best))[counted].float().mean())))
    rows.append(("nearest (slot 0)", share_most_informative(
        torch.arange(I, 0, -1).float().expand(test.shape[0], I), g, v)))
    noise = float((privileged - gain)[valid].var() / gain[valid].var())
    return rows, noise, n


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("decisions", nargs="+", help="files of m2as evaluate --decisions-out")
    parser.add_argument("--latent-dim", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    torch.set_num_threads(1)
    results = [probe(p, args.latent_dim, args.seed) for p in args.decisions]
    print(f"{len(results)} file(s), {', '.join(str(r[2]) for r in results)} decisions")
    print("noise: var(privileged - belief gain) / var(belief gain) = "
          + ", ".join(f"{r[1]:.2f}" for r in results))
    print("\n| fit (judged on held-out decisions) | most informative, per file | mean ± sd |\n|---|---|---|")
    for i, (label, _) in enumerate(results[0][0]):
        values = [r[0][i][1] for r in results]
        sd = statistics.stdev(values) if len(values) > 1 else 0.0
        print(f"| {label} | {' / '.join(f'{x:.3f}' for x in values)} | {statistics.mean(values):.3f} ± {sd:.3f} |")


if __name__ == "__main__":
    main()
