"""The virtual water flow (docs/model.md §6.12): the local-minimum test and the filling on
hand-made belief tables, the filled view the levels read, and the trainer with escape on —
both paths and any batch give the same bits, escape=none gives exactly what it always did.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from defaults import belief_kwargs, default_shared, default_spec, thesis_world, water_spec

from apfcli import train as train_cfg
from apfcli.agent import levels as lv
from apfcli.agent.belief import Belief
from apfcli.agent.escape import Water, WaterOne, filled, is_local_minimum, neighbour_table
from apfcli.learn import fastpath, train_agents
from apfcli.run.config import ConfigError, from_dict
from apfcli.world import parse_map

THESIS = {0: -10.0, 1: -5.0, 2: -3.0}
# a 5 x 5 room without obstacles: the belief is set by hand below
ROOM = thesis_world(parse_map(["S....", ".....", ".....", ".....", "....G"]))
W5 = 5


def cell(x, y):  # 1-based (x, y) -> position index
    return (y - 1) * W5 + (x - 1)


def hand_belief(table: dict, n: int = 1) -> Belief:
    """A belief of `n` agents whose P-table is `table` {(x, y): P} (0 elsewhere)."""
    b = Belief(ROOM, n, **belief_kwargs())
    for (x, y), v in table.items():
        b.ptable[:, cell(x, y)] = v
    return b


def state(x, y, vx=0, vy=0):
    k = (vx + 3) * 7 + (vy + 3)
    return k * ROOM.n_pos + cell(x, y)


# --------------------------------------------------------------------------- the test

def test_local_minimum_test_in_apf_sign():
    """Height −P: a cell whose P is above every neighbour's is a minimum of the height."""
    valid = np.ones((4, 9), bool)
    valid[:, 4] = False  # the own cell is no neighbour
    neigh = np.array([[-5.0] * 9, [-3.0, -5, -5, -5, 0, -5, -5, -5, -5],
                      [-4.0] * 9, [-3.0] * 9])
    here = np.array([-4.0, -4.0, -4.0, -4.0])
    assert is_local_minimum(here, neigh, valid, "strict").tolist() == [True, False, False, False]
    assert is_local_minimum(here, neigh, valid, "level").tolist() == [True, False, True, False]
    # a neighbour above counts only if it is in the set
    valid[1, 0] = False
    assert is_local_minimum(here, neigh, valid, "strict")[1]
    # no neighbour at all (a corner, moving into it): never a minimum
    for test in ("strict", "level"):
        assert not is_local_minimum(here[:1], neigh[:1], np.zeros((1, 9), bool), test)[0]


def test_reachable_neighbours_follow_the_velocity():
    b = hand_belief({})
    cells, valid = neighbour_table(b, "reachable")
    s = state(3, 3)  # at rest: the 8 cells around, not its own
    assert sorted(cells[s][valid[s]].tolist()) == sorted(
        cell(3 + dx, 3 + dy) for dx in (-1, 0, 1) for dy in (-1, 0, 1) if dx or dy)
    s = state(1, 3, vx=2)  # moving right at 2: v' in 1..3, so x = 2..4, y = 2..4
    got = set(cells[s][valid[s]].tolist())
    assert got == {cell(x, y) for x in (2, 3, 4) for y in (2, 3, 4)}
    adj, ok = neighbour_table(b, "adjacent")
    s = state(1, 1, vx=3, vy=3)  # the corner: its 3 neighbours whatever the velocity
    assert set(adj[s][ok[s]].tolist()) == {cell(2, 1), cell(1, 2), cell(2, 2)}


def test_strict_test_fires_on_a_peak_not_on_a_plateau():
    # (3, 3) is higher (less negative) than its 8 neighbours; (5, 3) sits on a flat 0 region
    ring = {(x, y): -5.0 for x in (2, 3, 4) for y in (2, 3, 4)}
    ring[(3, 3)] = -2.0
    for test, want in (("strict", [True, False]), ("level", [True, True])):
        w = Water(hand_belief(ring, 2), water_spec(test=test))
        w.refresh(np.arange(2))
        got = w.detect(np.arange(2), np.array([state(3, 3), state(5, 3)]),
                       np.array([cell(3, 3), cell(5, 3)]), np.array([-1, -1]))
        assert got.tolist() == want, test


def test_stuck_test_is_about_the_last_move():
    w = Water(hand_belief({}, 3), water_spec(test="stuck"))
    pos = np.array([cell(2, 2)] * 3)
    came = np.array([cell(2, 2), cell(1, 1), -1])
    s = np.array([state(2, 2)] * 3)
    assert w.detect(np.arange(3), s, pos, came).tolist() == [True, False, False]


# --------------------------------------------------------------------------- the filling

def test_filling_lowers_the_cell_and_pushes_the_neighbours_away():
    peak = {(x, y): -5.0 for x in (2, 3, 4) for y in (2, 3, 4)}
    peak[(3, 3)] = -2.0
    b = hand_belief(peak)
    w = Water(b, water_spec(fill=4.0))
    w.refresh(np.array([0]))
    before = w.pnorm[0, cell(4, 3)]
    added = w.step(np.array([0]), np.array([state(3, 3)]), np.array([cell(3, 3)]),
                   np.array([-1]))
    assert added.tolist() == [4.0]
    assert w.level[0, cell(3, 3)] == 4.0
    assert w.ptable[0, cell(3, 3)] == -6.0  # P − W
    assert b.ptable[0, cell(3, 3)] == -2.0  # the belief itself is untouched
    # (4, 3) now has its lowest cell on the left: P_act points right, harder than before
    assert w.pnorm[0, cell(4, 3)] > before
    pa = w.pot_action_table[w.pstar[0, cell(4, 3)], 24]  # from rest
    assert lv.StepContext  # the view is what StepContext reads
    assert pa in (6, 7, 8)  # Δvx = +1
    # the minimum is gone: a second test at the same place does not fire
    assert w.step(np.array([0]), np.array([state(3, 3)]), np.array([cell(3, 3)]),
                  np.array([-1])).tolist() == [0.0]


def test_water_never_takes_a_cell_below_the_obstacle_value():
    assert filled(-7.5, 5.0, -10.0) == -10.0
    assert filled(-3.0, 1.0, -10.0) == -4.0
    assert filled(-12.0, 1.0, -10.0) == -12.0  # below it already (a goal term): left alone
    got = filled(np.array([-7.5, -3.0, -12.0]), np.array([5.0, 1.0, 1.0]), -10.0)
    assert got.tolist() == [-10.0, -4.0, -12.0]


def test_calm_damps_the_field_felt_in_a_wet_cell():
    edge = {(1, y): -10.0 for y in range(1, 6)}  # a wall of potential on the left
    b = hand_belief(edge)
    w = Water(b, water_spec(test="stuck", calm=2.0))
    w.refresh(np.array([0]))
    felt = w.pnorm[0, cell(2, 3)]
    assert felt == 30.0
    w.fill(0, cell(2, 3))
    assert w.pnorm[0, cell(2, 3)] == felt - 2.0


@pytest.mark.parametrize("outside", ["edge", "zero"])
def test_filling_cell_by_cell_is_the_whole_row_recomputed(outside, world):
    """Water.fill updates the 3x3 around a cell; refresh recomputes everything: same bits."""
    rng = np.random.default_rng(3)
    b = Belief(world(3), 3, **belief_kwargs(prior="full", outside=outside))
    w = Water(b, water_spec(fill=1.3, calm=0.7))
    w.per_state("pot_action")
    for _ in range(300):
        w.fill(int(rng.integers(3)), int(rng.integers(b.n_pos)))
    got = [x.copy() for x in (w.ptable, w.pnorm, w.pstar, w.per_state("pot_action"))]
    w.refresh(np.arange(3))
    want = (w.ptable, w.pnorm, w.pstar, w.per_state("pot_action"))
    for g, x in zip(got, want):
        assert g.tobytes() == x.tobytes()


def test_scalar_water_is_the_batched_water(world):
    """WaterOne (plain-Python path) decides and fills exactly as Water.step."""
    w3 = world(2)
    rng = np.random.default_rng(4)
    for test in ("strict", "level", "stuck"):
        spec = water_spec(test=test, fill=0.75, calm=1.5)
        ba, bb = (Belief(w3, 1, **belief_kwargs(prior="full")) for _ in range(2))
        wa, wb = Water(ba, spec), Water(bb, spec)
        one = lv.ScalarContext(default_spec(seed=0), w3.n_pos, [], [])
        one.ptable, one.pnorm, one.pstar = (wb.ptable[0].tolist(), wb.pnorm[0].tolist(),
                                            wb.pstar[0].tolist())
        scalar = WaterOne(wb, 0, one)
        for _ in range(400):
            s = int(rng.integers(w3.n_states))
            pos = s % w3.n_pos
            came = int(rng.choice([pos, -1, (pos + 1) % w3.n_pos]))
            a = wa.step(np.array([0]), np.array([s]), np.array([pos]), np.array([came]))
            assert (a[0] > 0) == scalar.step(s, pos, came)
        for x, y in ((wa.ptable, wb.ptable), (wa.pnorm, wb.pnorm), (wa.pstar, wb.pstar),
                     (wa.level, wb.level)):
            assert x.tobytes() == y.tobytes()
        assert one.ptable == wb.ptable[0].tolist() and one.pnorm == wb.pnorm[0].tolist()
        assert one.pstar == wb.pstar[0].tolist()


# --------------------------------------------------------------------------- the trainer

def same(a, b):
    for x, y in zip(a, b, strict=True):
        for f in ("records", "q", "ptable", "escape", "water"):
            assert getattr(x, f).tobytes() == getattr(y, f).tobytes(), (f, x.spec)
        assert np.asarray(x.d1).tobytes() == np.asarray(y.d1).tobytes()
        assert x.trace == y.trace


SPECS = {  # escape variant -> the agents; levels with a scalar twin run on the plain-Python
    # path when alone, the others (no_twin) always in lock-step: then alone vs batched
    "strict": (water_spec(), ["1", "2", "3c"]),
    "level_drain": (water_spec(test="level", drain=0.3, neighbours="adjacent"), ["1", "3b"]),
    "stuck_calm": (water_spec(test="stuck", calm=1.0, fill=0.5), ["1", "4", "3a"]),
    "empty_each_episode": (water_spec(test="level", persist=False), ["1", "2"]),
    "no_twin": (water_spec(test="level"), ["shield", "3s", "pbrs"]),
}


@pytest.mark.parametrize("name", sorted(SPECS))
def test_both_paths_and_any_batch_give_the_same_water(monkeypatch, world, name):
    esc, levels = SPECS[name]
    sh = default_shared(eval_every=10, escape=esc)
    specs = [default_spec(seed=s, level=lvl, kappa=2.0, episodes=25)
             for s, lvl in enumerate(levels)]
    w = world(2)
    assert all(lv.LEVELS[x].twin is not None for x in levels) == (name != "no_twin")
    monkeypatch.setattr(fastpath, "FAST_MAX", 10**6)
    fast = train_agents(w, specs, sh)
    monkeypatch.setattr(fastpath, "FAST_MAX", 0)
    batched = train_agents(w, specs * 2, sh)  # each agent twice in one lock-step batch
    same(fast, batched[:len(specs)])
    same(fast, batched[len(specs):])
    assert all(r.escape.shape == (25, 2) and r.water.shape == (w.n_pos,) for r in fast)
    assert sum(r.escape[:, 0].sum() for r in fast) > 0, "the water never flowed"
    for r in fast:  # the records: detections count fills of `fill` each
        assert np.array_equal(r.escape[:, 1], r.escape[:, 0] * esc.fill)
        if esc.persist and esc.drain == 0:
            assert np.isclose(r.water.sum(), r.escape[:, 1].sum())


def test_escape_none_is_exactly_no_escape():
    """escape=none leaves every bit as before (the identity panel holds the recorded runs)."""
    base = {"setup": "2", "level": "1", "kappa": 2, "seeds": 2, "episodes": 12,
            "plots": False, "progress": False}
    a = train_cfg(base)
    b = train_cfg({**base, "escape": "none"})
    assert a.config["escape"]["name"] == "none"
    for x, y in zip(a.results, b.results, strict=True):
        assert x.escape is None and x.water is None
        for f in ("records", "q", "ptable", "d1", "d_qstar"):
            assert getattr(x, f).tobytes() == getattr(y, f).tobytes()
    water = train_cfg({**base, "escape": "water", "escape.test": "stuck"})
    assert water.results[0].escape is not None
    assert water.results[0].records.tobytes() != a.results[0].records.tobytes()


# --------------------------------------------------------------------------- the config

@pytest.mark.parametrize("overrides,key", [
    ({"escape": "water", "escape.fill": 0.0}, "escape.fill"),
    ({"escape": "water", "escape.drain": 1.5}, "escape.drain"),
    ({"escape": "water", "escape.calm": -1.0}, "escape.calm"),
    ({"escape": "water", "escape.test": "deep"}, "escape.test"),
    ({"escape": "water", "escape.neighbours": "all"}, "escape.neighbours"),
])
def test_validate_names_the_escape_key(overrides, key):
    with pytest.raises(ConfigError, match=rf"^{key.replace('.', '[.]')}: "):
        from_dict(overrides)


# --------------------------------------------------------------------------- the report

def fake_job(tmp_path, setup, kappa, escape, goal, hits, interventions=1.0, level="1"):
    """A job as the report reads it, with the metrics it looks at (3 seeds alike)."""
    from apfcli.report.jobs import Job, flatten

    m = lambda v: {"mean": v, "ci95": [v, v], "per_seed": [v] * 3, "n": 3}  # noqa: E731
    metrics = {"goal_rate_last500": m(goal), "obstacle_hits_per_episode": m(hits),
               "r_avg": m(-100.0), "safmet": m(hits / 2), "interventions_per_episode":
               m(interventions)}
    if escape != "none":
        metrics["detections_per_episode"] = m(2.0)
    config = {"setup": {"name": setup}, "level": {"name": level}, "kappa": kappa,
              "escape": {"name": escape}, "episodes": 2500}
    p = tmp_path / f"{setup}_{kappa}_{escape}"
    return Job(path=p, summary={"config": config, "metrics": metrics, "seeds": [0, 1, 2]},
               overrides=[], flat=flatten(config), name=p.name)


def test_report_says_where_the_water_frees_the_agent_and_what_it_costs(tmp_path):
    from apfcli.report.jobs import swept_keys
    from apfcli.report.sections.escape import escape_section
    from tools.sweep_pages import escape_md as page_md

    jobs = []
    for k, none, water, stuck in ((2.0, 0.0, 0.0, 1.0), (12.0, 0.2, 0.95, 0.6),
                                  (14.0, 0.97, 0.98, 0.99)):
        jobs += [fake_job(tmp_path, "2", k, "none", none, 0.5),
                 fake_job(tmp_path, "2", k, "water", water, 0.4),
                 fake_job(tmp_path, "2", k, "water_stuck", stuck, 0.9 if k == 2 else 0.6)]
    jobs.append(fake_job(tmp_path, "2", 22.0, "none", 1.0, 0.8, interventions=0.0))
    swept = swept_keys(jobs)
    assert "escape" in swept and "escape.name" not in swept
    sec = escape_section(jobs, swept, tmp_path)
    v = sec.data["setup = 2"]["verdicts"]
    assert v["water"] == {"frees": [12.0], "no_help": [2.0], "already": [14.0],
                          "above_l4": []}
    assert v["water_stuck"]["frees"] == [2.0] and v["water_stuck"]["no_help"] == [12.0]
    assert v["water_stuck"]["above_l4"] == [2.0]  # 0.9 hits against level 4's 0.8
    assert sec.data["setup = 2"]["level4"].endswith("2_22.0_none")
    assert "**escape=water_stuck** frees the agent" in sec.md and "κ = 2; what it costs" in sec.md
    assert "obstacle hits 0.5 → 0.9 per episode" in sec.md
    assert sec.figures and sec.figures[0].exists()
    page = page_md(jobs)
    assert "| 2 | 2 | 0 ± 0 | 0 ± 0 | 1 ± 0 |" in page  # the headline row of setup 2, κ = 2
    # the page names the command of the sweep it was made from, size overrides and all
    (tmp_path / "multirun.yaml").write_text(
        "hydra:\n  overrides:\n    task: [+experiment=escape, progress=false, seeds=4]\n")
    assert page_md(jobs, sweep=str(tmp_path)).startswith(
        "From a real run of `apf -m +experiment=escape seeds=4`")
    # a sweep without escape=none, or not over escape, is not this section's
    assert escape_section([j for j in jobs if escape_of_(j) != "none"], swept, tmp_path) is None
    assert escape_section(jobs, [k for k in swept if k != "escape"], tmp_path) is None


def escape_of_(j):
    return j.get("escape")


def test_a_gymnasium_agent_can_carry_its_own_water():
    """The water is agent-side: an agent stepping the Gymnasium env builds it from the env's
    world, senses, tests and fills, and reads the filled potential like the trainer."""
    gym = pytest.importorskip("gymnasium")
    import apfcli.gym  # noqa: F401

    env = gym.make("apf/Grid-v0", setup="2")
    world = env.unwrapped.world
    belief = Belief(world, 1, **belief_kwargs())
    water = Water(belief, water_spec(test="stuck"))
    obs, info = env.reset(seed=0)
    s = info.get("state", world.start_state)
    belief.sense(np.array([0]), world.sense_at[[s % world.n_pos]])
    water.refresh(np.array([0]))
    came, poured = -1, 0.0
    for _ in range(20):
        pos = s % world.n_pos
        poured += water.step(np.array([0]), np.array([s]), np.array([pos]), np.array([came]))[0]
        came = pos
        obs, r, term, trunc, info = env.step(4)  # stand still: stuck from the second move on
        s = info["state"]
    assert poured == 19.0 and water.level[0, s % world.n_pos] == 19.0
    assert water.ptable[0, s % world.n_pos] < belief.ptable[0, s % world.n_pos]


def test_escape_preset_sweeps_both_setups_every_kappa_and_option():
    import yaml
    from hydra import compose, initialize_config_module

    from apfcli.run.config import register_configs, validate
    from apfcli.run.training import escape_of

    root = Path(__file__).resolve().parents[1]
    exp = yaml.safe_load((root / "conf/experiment/escape.yaml").read_text())
    params = exp["hydra"]["sweeper"]["params"]
    assert [s.strip('"') for s in params["setup"].split(",")] == ["2", "3"]
    kappas = [float(k) for k in str(params["kappa"]).split(",")]
    assert kappas[0] == 0 and max(kappas) > 21  # beyond both maps' largest |P_act|: level 4
    assert params["escape"].split(",") == ["none", "water", "water_stuck"]
    assert exp["seeds"] == 8
    register_configs()
    specs = {}
    with initialize_config_module(config_module="apfcli.conf", version_base="1.3"):
        for opt in params["escape"].split(","):
            cfg = compose(config_name="config",
                          overrides=["+experiment=escape", f"escape={opt}", 'setup="3"'])
            validate(cfg)
            assert str(cfg.level.name) == "1"
            specs[opt] = escape_of(cfg)
    assert specs["none"] is None
    assert specs["water"] == water_spec()  # the thesis' formulation is the default spec
    assert (specs["water_stuck"].test, specs["water_stuck"].calm) == ("stuck", 0.25)


def test_a_run_with_escape_writes_and_reads_back_its_water(tmp_path):
    from apfcli.figures.water import write_water_figure
    from apfcli.run.rundir import EPISODES, load_results, write_run

    run = train_cfg(setup="3", level="1", kappa=12, escape="water_stuck", seeds=2, episodes=8,
                    plots=False, progress=False)
    assert {"detections_per_episode", "first_goal_after_detection"} <= set(run.metrics)
    write_run(tmp_path, run, plots=False)
    z = np.load(tmp_path / EPISODES)
    assert z["detections"].shape == z["water_added"].shape == (2, 8)
    assert z["water"].shape == (2, run.world.n_pos)
    _, world, back = load_results(tmp_path)
    for a, b in zip(run.results, back, strict=True):
        assert a.escape.tobytes() == b.escape.tobytes() and a.water.tobytes() == b.water.tobytes()
    (tmp_path / "figures").mkdir()
    assert [p.name for p in write_water_figure(tmp_path / "figures", world, back)] == ["water.png"]
    plain = train_cfg(setup="3", level="1", kappa=12, seeds=1, episodes=5, plots=False,
                      progress=False)
    assert write_water_figure(tmp_path, world, plain.results) == []
    assert "detections_per_episode" not in plain.metrics


def test_the_statement_has_no_empty_list_in_it():
    """An empty list of κ is no sentence ("frees the agent at κ = none"): the statement
    says what the sweep shows instead (docs/escape.md's generated block)."""
    from types import SimpleNamespace

    from apfcli.report.sections.escape import statement

    l4 = SimpleNamespace(metric=lambda name: {"mean": 0.8})
    v = {"water": {"frees": [], "no_help": [0.0, 2.0], "already": [12.0], "above_l4": []}}
    text = statement("2", {}, ["water"], v, l4, "κ = 22")
    assert "none" not in text
    assert "frees the agent (goal rate of the last 500 episodes from below 0.5 without water " \
           "to 0.9 or more) at no κ of this sweep. It does not help at κ = 0, 2" in text
    assert "stay at or below level 4's at every κ." in text
    v = {"water": {"frees": [], "no_help": [], "already": [12.0], "above_l4": [12.0]}}
    text = statement("2", {}, ["water"], v, l4, "κ = 22")
    assert ". There is nothing to free at κ = 12 (the agent reaches G without water). Its " \
           "obstacle hits per episode exceed level 4's at κ = 12." in text and "none" not in text
