"""N apf envs stepped together (docs/model.md §2.6): a few numpy gathers per step for all.

    envs = gym.make_vec("apf/Grid-v0", num_envs=1024, vectorization_mode="vector_entry_point")
    obs, info = envs.reset(seed=0)
    obs, reward, terminated, truncated, info = envs.step(envs.action_space.sample())

The world's tables are fused, as the lock-step trainer fuses them (apfcli/learn/lockstep.py),
into one int64 and one float64 table over sa = s*9 + a, so a step reads everything with two
gathers and the observation with a third. Gymnasium 1.x's next-step autoreset: the step after
an env's episode ended ignores its action and resets it (reward 0, terminated and truncated
False, the reset's info). The results are bit-identical to N ApfGridEnv in a SyncVectorEnv,
info included (key by key, with the `_key` masks Gymnasium adds), but for `collision`,
which is a code here (0 none, 1 obstacle, 2 wall: apfcli.gym.env.COLLISION_NAMES).
"""
from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ..agent.belief import Belief
from ..run.config import ApfConfig  # the defaults of gamma and max_steps: the schema's
from ..world import N_ACTIONS, OBSTACLE, World
from .cache import EnvWorld, env_world, of_world
from .env import check_common
from .obs import Encoder
from .starts import start_state

# the fused tables' columns (_fused)
_NEXT, _COLL, _GOAL, _OVER, _N, _HIT, _SENSE = range(7)
_REW, _DISC, _SPEED, _COST, _HIT_SPEED, _POT = range(6)

_STEP_KEYS = ("cost", "collision", "speed", "n", "discount", "overshoot", "goal")
_END_KEYS = ("obstacle_hits", "obstacle_speed", "safmet")


class ApfGridVectorEnv(VectorEnv):
    """num_envs copies of ApfGridEnv (same arguments) in one set of arrays."""

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 1, setup: str | Sequence[str] = "1", *,
                 goal_condition: str = "no_overshoot", gamma: float = ApfConfig.gamma,
                 max_steps: int = ApfConfig.max_steps, obs_mode: str = "multidiscrete",
                 render_mode: str | None = None, overrides: dict[str, Any] | None = None,
                 world: World | None = None, autoreset_mode=AutoresetMode.NEXT_STEP):
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) \
                or num_envs < 1:
            raise ValueError(f"num_envs must be an integer >= 1, got {num_envs!r}")
        if render_mode is not None:
            raise ValueError(f"the vector env does not render (render_mode={render_mode!r}); "
                             "render one ApfGridEnv instead")
        if AutoresetMode(autoreset_mode) is not AutoresetMode.NEXT_STEP:
            raise ValueError(f"autoreset_mode must be {AutoresetMode.NEXT_STEP.value!r}, "
                             f"got {autoreset_mode!r}")
        self.gamma, self.max_steps = check_common(gamma, max_steps)
        ew = (of_world(world) if world is not None
              else env_world(setup, goal_condition=goal_condition, overrides=overrides))
        w = self.world = ew.world
        self.belief_kw = ew.belief
        self.num_envs = N = int(num_envs)
        self.obs_mode = obs_mode
        self.encoder = Encoder(obs_mode, w, self.belief_kw)
        self.single_observation_space = self.encoder.space
        self.single_action_space = spaces.Discrete(N_ACTIONS)
        self.observation_space = batch_space(self.single_observation_space, N)
        self.action_space = batch_space(self.single_action_space, N)
        self.render_mode = None
        self._I, self._F = _fused(ew, self.gamma, self.encoder)
        self._obs_fused = self.encoder.mode == "multidiscrete"
        self._OBS = _SENSE + w.sense.shape[1]
        self._p0 = w.start_state % w.n_pos
        # what an env that resets in a step reads instead of its move: S, nothing happened
        self._I0 = np.zeros(self._I.shape[1], np.int64)
        self._I0[_NEXT] = w.start_state
        self._I0[_SENSE:self._OBS] = w.sense_at[self._p0].view(np.int64)
        if self._obs_fused:
            self._I0[self._OBS:] = self.encoder.encode(np.array([w.start_state]))[0]
        self._phi, self._P = w.phi, w.n_pos
        self._all = np.ones(N, bool)
        self._all.flags.writeable = False
        self._ids = np.arange(N)
        self.belief: Belief | None = None
        self._s = np.full(N, w.start_state, np.int64)
        self._moves = np.zeros(N, np.int64)
        self._hits = np.zeros(N, np.int64)
        self._hit_speed = np.zeros(N)
        self._autoreset = np.zeros(N, bool)
        self._started = False

    # ----------------------------------------------------------------- reset

    def reset(self, *, seed: int | list | None = None, options: dict | None = None):
        """Every env (or options["reset_mask"]'s) to its start (apfcli/gym/starts.py)."""
        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        if mask is not None:
            mask = np.asarray(mask)
            if mask.shape != (self.num_envs,) or mask.dtype != np.bool_ or not mask.any():
                raise ValueError(f"options['reset_mask'] must be a bool array of shape "
                                 f"({self.num_envs},) with a True, got {mask!r}")
        s0 = start_state(self.world, options)
        fresh = seed is not None or not self._started
        super().reset(seed=seed if isinstance(seed, (int, type(None))) else None)
        self._started = True
        ids = self._ids if mask is None else np.flatnonzero(mask)
        self._s[ids] = s0
        self._moves[ids] = 0
        self._hits[ids] = 0
        self._hit_speed[ids] = 0.0
        self._autoreset[ids] = False
        bits = np.broadcast_to(self.world.sense_at[s0 % self._P], (len(ids),) + (self._words,))
        if self.encoder.needs_belief:
            if fresh:
                self.belief = Belief(self.world, self.num_envs, **self.belief_kw)
                self.encoder.forget(self.num_envs)
                self.encoder.learnt(self.belief, self._ids)
            self._sense(ids, np.ascontiguousarray(bits))
        info = {"state": self._s.copy(), "moves": self._moves.copy(),
                "potential": self._phi.take(self._s % self._P),
                "sense": self.world.sense_at.take(self._s % self._P, 0),
                "action_mask": np.ones((self.num_envs, N_ACTIONS), bool)}
        m = self._all if mask is None else mask.copy()
        for k in list(info):
            info["_" + k] = m
        if mask is not None:  # the others' values are left out, as Gymnasium's sync env does
            for k in ("state", "moves", "potential", "sense", "action_mask"):
                info[k][~mask] = 0
        return self.encoder.encode(self._s), info

    @property
    def _words(self) -> int:
        return self.world.sense_at.shape[1]

    # ----------------------------------------------------------------- step

    def step(self, actions):
        """One move of every env (docs/model.md §2); next-step autoreset of those that ended."""
        a = np.asarray(actions)
        if a.shape != (self.num_envs,) or a.dtype.kind not in "iu":
            raise ValueError(f"actions must be an integer array of shape ({self.num_envs},), "
                             f"got {a.dtype} {a.shape}")
        if a.dtype != np.int64:
            a = a.astype(np.int64)
        if a.view(np.uint64).max() >= N_ACTIONS:  # a negative action is huge as uint64
            raise ValueError(f"actions must be in 0..{N_ACTIONS - 1}, got {a.min()}..{a.max()}")
        sa = self._s * N_ACTIONS
        sa += a
        iv = self._I.take(sa, 0)  # (N, columns of _I)
        fv = self._F.take(sa, 0)  # (N, columns of _F)
        s2 = iv[:, _NEXT]
        goal = iv[:, _GOAL] != 0
        reward = fv[:, _REW]
        moves = self._moves + 1
        self._hits += iv[:, _HIT]
        self._hit_speed += fv[:, _HIT_SPEED]
        terminated = goal
        truncated = moves >= self.max_steps
        truncated &= ~goal
        words = self._words
        sense = iv[:, _SENSE:_SENSE + words].view(np.uint64)
        info = {"cost": fv[:, _COST], "collision": iv[:, _COLL].astype(np.int8),
                "speed": fv[:, _SPEED], "action_mask": np.ones((self.num_envs, N_ACTIONS), bool),
                "n": iv[:, _N], "discount": fv[:, _DISC], "overshoot": iv[:, _OVER] != 0,
                "goal": goal}
        r = self._autoreset
        stepped = self._all
        if r.any():  # these ended last step: reset instead (their action is ignored)
            stepped = ~r
            ri = np.flatnonzero(r)
            iv[ri] = self._I0
            fv[ri] = 0.0
            terminated = terminated & stepped
            truncated &= stepped
            moves[ri] = 0
            self._hits[ri] = 0
            self._hit_speed[ri] = 0.0
            for k in ("goal", "overshoot", "collision"):
                info[k][ri] = 0
            fv[ri, _POT] = self._phi[self._p0]
            if len(ri) == self.num_envs:  # no env moved: no move keys, as in a sync env
                for k in _STEP_KEYS:
                    del info[k]
        if self.encoder.needs_belief:
            self._sense(self._ids, sense)
        done = terminated | truncated
        info.update(sense=sense, potential=fv[:, _POT], state=s2, moves=moves.copy())
        for k in list(info):
            info["_" + k] = stepped if k in _STEP_KEYS else self._all
        if done.any():
            hits = np.where(done, self._hits, 0)
            v = np.where(done, self._hit_speed / np.maximum(self._hits, 1), 0.0)
            info.update(obstacle_hits=hits, obstacle_speed=v, safmet=v * v)
            for k in _END_KEYS:
                info["_" + k] = done
        self._s, self._moves, self._autoreset = s2.copy(), moves, done
        obs = iv[:, self._OBS:] if self._obs_fused else self.encoder.encode(s2)
        return obs, reward, terminated, truncated, info

    def _sense(self, ids: np.ndarray, bits: np.ndarray) -> None:
        """Envs `ids` sensed `bits` (n, words); redraw the image of those that learnt."""
        b = self.belief
        new = (bits & ~b.known[ids]).any(1)
        if new.any():
            j = ids[new]
            b.sense(j, bits[new])
            self.encoder.learnt(b, j)


def _fused(ew: EnvWorld, gamma: float, encoder: Encoder) -> tuple[np.ndarray, np.ndarray]:
    """Everything a step reads, over sa = s*9 + a, cached with the world's γ tables:
    int64 [next state, collision, goal, overshoot, n, obstacle hit, sensed bits...,
    then the next observation for multidiscrete] and float64 [reward, discount, speed,
    cost, obstacle-hit speed, Φ at the next cell]."""
    key = ("fused", gamma, encoder.mode == "multidiscrete")
    hit = ew._by_gamma.get(key)
    if hit is None:
        w, t = ew.world, ew.tables(gamma)
        obstacle = w.collision == OBSTACLE
        cols = [w.next_state, w.collision.astype(np.int64), w.goal.astype(np.int64),
                w.overshoot.astype(np.int64), w.n_steps, obstacle.astype(np.int64)]
        iv = np.concatenate([np.stack(cols, 1), w.sense.view(np.int64)], 1)
        if encoder.mode == "multidiscrete":
            iv = np.concatenate([iv, encoder.encode(w.next_state)], 1)
        fv = np.stack([t.reward, t.discount, w.speed, obstacle.astype(np.float64),
                       np.where(obstacle, w.speed, 0.0), w.phi[w.next_state % w.n_pos]], 1)
        for x in (iv, fv):
            x.flags.writeable = False
        hit = ew._by_gamma[key] = (iv, fv)
    return hit


__all__ = ["ApfGridVectorEnv"]
