"""The training pool (apfcli/learn/pool.py; docs/model.md §10): an agent's results are those
it gets alone, whatever the pool's width, its neighbours and the queue's order; slots are
refilled as agents finish; results are handed on as they come; the width fits the memory."""
from __future__ import annotations

import functools

import numpy as np
import pytest
import yaml
from conftest import ROOT, load_world
from defaults import default_shared, default_spec, thesis_world, water_spec

from apfcli.learn import pool as P
from apfcli.learn import train_agents
from apfcli.world.families import Family, sample_many
from apfcli.world.maps import parse_map

SOFT = {"tau": 5.0, "q": 40.0}


@functools.cache
def family_world():
    fam = Family.of(yaml.safe_load((ROOT / "conf" / "mapfamily" / "setup1.yaml").read_text()))
    return thesis_world(parse_map(list(sample_many(fam, 1, first_seed=3)[0].rows)))


@functools.cache
def mix() -> tuple:
    """Agents of every kind: levels, the three setups and a family map, different Shared."""
    w1, w2, w3, wf = load_world(1), load_world(2), load_world(3), family_world()
    plain, short = default_shared(), default_shared(max_steps=40, eval_every=20)
    rand = default_shared(random_episodes=30, region=(1, 1, 6, 6), eval_every=25)
    full, zero = default_shared(prior="full"), default_shared(outside="zero", eval_every=30)
    esc = default_shared(escape=water_spec(), eval_every=20)
    rows = [
        (w1, default_spec(seed=0, level="1", episodes=80), plain),
        (w2, default_spec(seed=1, level="1", kappa=5.0, episodes=60), short),
        (w3, default_spec(seed=2, level="2", q=20.0, episodes=80), rand),
        (wf, default_spec(seed=3, level="3b", episodes=70, **SOFT), plain),
        (w1, default_spec(seed=4, level="3c", episodes=60, **SOFT), short),
        (w2, default_spec(seed=5, level="4", episodes=70, gamma=0.8, alpha=0.3), full),
        (w3, default_spec(seed=6, level="shield", episodes=60), zero),
        (w1, default_spec(seed=7, level="pbrs", q=40.0, episodes=60), plain),
        (wf, default_spec(seed=8, level="3s", episodes=60, **SOFT), rand),
        (w1, default_spec(seed=9, level="3a", episodes=80, **SOFT,
                       epsilon={"kind": "constant", "value": 0.1}), zero),
        (w2, default_spec(seed=10, level="4", q=40.0, episodes=60, q_init="potential"), full),
        (w3, default_spec(seed=11, level="3b", episodes=70, pnet_boost=0.01, **SOFT), short),
        (w1, default_spec(seed=12, level="1", episodes=60), esc),
        (w2, default_spec(seed=13, level="shield", episodes=60), esc),
    ]
    return tuple(P.PoolAgent(i, w, a, sh) for i, (w, a, sh) in enumerate(rows))


@functools.cache
def alone() -> dict:
    return {a.key: train_agents(a.world, [a.spec], a.shared)[0] for a in mix()}


def same(r, ref) -> bool:
    arrays = ("records", "q", "d1", "d_qstar", "ptable", "escape", "water")
    for name in arrays:
        x, y = getattr(r, name), getattr(ref, name)
        if (x is None) != (y is None):
            return False
        if x is not None and (x.dtype != y.dtype or x.shape != y.shape
                              or x.tobytes() != y.tobytes()):
            return False
    return r.trace == ref.trace and r.spec == ref.spec and r.max_steps == ref.max_steps


def run(agents, **kw):
    got, order = {}, []

    def on_result(key, r):
        assert key not in got
        got[key] = r
        order.append(key)
    P.train_pool(agents, on_result=on_result, **kw)
    return got, order


@functools.cache
def pooled(width: int, reverse: bool):
    """The whole mix in one call of train_pool: (results, their order, stats, progress,
    how many agents had entered a slot at each result)."""
    agents = list(mix())[::-1] if reverse else list(mix())
    stats, seen, entered = P.PoolStats(), [], []
    got, order = {}, []

    def on_result(key, r):
        got[key] = r
        order.append(key)
        entered.append(stats.loaded)
    P.train_pool(agents, on_result=on_result, width=width, stats=stats,
                 progress=lambda *x: seen.append(x))
    return got, order, stats, seen, entered


@pytest.mark.parametrize("width", [1, 3, 7, 64])
@pytest.mark.parametrize("reverse", [False, True])
def test_every_agent_gets_the_bits_it_gets_alone(width, reverse):
    got = pooled(width, reverse)[0]
    ref = alone()
    assert sorted(got) == sorted(ref)
    bad = [k for k in ref if not same(got[k], ref[k])]
    assert bad == []


def test_slots_are_refilled_and_results_come_as_agents_finish():
    got, order, stats, _, entered = pooled(3, False)
    n = len(mix())
    # the mix is two pools: twelve agents, and the two with escape (partitioned)
    assert stats.width == [3, 2] and stats.loaded == n
    # every refill before the queue ran dry left all three slots busy
    assert len(stats.refills) >= n - 2 - 3 - 1 and set(stats.refills) == {3}
    assert entered[0] < n  # the first result came while agents still waited
    assert stats.occupancy > 2.3  # mean busy slots (of 3, then 2), the tails included
    assert order != sorted(order)  # by finishing time, not by input order


def test_the_queue_holds_the_longest_agents_first():
    _, order, _, _, _ = pooled(1, False)
    agents = {a.key: a for a in mix()}
    costs = [P.expected_moves(agents[k]) for k in order if agents[k].shared.escape is None]
    assert costs == sorted(costs, reverse=True)


def test_progress_counts_agent_moves_up_to_the_total():
    got, _, _, seen, _ = pooled(3, False)
    moves = sum(float(r.records[:, 2].sum()) for r in got.values())
    assert len(seen) > 3 and seen[-1] == (moves, moves)
    done = [d for d, _ in seen]
    assert done == sorted(done) and all(t > 0 for _, t in seen)


def test_should_stop_interrupts_and_keeps_what_was_handed_on():
    agents = [a for a in mix() if a.shared.escape is None]
    got = {}

    def on_result(key, r):
        got[key] = r
    with pytest.raises(KeyboardInterrupt):
        P.train_pool(agents, on_result=on_result, width=2, should_stop=lambda: len(got) >= 3)
    assert 3 <= len(got) < len(agents)
    assert all(same(r, alone()[k]) for k, r in got.items())


def test_the_width_fits_the_memory_budget():
    agents = [a for a in mix() if a.shared.escape is None]
    fixed = P.fixed_bytes(agents)
    one = P.slot_bytes(agents, 3)
    assert P.pool_width(agents, budget_bytes=fixed + 3.5 * one) == 3
    assert P.pool_width(agents, budget_bytes=1.0) == 1
    assert P.pool_width(agents, budget_bytes=2**50) == len(agents)
    many = agents * 200
    assert P.pool_width(many, budget_bytes=2**50) == P.WIDTH_MAX
    assert 1 <= P.pool_width(many) <= P.WIDTH_MAX


def test_a_few_agents_take_the_plain_python_path_with_the_same_bits():
    agents = [a for a in mix() if a.spec.level in ("1", "3b") and a.shared.escape is None]
    stats = P.PoolStats()
    got, _ = run(agents, stats=stats)
    assert stats.loaded == 0  # none entered a lock-step slot
    assert all(same(got[k], alone()[k]) for k in got)


def test_maps_of_another_size_train_in_a_pool_of_their_own():
    small = thesis_world(parse_map(["S...", ".#..", "...G"]))
    agents = [P.PoolAgent("big", load_world(1), default_spec(seed=0, level="shield", episodes=40),
                          default_shared()),
              P.PoolAgent("small", small, default_spec(seed=0, level="shield", episodes=40),
                          default_shared())]
    stats = P.PoolStats()
    got, _ = run(agents, stats=stats)
    assert stats.width == [1, 1]
    for a in agents:
        assert same(got[a.key], train_agents(a.world, [a.spec], a.shared)[0])
    assert np.array_equal(got["small"].q.shape, (small.n_states, 9))


def test_the_stacked_tables_free_and_reuse_a_map_no_slot_uses():
    from apfcli.learn.batch import Tables

    w1, w2, w3 = load_world(1), load_world(2), load_world(3)
    t = Tables(words=1)
    a, b = t.take(w1, 0.9), t.take(w2, 0.9)
    assert t.take(w1, 0.9) == a and a != b and t.blocks == 2
    c = t.take(w3, 0.8)
    assert t.blocks == 4  # grown by doubling
    t.release(a)
    assert (id(w1), 0.9) in t.of  # one user left
    t.release(a)
    assert (id(w1), 0.9) not in t.of
    assert t.take(w2, 0.5) == a and t.blocks == 4  # the freed block, refilled
    SA = len(w2.next_state)
    assert np.array_equal(t.NS[a:a + SA, 0], w2.next_state)
    assert np.array_equal(t.NS[c:c + SA, 0], w3.next_state)


def test_units_in_blocks_finish_block_by_block_in_their_order():
    """Feed(blocks=True): the units, in their order, cut into blocks of about three widths
    of agents; the pool trains block after block, so the first units finish first (one
    longest-first queue would finish the longest, last unit first), with the bits of
    agents trained alone."""
    from apfcli.run.feed import Feed, in_blocks

    w = load_world(2)
    agents = [P.PoolAgent((u, s), w, default_spec(seed=s, level="1", episodes=10 * (u + 1)),
                          default_shared()) for u in range(6) for s in range(2)]
    units = {u: [(u, s) for s in range(2)] for u in range(6)}
    blocks = {a.key: a.block for a in in_blocks(agents, units, 1)}
    per_unit = [blocks[(u, 0)] for u in units]
    assert per_unit == sorted(per_unit) and per_unit[-1] >= 2, per_unit
    for blocked in (False, True):
        done: list = []
        got: dict = {}

        def on_unit(u, res, done=done, got=got):
            done.append(u)
            got.update(res)
        feed = Feed(agents, units, blocks=blocked)
        feed.run(on_unit, width=1)
        assert feed.moves_trained == sum(int(r.records[:, 2].sum()) for r in got.values())
        assert f"{feed.moves_trained:,} agent-moves" in feed.rate() and feed.seconds > 0
        if blocked:  # one slot: strictly block by block
            assert [per_unit[u] for u in done] == per_unit, done
        else:
            assert done[0] == 5, done  # the longest unit first
        for a in agents:
            assert same(got[a.key], train_agents(a.world, [a.spec], a.shared)[0])


def test_softmax_levels_sampled_together_keep_the_bits_they_get_alone():
    """Two softmax levels and a greedy one side by side, wide enough that their rows are
    sampled in one call (lockstep._choose) on the actions-major path: each agent as alone."""
    w = load_world(2)
    agents = [P.PoolAgent((lv, k), w, default_spec(seed=k, level=lv, episodes=12, **(
        SOFT if lv != "1" else {})), default_shared(max_steps=30))
        for lv, n in (("3b", 20), ("3c", 20), ("1", 10)) for k in range(n)]
    got: dict = {}
    stats = P.PoolStats()
    P.train_pool(agents, on_result=got.__setitem__, width=64, stats=stats)
    assert stats.width == [50]
    for a in agents:
        assert same(got[a.key], train_agents(a.world, [a.spec], a.shared)[0]), a.key


def test_a_stopped_remote_feed_still_hands_on_every_unit_the_pool_had_sent():
    """A sweep of a reproduction told to stop (the reproduction was interrupted) writes
    every job whose results had reached it, also those still queued behind the first."""
    import pytest

    from apfcli.run.feed import RemoteFeed

    feed = RemoteFeed(("unused", b""), [], {0: ["a"], 1: ["b"], 2: ["c"]}, {})
    for u, k in ((0, "a"), (1, "b")):
        feed.queue.put(("unit", u, {k: u}))
    got: list = []
    with pytest.raises(KeyboardInterrupt):
        feed.wait(lambda u, res: got.append((u, res)), should_stop=lambda: True, every_s=0.01)
    assert got == [(0, {"a": 0}), (1, {"b": 1})] and feed.pending() == [2]
