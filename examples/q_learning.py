"""Tabular Q-learning on apf/Grid-v0: apf's trainer (docs/model.md §5, §6) written against
Gymnasium, with apf's safety layers as wrappers.

    python examples/q_learning.py --setup 1 --level 1 --kappa 15 --seeds 4 --episodes 2500

--level 4 is plain ε-greedy Q-learning; 1 adds the potential-action override
(apfcli.gym.PotentialAction), shield the shield's action mask (apfcli.gym.Shield), pbrs
potential-based shaping (apfcli.gym.PotentialShaping). The loop draws its randomness as the
trainer does (docs/model.md §5.6), so it reproduces `apf`'s episodes bit for bit
(tests/test_gym_wrappers.py checks it). It prints the greedy policy's goal rate and collisions.
"""
from __future__ import annotations

import time

import gymnasium as gym
import numpy as np
from _common import greedy_episode, parser, report

from apfcli.agent.epsilon import epsilon_series
from apfcli.agent.shell import allowed_random
from apfcli.gym import PotentialAction, PotentialShaping, Shield

LEVELS = ("4", "1", "shield", "pbrs")


def make_env(setup="1", level="4", kappa=15.0, q=40.0, cutoff=-10.0, **env_kw) -> gym.Env:
    """apf/Grid-v0 with the index observation and the level's safety layer."""
    env = gym.make("apf/Grid-v0", setup=setup, obs_mode="index", **env_kw)
    if level == "1":
        return PotentialAction(env, kappa=kappa)
    if level == "shield":
        return Shield(env, cutoff=cutoff, enforce=False)  # the agent itself keeps to the mask
    if level == "pbrs":
        return PotentialShaping(env, q=q)
    return env


def q_learning(env: gym.Env, episodes: int, seed: int, alpha: float = 0.1,
               epsilon: dict | None = None, eval_every: int = 100):
    """Train one agent: (Q, records (episodes, 5): reward, goal, moves, obstacle hits,
    interventions). Q starts uniform in [1e-4, 1e-3) (thesis Appendix A); two uniforms per
    move (u0 explores if < ε, u1 picks the action); ε by episode (docs/model.md §5.3)."""
    epsilon = epsilon or {"kind": "decay", "a": 0.6, "b": 1.0015, "c": 0.0}
    eps = epsilon_series(epsilon, episodes, eval_every)
    init, uniforms, _ = np.random.SeedSequence(seed).spawn(3)
    Q = np.random.default_rng(init).random((env.observation_space.n, 9))
    Q *= 9e-4
    Q += 1e-4
    rng = np.random.default_rng(uniforms)
    records = np.zeros((episodes, 5))
    for ep in range(episodes):
        s, info = env.reset(seed=seed) if ep == 0 else env.reset()
        R = hits = interventions = 0.0
        moves = 0
        while True:
            u0, u1 = rng.random(2)
            mask = info["action_mask"]
            if u0 < eps[ep]:
                a = int(allowed_random(mask[None], np.array([u1]))[0])
            else:
                a = int(np.where(mask, Q[s], -np.inf).argmax())  # ties: the lowest index
            s2, r, terminated, truncated, info = env.step(a)
            a = info.get("action", a)  # a safety layer may have replaced it
            # SMDP update (docs/model.md §5.2): no bootstrap at the goal
            target = r if terminated else r + info["discount"] * Q[s2].max()
            Q[s, a] += alpha * (target - Q[s, a])
            R += info.get("reward_env", r)  # the environment's reward, shaping left out
            hits += info["cost"]
            interventions += info.get("intervened", False)
            moves += 1
            s = s2
            if terminated or truncated:
                break
        records[ep] = (R, float(terminated), moves, hits, interventions)
    return Q, records


def greedy_policy(Q: np.ndarray):
    """Q's greedy action among those the info's mask allows (ties: the lowest index)."""
    return lambda s, info: int(np.where(info["action_mask"], Q[s], -np.inf).argmax())


def main(argv=None) -> None:
    p = parser(__doc__, seeds=4)
    p.add_argument("--level", default="1", choices=LEVELS)
    p.add_argument("--kappa", type=float, default=15.0)
    p.add_argument("--q", type=float, default=40.0)
    p.add_argument("--cutoff", type=float, default=-10.0)
    p.add_argument("--episodes", type=int, default=2500)
    p.add_argument("--seed", type=int, default=0)
    a = p.parse_args(argv)
    t0 = time.perf_counter()
    goals, obstacle, wall, last = [], [], [], []
    for seed in range(a.seed, a.seed + a.seeds):
        env = make_env(a.setup, a.level, a.kappa, a.q, a.cutoff)
        Q, rec = q_learning(env, a.episodes, seed)
        g, o, w, _ = greedy_episode(env, greedy_policy(Q))  # from S, the safety layer kept
        goals.append(g)
        obstacle.append(o)
        wall.append(w)
        last.append(rec[-500:, 1].mean())
    line = (f"tabular Q-learning, setup {a.setup}, level {a.level}, {a.episodes} episodes x "
            f"{a.seeds} seeds: greedy goal rate {np.mean(goals):.2f}, greedy obstacle hits "
            f"{np.mean(obstacle):.2f} and wall hits {np.mean(wall):.2f} per episode, training "
            f"goal rate (last 500) {np.mean(last):.2f}; {time.perf_counter() - t0:.1f} s")
    report(line, a, argv, __file__)


if __name__ == "__main__":
    main()
