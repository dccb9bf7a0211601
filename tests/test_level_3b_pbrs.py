"""Level 3b_pbrs (docs/model.md §6.11): 3b's softmax choice, pbrs's shaping in the learning
target; the Table 7.2 variants preset composes what it says."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from defaults import default_shared, default_spec, thesis_world

from apfcli.agent import levels as lv
from apfcli.learn import COLUMN, train_agents
from apfcli.world import parse_map

ROOT = Path(__file__).resolve().parents[1]
TINY = thesis_world(parse_map(["S.G", "...", ".#."]))  # Φ(S) = -3


def test_3b_pbrs_chooses_as_3b():
    assert lv.LEVELS["3b_pbrs"].shaped and not lv.LEVELS["3b"].shaped
    assert lv.LEVELS["3b_pbrs"].params == ("tau", "q")


def test_3b_pbrs_with_q_zero_is_3b_bit_for_bit():
    """q = 0: no shaping, and 3b's q·P(s) term is 0 too: the same run as 3b (which trains on
    the scalar path here, 3b_pbrs in lock-step: the same bits)."""
    sh = default_shared(eval_every=10, prior="full")
    a = train_agents(TINY, [default_spec(seed=s, level="3b", q=0.0, tau=5.0, episodes=30)
                            for s in (1, 2)], sh)
    b = train_agents(TINY, [default_spec(seed=s, level="3b_pbrs", q=0.0, tau=5.0, episodes=30)
                            for s in (1, 2)], sh)
    for x, y in zip(a, b):
        assert x.records.tobytes() == y.records.tobytes()
        assert x.q.tobytes() == y.q.tobytes()


@pytest.mark.parametrize("seed", [0, 4])
def test_3b_pbrs_one_move_target_has_pbrs_shaping(seed):
    """One move from S with the map known: 3b and 3b_pbrs take the same action and record the
    same reward; 3b_pbrs' Q moved by α·F more, F = γ^n·q·Φ(s') − q·Φ(s)."""
    sh = default_shared(max_steps=1, prior="full")
    b3 = train_agents(TINY, [default_spec(seed=seed, level="3b", q=40.0, tau=5.0, episodes=1)], sh)[0]
    bp = train_agents(TINY, [default_spec(seed=seed, level="3b_pbrs", q=40.0, tau=5.0, episodes=1)], sh)[0]
    assert b3.records.tobytes() == bp.records.tobytes()
    (s, a), = np.argwhere(b3.q != bp.q).tolist()
    sa = s * 9 + a
    s2 = TINY.next_state[sa]
    disc = 0.9 ** max(int(TINY.n_steps[sa]), 1)
    shaping = disc * 40.0 * TINY.phi[s2 % TINY.n_pos] - 40.0 * TINY.phi[s % TINY.n_pos]
    assert bp.q[s, a] - b3.q[s, a] == pytest.approx(0.1 * shaping, rel=1e-9)
    assert bp.records[0, COLUMN["reward"]] == TINY.reward(0.9)[sa]  # the environment's reward


def test_variants_preset_runs_the_three_variants_over_table_7_2s_grid():
    from hydra import compose, initialize_config_module

    from apfcli.run.config import register_configs, validate

    exp = yaml.safe_load((ROOT / "conf/experiment/table7_2_variants.yaml").read_text())
    t72 = yaml.safe_load((ROOT / "conf/experiment/table7_2.yaml").read_text())
    params = exp["hydra"]["sweeper"]["params"]
    assert params["tau"] == t72["hydra"]["sweeper"]["params"]["tau"]
    assert params["q"] == t72["hydra"]["sweeper"]["params"]["q"]
    register_configs()
    got = {}
    with initialize_config_module(config_module="apfcli.conf", version_base="1.3"):
        for v in params["+variant"].split(","):
            cfg = compose(config_name="config",
                          overrides=["+experiment=table7_2_variants", f"+variant={v}", "tau=1", "q=0"])
            validate(cfg)
            got[v] = (str(cfg.level.name), cfg.level.pnet_boost, cfg.tau, cfg.q, cfg.setup.name)
    assert got == {"L3s": ("3s", 0.0, 1.0, 0.0, "1"), "L3b_boost": ("3b", 0.01, 1.0, 0.0, "1"),
                   "L3b_pbrs": ("3b_pbrs", 0.0, 1.0, 0.0, "1")}
