#!/usr/bin/python3
"""DQN update of docs/design.md#benchmarks in PyTorch: the same program as BM_DQNUpdate in bench/bench_dqn.cpp.

State 12, trunk 12 -> 128 -> 128, 3 heads 128 -> 64 -> 5 (ReLU), rows routed to their head by a
stable sort (as MultiHeadDQN's kSelect dispatch); Double-DQN targets with next-state masks,
Huber (delta 1), Adam lr 1e-3, gamma 0.95, gradient clipping at norm 10, hard target copy every
1000 updates; uniform replay of 100 000 random transitions, one index_select per field.

Run with Debian's python3-torch (not a pyenv python without torch):
    /usr/bin/python3 bench/python/dqn_update.py --threads 1 --batch 64
It prints updates/s and transitions/s (= batch x updates/s, the C++ benchmark's items/s).
"""
import argparse
import math
import time

import torch
import torch.nn as nn
import torch.nn.functional as F

STATE, ACTIONS, HEADS, REPLAY = 12, 5, 3, 100_000


class MultiHeadDQN(nn.Module):
    def __init__(self, state=STATE, actions=ACTIONS, heads=HEADS, trunk=(128, 128), head=(64,)):
        super().__init__()
        sizes = [state, *trunk]
        self.trunk = nn.ModuleList(nn.Linear(a, b) for a, b in zip(sizes, sizes[1:]))
        hs = [sizes[-1], *head, actions]
        self.heads = nn.ModuleList(
            nn.ModuleList(nn.Linear(a, b) for a, b in zip(hs, hs[1:])) for _ in range(heads))

    def features(self, x):
        for layer in self.trunk:
            x = torch.relu(layer(x))
        return x

    def head_forward(self, m, h):
        layers = self.heads[m]
        for i, layer in enumerate(layers):
            h = layer(h)
            if i + 1 < len(layers):
                h = torch.relu(h)
        return h

    def forward(self, state, head):
        h = self.features(state)
        order = torch.sort(head, dim=0, stable=True)[1]
        counts = torch.bincount(head, minlength=len(self.heads)).tolist()
        rows = h.index_select(0, order)
        parts, start = [], 0
        for m, c in enumerate(counts):
            if c > 0:
                parts.append(self.head_forward(m, rows.narrow(0, start, c)))
            start += c
        q = parts[0] if len(parts) == 1 else torch.cat(parts, 0)
        return torch.zeros_like(q).index_copy(0, order, q)


class Replay:
    """Preallocated structure of arrays, filled with random transitions."""

    def __init__(self, capacity, gen):
        n = capacity
        mask = torch.rand(n, ACTIONS, generator=gen) < 0.7
        mask[:, ACTIONS - 1] = True  # NOP
        self.fields = [torch.randn(n, STATE, generator=gen), torch.randint(HEADS, (n,), generator=gen),
                       torch.randint(ACTIONS, (n,), generator=gen), torch.randn(n, generator=gen),
                       torch.randn(n, STATE, generator=gen), mask,
                       (torch.rand(n, generator=gen) < 0.1).float(), torch.full((n,), 0.95)]
        self.size = n

    def sample(self, batch, gen):
        idx = torch.randint(self.size, (batch,), generator=gen)
        return [f.index_select(0, idx) for f in self.fields], torch.ones(batch)


class Agent:
    def __init__(self, foreach):
        self.online, self.target = MultiHeadDQN(), MultiHeadDQN()
        self.target.load_state_dict(self.online.state_dict())
        for p in self.target.parameters():
            p.requires_grad_(False)
        self.opt = torch.optim.Adam(self.online.parameters(), lr=1e-3, foreach=foreach)
        self.updates = 0

    def update(self, batch):
        state, head, action, reward, next_state, next_mask, done, discount = batch
        with torch.no_grad():
            q_target = self.target(next_state, head)
            best = self.online(next_state, head).masked_fill(~next_mask, -math.inf).argmax(1)
            value = q_target.gather(1, best.unsqueeze(1)).squeeze(1)
            live = next_mask.any(1) & ~done.bool()
            value = torch.where(live, value, torch.zeros_like(value))
            y = reward + discount * value
        q = self.online(state, head).gather(1, action.unsqueeze(1)).squeeze(1)
        loss = F.huber_loss(q, y, reduction="none", delta=1.0).mean()
        loss_value = loss.item()
        if not math.isfinite(loss_value):
            raise RuntimeError("loss is %g" % loss_value)
        self.opt.zero_grad()
        loss.backward()
        norm = float(nn.utils.clip_grad_norm_(self.online.parameters(), 10.0))
        if not math.isfinite(norm):
            raise RuntimeError("gradient norm is %g" % norm)
        self.opt.step()
        self.updates += 1
        if self.updates % 1000 == 0:
            self.target.load_state_dict(self.online.state_dict())
        td = (y - q).detach()
        stats = torch.stack([td.abs().mean(), q.detach().mean()])
        return loss_value, stats[0].item(), stats[1].item(), td


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--batch", type=int, nargs="+", default=[64, 256])
    parser.add_argument("--seconds", type=float, default=3.0, help="timed seconds per batch size")
    parser.add_argument("--repetitions", type=int, default=3, help="timed runs per batch size (best is reported)")
    parser.add_argument("--foreach", action="store_true", help="Adam's multi-tensor (foreach) implementation")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    gen = torch.Generator().manual_seed(1)
    replay = Replay(REPLAY, gen)
    print(f"torch {torch.__version__}, threads {torch.get_num_threads()}, Adam foreach={args.foreach}")
    for batch in args.batch:
        agent = Agent(args.foreach)
        for _ in range(20):  # warm-up
            agent.update(replay.sample(batch, gen)[0])
        best = 0.0
        for _ in range(args.repetitions):
            n, start = 0, time.perf_counter()
            while time.perf_counter() - start < args.seconds:
                agent.update(replay.sample(batch, gen)[0])
                n += 1
            best = max(best, n / (time.perf_counter() - start))
        print(f"batch {batch:4d}: {best:8.1f} updates/s, {best * batch:10.0f} transitions/s, "
              f"{1e6 / best:8.1f} us/update")


if __name__ == "__main__":
    main()
