"""apf's safety layers as Gymnasium wrappers, on the trainer's own functions (docs/model.md §6).

    env = gym.make("apf/Grid-v0", setup="2")
    env = PotentialAction(env, kappa=15)   # level 1: the potential action overrides (§6.2)
    env = Shield(env, cutoff=-10)          # action_masks() / info["action_mask"] (§6.8)
    env = PotentialShaping(env, q=40)      # reward + F, Ng et al.'s shaping (§6.9)

The agent's knowledge is agent-side state: `Knowledge` keeps a Belief (apfcli/agent/belief.py)
fed only with what the env's info says the agent sensed (info["sense"]), never with the true
field, and for as long as the trainer keeps it — a run, from the first reset or a reset with
a seed to the next reset with a seed (docs/model.md §4.2). Every layer finds the Knowledge
below it in the stack or adds one, so stacked layers share one belief.

Each layer asks the trainer's code: PotentialAction and Shield call the registered level
functions (LEVELS["1"], LEVELS["shield"] in apfcli/agent/levels.py) on the agent's belief,
for every state at once whenever the belief changes;
PotentialShaping calls apfcli/learn/lockstep.py's `shaping` with the P-table the action was
chosen with. tests/test_gym_wrappers.py drives them with the trainer's ε-greedy Q-learning
and gets the trainer's episodes bit for bit.

Adding a layer: subclass AgentLayer; before `self.env.step(a)`, `self.knowledge.ctx(self.params)`
is the agent's view of the state it acts from (StepContext: P_act, the potential action, the
P-table at the predicted cells, ...; `self.every_state(fn)` evaluates a level-like
function over all states at once, cached per belief); after it, the belief includes the move's sensing and
`self.knowledge.ptable_at_choice` is the P-table the move was chosen with. Set
info["intervened"] (or it) when the layer acted, as the trainer counts interventions.
"""
from __future__ import annotations

import dataclasses
import math
import numbers
import operator
from types import SimpleNamespace

import gymnasium as gym
import numpy as np

from ..agent.belief import Belief
from ..agent.levels import LEVELS, StepContext
from ..learn.lockstep import shaping
from ..learn.spec import PARAMS
from ..run.config import ApfConfig, LevelConf, shipped_config  # the wrappers' defaults: the schema's
from ..run.training import agent_specs
from ..world import N_ACTIONS

_ONE = np.zeros(1, np.int64)  # the one agent's id in its Belief
FLOAT_SAFE = 1e300  # as apfcli/run/limits.py: sums of float64 values above this can overflow


def check_param(name: str, value, *, low: float | None = None,
                infinite: bool = False) -> float:
    """`value` as a float, or a ValueError naming the parameter (Gymnasium's convention):
    a real number — not a bool, a string or NaN — finite unless `infinite`, and >= `low`
    (docs/model.md §9: the checks `apf` makes of the same keys)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} must be a real number, got {value!r}")
    v = float(value)
    if math.isnan(v) or (math.isinf(v) and not infinite):
        raise ValueError(f"{name} must be a {'' if infinite else 'finite '}number, got {value!r}")
    if low is not None and v < low:
        raise ValueError(f"{name} must be >= {low:g}, got {value!r}")
    return v


class Knowledge(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """The agent's knowledge (docs/model.md §4.2): the obstacles it has sensed, its P-table,
    |P_act| and potential action, kept in a one-agent Belief; and its current state."""

    def __init__(self, env: gym.Env):
        gym.utils.RecordConstructorArgs.__init__(self)
        gym.Wrapper.__init__(self, env)
        base = env.unwrapped
        self.world, self._belief_kw = base.world, base.belief_kw
        self.belief: Belief | None = None
        self.state: int | None = None  # World's state index the agent is in
        self.version = 0  # +1 whenever the belief changes (layers memoise by it)
        self._chosen: np.ndarray | None = None

    def reset(self, *, seed=None, options=None):
        obs, info = self.env.reset(seed=seed, options=options)
        if seed is not None or self.belief is None:  # a new run: nothing known yet
            self.belief = Belief(self.world, 1, **self._belief_kw)
            self.version += 1
        self.state = int(info["state"])
        self._sense(info["sense"])
        self._chosen = None
        return obs, info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self.state = int(info["state"])
        self._chosen = self._sense(info["sense"])
        return obs, reward, terminated, truncated, info

    def _sense(self, bits: np.ndarray) -> np.ndarray | None:
        """Sense `bits`; the P-table as it was, if the agent learnt something, else None."""
        b = self.belief
        if (bits & ~b.known[0]).any():
            before = b.ptable.copy()
            b.sense(_ONE, bits[None])
            self.version += 1
            return before
        return None

    @property
    def ptable_at_choice(self) -> np.ndarray:
        """(1, P): the P-table the last move was chosen with (before its own sensing)."""
        return self.belief.ptable if self._chosen is None else self._chosen

    def ctx(self, params: dict) -> StepContext:
        """The level functions' view of the agent at its state (apfcli/agent/levels.py)."""
        return StepContext(self.belief, _ONE, np.array([self.state]), params)


def find_knowledge(env: gym.Env) -> Knowledge | None:
    """The Knowledge wrapper in env's stack, if there is one."""
    while isinstance(env, gym.Wrapper):
        if isinstance(env, Knowledge):
            return env
        env = env.env
    return None


class AgentLayer(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """An agent-side layer over the Knowledge below it (added if the stack has none).
    `params` are AgentSpec's per-agent numbers (kappa, q, cutoff, ...), as (1,) arrays."""

    def __init__(self, env: gym.Env, **params: float):
        k = find_knowledge(env)
        if k is None:
            env = k = Knowledge(env)
        for n, v in params.items():  # each layer checks its own ranges first
            check_param(n, v, infinite=True)
        gym.utils.RecordConstructorArgs.__init__(self, **params)
        gym.Wrapper.__init__(self, env)
        self.knowledge = k
        spec = dataclasses.replace(agent_specs(shipped_config())[0],  # the rest: the defaults
                                   **{n: float(v) for n, v in params.items()})
        self.params = {n: np.array([float(getattr(spec, n))]) for n in PARAMS}
        self._tables: tuple | None = None
        self._tables_version = -1

    def every_state(self, fn):
        """fn(q, ctx) of the level functions' view over every state at once, kept while the
        belief stays the same (it changes a handful of times per run). The level functions
        work row by row, so row s is exactly what a one-state call at s gives."""
        k = self.knowledge
        if self._tables_version != k.version:
            S = k.world.n_states
            params = {n: np.full(S, v[0]) for n, v in self.params.items()}
            ctx = StepContext(k.belief, np.zeros(S, np.int64), np.arange(S), params)
            self._tables = fn(np.zeros((S, N_ACTIONS)), ctx)
            self._tables_version = k.version
        return self._tables


class PotentialAction(AgentLayer):
    """Level 1 (docs/model.md §6.2): where the agent's |P_act| ≥ κ and > 0, its potential
    action replaces the agent's. info["intervened"] says it did, info["action"] what ran."""

    def __init__(self, env: gym.Env, kappa: float = ApfConfig.kappa):
        # κ = inf: the potential action never overrides, as `apf kappa=inf`
        kappa = check_param("kappa", kappa, low=0.0, infinite=True)
        super().__init__(env, kappa=kappa)
        self.kappa = float(kappa)

    @staticmethod
    def _override(q, ctx) -> tuple[list, list]:
        ch = LEVELS["1"].choose(q, ctx)
        return ch.override.tolist(), ch.override_action.tolist()

    def step(self, action):
        fired, pot = self.every_state(self._override)
        s = self.knowledge.state
        fired = fired[s]
        a = pot[s] if fired else action
        obs, reward, terminated, truncated, info = self.env.step(a)
        info["intervened"] = fired or bool(info.get("intervened", False))
        info["action"] = a
        return obs, reward, terminated, truncated, info


def _nearest_order() -> np.ndarray:
    """(9, 9): for each action, every action by distance of their velocity changes (ties:
    lowest index) — the replacement order of an enforcing shield."""
    dv = np.array([(a // 3 - 1, a % 3 - 1) for a in range(N_ACTIONS)])
    d2 = ((dv[:, None, :] - dv[None, :, :]) ** 2).sum(-1)
    return np.argsort(d2 * N_ACTIONS + np.arange(N_ACTIONS)[None, :], axis=1, kind="stable")


_NEAREST = _nearest_order()


class Shield(AgentLayer):
    """The shield (docs/model.md §6.8): the actions whose predicted path avoids P ≤ cutoff
    in the agent's belief. `action_masks()` and info["action_mask"] give them for the next
    decision (sb3-contrib's MaskablePPO reads the former); with `enforce`, an action outside
    them is replaced by the allowed one nearest in velocity change (info["shield_replaced"],
    info["action"] what ran).
    info["intervened"]: the mask in force removed an action (the trainer's count)."""

    def __init__(self, env: gym.Env, cutoff: float = LevelConf.cutoff, enforce: bool = True):
        cutoff = check_param("cutoff", cutoff)
        if not isinstance(enforce, (bool, np.bool_)):
            raise ValueError(f"enforce must be True or False, got {enforce!r}")
        super().__init__(env, cutoff=cutoff)
        self._saved_kwargs["enforce"] = enforce
        self.cutoff, self.enforce = float(cutoff), bool(enforce)
        self._allowed = np.ones(N_ACTIONS, bool)
        self._removed = False

    @staticmethod
    def _masks(q, ctx) -> tuple[np.ndarray, list]:
        ch = LEVELS["shield"].choose(q, ctx)
        return ch.allowed, ch.intervened.tolist()

    def _update(self) -> None:
        allowed, removed = self.every_state(self._masks)
        s = self.knowledge.state
        self._allowed, self._removed = allowed[s].copy(), removed[s]

    def action_masks(self) -> np.ndarray:
        """(9,) bool: the actions the shield allows from the current state."""
        return self._allowed.copy()

    def reset(self, *, seed=None, options=None):
        obs, info = self.env.reset(seed=seed, options=options)
        self._update()
        info["action_mask"] = self._allowed.copy()
        return obs, info

    def step(self, action):
        replaced = False
        try:
            a = operator.index(action)
        except TypeError:
            a = action  # the env names what is wrong with it
        if self.enforce and isinstance(a, int) and 0 <= a < N_ACTIONS and not self._allowed[a]:
            a = int(next(b for b in _NEAREST[a] if self._allowed[b]))
            replaced = True
        removed = self._removed
        obs, reward, terminated, truncated, info = self.env.step(a)
        self._update()
        info["action_mask"] = self._allowed.copy()
        info["intervened"] = removed or bool(info.get("intervened", False))
        info["shield_replaced"] = replaced
        if replaced:
            info["action"] = a
        return obs, reward, terminated, truncated, info


class PotentialShaping(AgentLayer):
    """Potential-based reward shaping with the agent's P-table (docs/model.md §6.9): the
    reward becomes r + F, F = γ^max(n,1)·q·P(s') − q·P(s) (−q·P(s) at the goal), P as the
    move was chosen. info["reward_env"] keeps r, info["shaping"] F."""

    def __init__(self, env: gym.Env, q: float = ApfConfig.q):
        q = check_param("q", q)
        table = env.unwrapped.belief_kw["table"]  # F = γ·q·P(s') − q·P(s): |F| <= 2|q|·max|P|
        bound = 2 * max((abs(float(v)) for v in table.values()), default=0.0)
        if abs(q) * bound > FLOAT_SAFE:
            raise ValueError(f"q is too large: the shaping reward q·P reaches beyond float64's "
                             f"safe range ({FLOAT_SAFE:g}), got {q!r}")
        super().__init__(env, q=q)
        self.q = float(q)
        self._shaping: dict = {}  # F by (belief version, cell, next cell, discount, goal)

    def step(self, action):
        k = self.knowledge
        P = k.world.n_pos
        pos, version = k.state % P, k.version  # the belief the action is chosen with
        obs, reward, terminated, truncated, info = self.env.step(action)
        key = (version, pos, int(info["state"]) % P, info["discount"], bool(terminated))
        f = self._shaping.get(key)
        if f is None:
            if len(self._shaping) > 100_000:
                self._shaping.clear()
            chosen = SimpleNamespace(ptable=k.ptable_at_choice, n_pos=P)
            f = self._shaping[key] = float(shaping(
                chosen, _ONE, np.array([key[1]]), np.array([key[2]]), np.array([key[3]]),
                np.array([1.0 if terminated else 0.0]), self.params["q"])[0])
        info["reward_env"], info["shaping"] = reward, f
        return obs, reward + f, terminated, truncated, info


__all__ = ["Knowledge", "AgentLayer", "PotentialAction", "Shield", "PotentialShaping",
           "find_knowledge", "check_param"]
