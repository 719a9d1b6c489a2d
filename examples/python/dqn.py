#!/usr/bin/python3
"""A multi-headed DQN on m2as.PerceivedEnv in plain PyTorch, in one file (CleanRL's style; docs/python.md#dqn).

The same learner as `m2as train` in outline (docs/design.md#dqn): one shared trunk and one head per modality, the
robots' transitions in one replay (with robots deciding in turn, each robot's state holding its teammates' claims), Double-DQN targets over the valid actions of the next state, the Huber loss,
Adam, gradient clipping and a hard target copy. The worlds play the training episodes `m2as train` plays for the same
seed (a round: every world one episode). At the end the greedy policy is evaluated with m2as.evaluate beside the
baselines on the validation episodes, into OUT/eval (evaluation.json, evaluation.md, evaluation_episodes.csv).

    PYTHONPATH=build/python /usr/bin/python3 examples/python/dqn.py --vae runs/default/vae-env/checkpoint.pt
"""
import argparse
import json
import os
import random
import time

import torch
import torch.nn as nn
import torch.nn.functional as F

import m2as


def parse_args():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--config", default="configs/class_kl.yaml", help="an RL config (m2as train's)")
    p.add_argument("--vae", required=True, help="an m2as pretrain checkpoint")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--num-envs", type=int, default=16, help="worlds stepped side by side")
    p.add_argument("--rounds", type=int, default=150, help="rounds: every world plays one episode")
    p.add_argument("--lr", type=float, default=1e-3)
    p.add_argument("--gamma", type=float, default=0.95)
    p.add_argument("--batch-size", type=int, default=64)
    p.add_argument("--buffer-size", type=int, default=100_000)
    p.add_argument("--learning-starts", type=int, default=1000, help="stored transitions before the first update")
    p.add_argument("--updates-per-step", type=int, default=4, help="gradient steps per joint step")
    p.add_argument("--target-update-every", type=int, default=500, help="updates between hard target copies")
    p.add_argument("--epsilon-start", type=float, default=1.0)
    p.add_argument("--epsilon-end", type=float, default=0.02)
    p.add_argument("--epsilon-steps", type=int, default=30_000, help="stored transitions over which ε falls")
    p.add_argument("--trunk", type=int, nargs="+", default=[128, 128])
    p.add_argument("--head", type=int, nargs="+", default=[64])
    p.add_argument("--eval-episodes", type=int, default=200, help="validation episodes of the final evaluation")
    p.add_argument("--baselines", default="random,nearest,greedy_stop", help="played beside the DQN at the end")
    p.add_argument("--out", default="runs/python-dqn")
    return p.parse_args()


class MultiHeadDQN(nn.Module):
    """Q(s, ·) through a shared trunk and the head of the robot's modality (docs/design.md#dqn)."""

    def __init__(self, state_dim, num_actions, num_heads, trunk, head):
        super().__init__()
        sizes = [state_dim, *trunk]
        self.trunk = nn.Sequential(*[m for a, b in zip(sizes, sizes[1:]) for m in (nn.Linear(a, b), nn.ReLU())])
        hs = [sizes[-1], *head]
        self.heads = nn.ModuleList(
            nn.Sequential(*[m for a, b in zip(hs, hs[1:]) for m in (nn.Linear(a, b), nn.ReLU())],
                          nn.Linear(hs[-1], num_actions)) for _ in range(num_heads))

    def forward(self, state, head):
        h = self.trunk(state)
        q = torch.empty(state.shape[0], self.heads[0][-1].out_features)
        for m, layers in enumerate(self.heads):
            rows = (head == m).nonzero().flatten()
            if len(rows):
                q[rows] = layers(h[rows])
        return q


def masked_argmax(q, mask):
    return q.masked_fill(~mask, float("-inf")).argmax(1)


class Replay:
    """Uniform replay of robot transitions (s, head, a, r, s', mask', done) in preallocated tensors."""

    def __init__(self, capacity, state_dim, num_actions):
        self.capacity, self.size, self.next = capacity, 0, 0
        self.state = torch.zeros(capacity, state_dim)
        self.next_state = torch.zeros(capacity, state_dim)
        self.head = torch.zeros(capacity, dtype=torch.long)
        self.action = torch.zeros(capacity, dtype=torch.long)
        self.reward = torch.zeros(capacity)
        self.next_mask = torch.zeros(capacity, num_actions, dtype=torch.bool)
        self.done = torch.zeros(capacity)

    def add(self, state, head, action, reward, next_state, next_mask, done):
        n = state.shape[0]
        idx = (torch.arange(n) + self.next) % self.capacity
        for buf, value in ((self.state, state), (self.head, head), (self.action, action), (self.reward, reward),
                           (self.next_state, next_state), (self.next_mask, next_mask), (self.done, done)):
            buf[idx] = value
        self.next = (self.next + n) % self.capacity
        self.size = min(self.size + n, self.capacity)

    def sample(self, batch, generator):
        i = torch.randint(self.size, (batch,), generator=generator)
        return (self.state[i], self.head[i], self.action[i], self.reward[i], self.next_state[i], self.next_mask[i],
                self.done[i])


def main():
    args = parse_args()
    random.seed(args.seed)
    torch.manual_seed(args.seed)
    torch.set_num_threads(args.threads)
    m2as.keep_freed_memory()
    gen = torch.Generator().manual_seed(args.seed)
    os.makedirs(args.out, exist_ok=True)

    env = m2as.PerceivedEnv(args.config, args.vae, num_envs=args.num_envs, seed=args.seed, autoreset=False,
                            sets=[f"threads={args.threads}"])
    E, K, S, A, heads = env.num_envs, env.num_robots, env.state_dim, env.num_actions, len(env.vae.modalities)
    q_net = MultiHeadDQN(env.state_dim, A, heads, args.trunk, args.head)
    target = MultiHeadDQN(env.state_dim, A, heads, args.trunk, args.head)
    target.load_state_dict(q_net.state_dict())
    optimizer = torch.optim.Adam(q_net.parameters(), lr=args.lr)
    replay = Replay(args.buffer_size, env.state_dim, A)

    def act(state, head, mask, epsilon):
        """ε-greedy over each row's valid actions."""
        with torch.no_grad():
            greedy = masked_argmax(q_net(state, head), mask)
        explore = torch.rand(len(state), generator=gen) < epsilon
        uniform = masked_argmax(torch.rand(len(state), A, generator=gen), mask)
        return torch.where(explore, uniform, greedy)

    # Robots deciding in turn (env.decide_in_turn, docs/python.md#in-turn): robot k's state holds the claims of the
    # robots before it in the same joint step, so its transition ends at its next decision, whose state holds that
    # step's claims. Until then it waits here, one row per robot.
    wait_state, wait_head = torch.zeros(E * K, S), torch.zeros(E * K, dtype=torch.long)
    wait_action, wait_reward = torch.zeros(E * K, dtype=torch.long), torch.zeros(E * K)
    waiting = torch.zeros(E * K, dtype=torch.bool)

    stored = updates = episodes = 0
    returns = []
    start = time.time()
    for round_ in range(args.rounds):
        obs, _ = env.reset(seed=args.seed) if round_ == 0 else env.reset()  # the rounds' training episodes
        done = torch.zeros(env.num_envs, dtype=torch.bool)
        while not done.all():
            rows = obs["active"].nonzero().flatten()
            state, head, mask = obs["state"][rows], obs["head"][rows], obs["mask"][rows]
            epsilon = max(args.epsilon_end, args.epsilon_start - (args.epsilon_start - args.epsilon_end) *
                          stored / args.epsilon_steps)
            actions = torch.full((E * K,), A - 1)
            if not env.decide_in_turn:
                chosen = act(state, head, mask, epsilon)
                actions[rows] = chosen
            else:
                chosen = torch.empty(len(rows), dtype=torch.long)
                for k in range(K):  # robot 0 of every world first, then robot 1 seeing robot 0's choice, …
                    sel = (rows % K == k).nonzero().flatten()
                    if len(sel):
                        state[sel] = env.claimed_states(rows[sel], actions)
                        chosen[sel] = act(state[sel], head[sel], mask[sel], epsilon)
                        actions[rows[sel]] = chosen[sel]
                ended = waiting[rows]  # the transitions that end at this decision
                if ended.any():
                    w = rows[ended]
                    replay.add(wait_state[w], wait_head[w], wait_action[w], wait_reward[w], state[ended], mask[ended],
                               torch.zeros(len(w)))
                    stored += len(w)
                waiting[rows] = False
            next_obs, reward, terminated, truncated, info = env.step(actions)
            robot_reward, robot_done = info["robot_reward"][rows], info["robot_done"][rows]
            if not env.decide_in_turn:
                replay.add(state, head, chosen, robot_reward, next_obs["state"][rows], next_obs["mask"][rows],
                           robot_done.float())
                stored += len(rows)
            else:
                if robot_done.any():  # the robot's last transition: no next state
                    n = int(robot_done.sum())
                    replay.add(state[robot_done], head[robot_done], chosen[robot_done], robot_reward[robot_done],
                               torch.zeros(n, S), torch.ones(n, A, dtype=torch.bool), torch.ones(n))
                    stored += n
                go_on = rows[~robot_done]
                wait_state[go_on], wait_head[go_on] = state[~robot_done], head[~robot_done]
                wait_action[go_on], wait_reward[go_on] = chosen[~robot_done], robot_reward[~robot_done]
                waiting[go_on] = True
            for e in info["final"].nonzero().flatten().tolist():
                returns.append(float(info["episode_return"][e]))
                episodes += 1
            done |= terminated | truncated
            obs = next_obs
            if replay.size < args.learning_starts:
                continue
            for _ in range(args.updates_per_step):
                s, h, a, r, s2, m2, d = replay.sample(args.batch_size, gen)
                with torch.no_grad():  # Double DQN: the online net picks, the target net values
                    a2 = masked_argmax(q_net(s2, h), m2)
                    y = r + args.gamma * (1 - d) * target(s2, h).gather(1, a2[:, None]).squeeze(1)
                q = q_net(s, h).gather(1, a[:, None]).squeeze(1)
                loss = F.huber_loss(q, y, delta=1.0)
                optimizer.zero_grad()
                loss.backward()
                nn.utils.clip_grad_norm_(q_net.parameters(), 10.0)
                optimizer.step()
                updates += 1
                if updates % args.target_update_every == 0:
                    target.load_state_dict(q_net.state_dict())
        elapsed = time.time() - start
        recent = returns[-env.num_envs:]
        print(f"dqn.py: round {round_ + 1}/{args.rounds}  episodes {episodes}  return {sum(recent) / len(recent):.3f}"
              f"  ε {epsilon:.3f}  {episodes / elapsed:.1f} episodes/s  ETA "
              f"{elapsed / (round_ + 1) * (args.rounds - round_ - 1):.0f} s", flush=True)
    train_seconds = time.time() - start

    def greedy_policy(d):
        with torch.no_grad():
            return masked_argmax(q_net(d["state"], d["head"]), d["mask"])

    result = m2as.evaluate(greedy_policy, name="python_dqn", config=args.config, vae=args.vae,
                           policies=[p for p in args.baselines.split(",") if p], episodes=args.eval_episodes,
                           out=os.path.join(args.out, "eval"), sets=[f"threads={args.threads}"])
    summary = {"rounds": args.rounds, "episodes": episodes, "transitions": stored, "updates": updates,
               "train_seconds": train_seconds, "episodes_per_second": episodes / train_seconds,
               "threads": args.threads, "seed": args.seed,
               "evaluation": {k: v["team_return"]["mean"] for k, v in result["policies"].items()}}
    with open(os.path.join(args.out, "summary.json"), "w") as f:
        json.dump(summary, f, indent=2)
    torch.save(q_net.state_dict(), os.path.join(args.out, "q_net.pt"))
    print(result["table"])
    print(f"dqn.py: {episodes} episodes in {train_seconds:.1f} s ({episodes / train_seconds:.2f} episodes/s, "
          f"{args.threads} thread(s)); evaluation in {os.path.join(args.out, 'eval')}")


if __name__ == "__main__":
    main()
