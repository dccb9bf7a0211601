"""Same bits through every entry point that feeds the training pool (docs/model.md §10).

A config trained alone (`apfcli.train`) gives the same bytes — per-episode records, d1,
d(Q, Q*), the final P-tables and greedy traces (episodes.npz), and Q where a Run is in
memory — as the same config trained inside a batched sweep's pool, inside a reproduction's
pool (several presets' sweeps fed by one pool) and inside a robustness study's pool (every
config × seed × map), with pool processes dealing the queue. Bytes, not metrics.
"""
from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import yaml
from defaults import default_shared, default_spec
from omegaconf import OmegaConf

from apfcli.learn.pool import PoolAgent
from apfcli.run import training as apfrun
from apfcli.run.feed import Feed
from apfcli.run.rundir import episodes_arrays

ROOT = Path(__file__).resolve().parents[1]
APF = str(Path(sys.executable).with_name("apf"))
ENV = {k: v for k, v in os.environ.items() if k not in ("HYDRA_FULL_ERROR", "APF_NO_PREFLIGHT")}
TINY = ["episodes=30", "seeds=2", "plots=false"]


def alone(job_dir: Path):
    """The job's config (its .hydra/config.yaml) trained alone, in this process."""
    return apfrun.train_config(OmegaConf.load(job_dir / ".hydra" / "config.yaml"))


def assert_job_is_alone(job_dir: Path) -> None:
    want = episodes_arrays(alone(job_dir))
    with np.load(job_dir / "episodes.npz") as got:
        assert sorted(got.files) == sorted(want), job_dir
        for k in want:
            assert got[k].dtype == want[k].dtype and got[k].tobytes() == want[k].tobytes(), (job_dir, k)


def job_dirs(sweep: Path) -> list[Path]:
    return sorted(p for p in sweep.iterdir() if (p / ".hydra").is_dir())


def assert_same_agent(a, b) -> None:
    for name in ("records", "d1", "q", "ptable", "d_qstar"):
        x, y = getattr(a, name), getattr(b, name)
        assert x.dtype == y.dtype and x.shape == y.shape and x.tobytes() == y.tobytes(), name
    assert a.trace == b.trace


def test_a_pool_of_mixed_worlds_levels_and_lengths_gives_each_agent_its_alone_bits():
    """The pool itself (two pool processes): Q, records, d1 of each agent as alone."""
    cfgs = [apfrun.from_dict({"setup": s, "level": lv, "episodes": e, "seeds": 2, "kappa": 5})
            for s, lv, e in (("2", "1", 40), ("3", "3b", 25), ("2", "4", 60))]
    agents, want = [], {}
    for i, c in enumerate(cfgs):
        world = apfrun.world_from_config(c)
        alone_run = apfrun.train_config(c)
        for k, (spec, r) in enumerate(zip(apfrun.agent_specs(c), alone_run.results)):
            agents.append(PoolAgent((i, k), world, spec, apfrun.shared_of(c)))
            want[(i, k)] = r
    for workers in (1, 2):
        got: dict = {}
        Feed(agents, {i: [(i, k) for k in range(2)] for i in range(len(cfgs))}).run(
            lambda u, res, got=got: got.update(res), workers=workers)
        assert sorted(got) == sorted(want)
        for key, r in want.items():
            assert_same_agent(got[key], r)


def test_a_batched_sweep_of_mixed_worlds_writes_the_alone_bits(tmp_path):
    sweep = tmp_path / "sweep"
    p = subprocess.run([APF, "-m", "hydra/launcher=batched", "hydra.launcher.n_jobs=2",
                        "setup=2,3", "level=1,3b", *TINY, f"hydra.sweep.dir={sweep}"],
                       cwd=tmp_path, env=ENV, capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    assert re.search(r"pool: [\d,]+ agent-moves in [\d.]+ s, \d+ ns per agent-move", p.stderr)
    dirs = job_dirs(sweep)
    assert len(dirs) == 4
    for d in dirs:
        assert_job_is_alone(d)


STUDY = ["seeds=1", "episodes=12", "plots=false", "claims=[setup3_path_through_gap]"]


def map_files(study: Path) -> dict:
    """A study's map results, but for the times (and the digest, which covers them)."""
    out = {}
    for f in sorted((study / "maps").glob("*.json")):
        r = json.loads(f.read_text())
        out[f.name] = {k: v for k, v in r.items() if k not in ("train_s", "wall_s", "digest")}
    return out


def test_a_reproduction_pool_of_two_presets_and_a_study_writes_the_alone_bits(tmp_path, capsys):
    """Two presets' sweeps and a map-family study, all clients of one pool: each job's
    bytes as alone, each map's result as the study's own pool gives it, REPORT.md links it."""
    from apfcli.report.reproduce import reproduce

    root = tmp_path / "thesis"
    reproduce(root, overrides=TINY, presets=["setup3", "setup2"], parallel=2,
              launcher="batched", robustness_maps=2, robustness_set=STUDY, families=["setup3"])
    timing = json.loads((root / "timing.json").read_text())
    assert timing["pool"]["processes"] == 3 and timing["pool"]["units"] == 3 + 4 + 2
    ns = timing["pool"]["ns_per_agent_move"]
    assert ns > 0 and f"{ns:.0f} ns per agent-move" in capsys.readouterr().err  # --quiet: one line
    dirs = [d for preset in ("setup3", "setup2") for d in job_dirs(root / preset)]
    assert len(dirs) == 3 + 4
    assert all((root / preset / "multirun.yaml").exists() for preset in ("setup3", "setup2"))
    for d in dirs:
        assert_job_is_alone(d)
    alone_study = tmp_path / "alone"
    p = subprocess.run([str(Path(sys.executable).with_name("apf-robustness")), "family=setup3",
                        "maps=2", *STUDY, "progress=false", f"out={alone_study}"],
                       cwd=tmp_path, env=ENV, capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    assert re.search(r"pool: [\d,]+ agent-moves in [\d.]+ s, \d+ ns per agent-move", p.stderr)
    pooled = map_files(root / "robustness" / "setup3")
    assert len(pooled) == 2 and pooled == map_files(alone_study)
    assert "robustness/setup3/ROBUSTNESS.md" in (root / "REPORT.md").read_text()


def test_a_robustness_study_pool_gives_each_config_its_alone_bits():
    from apfcli.robustness import runner
    from apfcli.robustness.plan import make_plan

    fam = yaml.safe_load((ROOT / "conf" / "mapfamily" / "setup3.yaml").read_text())
    plan = make_plan(fam, {"maps": 2, "map_seed": 1, "seeds": 1, "seed": 0, "episodes": 12,
                           "set": []}, "all")
    agents = {a.key: a for i in range(2) for a in runner.map_agents(plan, i)}
    got: dict = {}
    Feed(agents.values(), {i: [k for k in agents if k[0] == i] for i in range(2)}).run(
        lambda u, res: got.update(res), workers=2)
    for i in range(2):
        for c, config in enumerate(plan.configs):
            cfg = OmegaConf.create(runner._with_map(config.plain, plan.maps[i].rows))
            for k, r in enumerate(apfrun.train_config(cfg).results):
                assert_same_agent(got[(i, c, k)], r)


def test_pool_processes_are_dealt_whole_units_when_there_are_enough():
    """With at least as many units (maps, jobs) as pool processes, a unit's agents stay in
    one process (its world tables and Q* are built once); with fewer, agents are dealt one
    by one so that every process has work. Every agent is dealt exactly once."""
    from apfcli.run.feed import deal

    w = apfrun.world_from_config(apfrun.from_dict({"setup": "2"}))
    agents = [PoolAgent((u, s), w, default_spec(seed=s, episodes=50 * (u + 1)), default_shared())
              for u in range(3) for s in range(4)]
    units = {u: [(u, s) for s in range(4)] for u in range(3)}
    shares = deal(agents, 2, units)
    assert sorted(a.key for sh in shares for a in sh) == sorted(a.key for a in agents)
    homes = {u: {i for i, sh in enumerate(shares) for a in sh if a.key[0] == u} for u in units}
    assert all(len(h) == 1 for h in homes.values()), homes
    assert len(shares) == 2  # the longest unit alone, the two others together
    one = deal(agents[:4], 2, {0: [a.key for a in agents[:4]]})  # one unit: split it
    assert len(one) == 2 and sorted(a.key for sh in one for a in sh) == [a.key for a in agents[:4]]


def test_left_to_apf_a_small_pool_is_not_forked_and_a_given_number_is_taken():
    """auto_workers: one pool process per CPU, but at most one per PROCESS_MIN_AGENTS agents
    (the Table 7.2 sweep's 120 agents took the same wall time in two processes as in one,
    with 30% more CPU); the launcher's n_jobs=-1 and apf-robustness workers=0 use it, an
    explicit number is taken as given."""
    from apfcli.robustness.runner import workers_of
    from apfcli.run.feed import PROCESS_MIN_AGENTS, auto_workers
    from hydra_plugins.apf_batched_launcher import _core

    assert [auto_workers(n, cpus=2) for n in (0, 120, PROCESS_MIN_AGENTS - 1, 2 * PROCESS_MIN_AGENTS,
                                              5712)] == [1, 1, 1, 2, 2]
    assert auto_workers(5712, cpus=1) == 1 and auto_workers(5712, cpus=8) == 8
    assert workers_of(0, 164) == 1 and workers_of(3, 164) == 3
    assert _core._workers(-1, 120, pool=True) == 1
    if _core.apffeed.fork_available():
        assert _core._workers(2, 120, pool=True) == 2
        # the writers are one per core whatever the agents: a sweep's figures need them
        assert _core._workers(-1, 30) == min(os.cpu_count() or 1, 30)


def test_pool_processes_get_whole_units_block_by_block():
    """Feed(blocks=True) with two pool processes: each process's queue holds its units'
    agents by block, and the first block is dealt over both (not one process's all)."""
    from apfcli.run.feed import deal, in_blocks

    w = apfrun.world_from_config(apfrun.from_dict({"setup": "2"}))
    agents = [PoolAgent((u, s), w, default_spec(seed=s, episodes=20 + 30 * (u % 3)), default_shared())
              for u in range(8) for s in range(2)]
    units = {u: [(u, s) for s in range(2)] for u in range(8)}
    blocked = in_blocks(agents, units, 1)
    blocks = sorted({a.block for a in blocked})
    assert len(blocks) >= 3
    shares = deal(blocked, 2, units)
    assert len(shares) == 2
    for sh in shares:
        order = [a.block for a in sh]
        assert order == sorted(order)
    first = {i for i, sh in enumerate(shares) for a in sh if a.block == 0}
    assert sum(a.block == 0 for a in blocked) == 4 and first == {0, 1}  # units 0, 1: one each


def _client(name: str, jobs: list[dict]) -> tuple:
    """What a sweep sends a reproduction's pool (RemoteFeed's register message, as the
    batched launcher builds it): its agents, its world configs and its units, one a job;
    and each job's config."""
    descs, configs, units, cfgs = [], {}, {}, {}
    for idx, d in enumerate(jobs):
        cfg = cfgs[idx] = apfrun.from_dict(d)
        plain = OmegaConf.to_container(cfg, resolve=True)
        wk = apfrun.world_key(plain)
        configs[wk] = plain
        shared = apfrun.shared_of(cfg)
        units[idx] = []
        for spec in apfrun.agent_specs(cfg):
            k = (wk, repr(shared), repr(spec))
            descs.append((k, wk, spec, shared))
            units[idx].append(k)
    return (None, name, descs, configs, units), cfgs


def _without(client: tuple, done: set) -> tuple:
    """The client as it registers again when resumed: its units not done, their agents."""
    conn, name, descs, configs, units = client
    left = {u: keys for u, keys in units.items() if u not in done}
    need = {k for keys in left.values() for k in keys}
    return (conn, name, [d for d in descs if d[0] in need], configs, left)


def test_a_reproduction_pool_banks_its_units_block_by_block_and_a_cut_one_resumes_to_the_same_bytes():
    """A reproduction's pool (feed.shared_feed: two sweeps' jobs, then a third client's)
    trains its units in blocks in the clients' order (one slot: a block is about three
    agents), so the first sweep's first job is done early, not near the end as in one
    longest-first queue; cut once its first block is done, it holds exactly that block's
    units, and the rest trained in a new pool (as the resumed sweeps send it) gives every
    agent the bytes of the uncut pool, which are the bytes trained alone."""
    from apfcli.run.feed import in_blocks, shared_feed

    made = [_client("a", [{"setup": "2", "level": "1", "episodes": e, "seeds": 2}
                          for e in (12, 20)]),
            _client("b", [{"setup": "3", "level": "3b", "episodes": e, "seeds": 2}
                          for e in (16, 40)]),
            _client("c", [{"setup": "2", "level": "4", "episodes": 24, "seeds": 2}])]
    clients = [cl for cl, _ in made]
    feed = shared_feed(clients)
    block = {a.key: a.block for a in in_blocks(list(feed.agents.values()), feed.units, 1)}
    of = {u: max(block[k] for k in keys) for u, keys in feed.units.items()}
    first = {u for u, b in of.items() if b == 0}
    assert list(feed.units)[0] == (0, 0) and first and len(first) < len(of) and max(of.values()) >= 2
    longest = max(feed.units, key=lambda u: sum(
        feed.agents[k].spec.episodes for k in feed.units[u]))
    assert longest not in first  # one longest-first queue would finish it first
    order, moved, whole = [], [], {}

    def done(u, res):
        order.append(u)
        moved.append(feed.moves_trained)
        whole.update(res)
    feed.run(done, width=1)
    assert sorted(order) == sorted(of) and [of[u] for u in order] == sorted(of[u] for u in order)
    assert set(order[:len(first)]) == first and moved[len(first) - 1] < 0.5 * moved[-1]

    cut, kept = shared_feed(clients), {}

    def stop_after_first_block(u, res):
        kept[u] = res
        if first <= set(kept):
            raise KeyboardInterrupt
    try:
        cut.run(stop_after_first_block, width=1)
    except KeyboardInterrupt:
        pass
    assert set(kept) == first
    got = {k: r for res in kept.values() for k, r in res.items()}
    rest = [_without(cl, {u for c, u in kept if c == i}) for i, cl in enumerate(clients)]
    shared_feed(rest).run(lambda u, res: got.update(res), width=1)
    assert sorted(got) == sorted(whole)
    for k, r in whole.items():
        assert_same_agent(got[k], r)
    for (_, _, _, _, units), cfgs in made:
        for idx, keys in units.items():
            for k, r in zip(keys, apfrun.train_config(cfgs[idx]).results):
                assert_same_agent(whole[k], r)


def test_a_resumed_reproduction_keeps_its_finished_jobs_and_trains_only_the_rest(tmp_path):
    """reproduce(resume=True) keeps the sweep directories and runs each sweep with
    resume=true: the jobs an interrupted reproduction had written are not trained or
    written again, and a job it had not finished is trained in the pool to its alone bits."""
    from apfcli.report.reproduce import reproduce

    root = tmp_path / "thesis"
    reproduce(root, overrides=TINY, presets=["setup3"], parallel=1, launcher="batched")
    dirs = job_dirs(root / "setup3")
    assert len(dirs) == 3
    lost, kept = dirs[1], [dirs[0], dirs[2]]
    before = {(d, f): ((d / f).read_bytes(), (d / f).stat().st_mtime_ns)
              for d in kept for f in ("episodes.npz", "summary.json")}
    for f in ("episodes.npz", "summary.json"):  # as a job cut before it was written
        (lost / f).unlink()
    reproduce(root, overrides=TINY, presets=["setup3"], parallel=1, launcher="batched",
              resume=True)
    for (d, f), (data, mtime) in before.items():
        assert (d / f).read_bytes() == data and (d / f).stat().st_mtime_ns == mtime, (d, f)
    timing = json.loads((root / "timing.json").read_text())
    assert timing["resumed"] and timing["pool"]["units"] == 1 and timing["pool"]["agents"] == 2
    assert_job_is_alone(lost)
    assert job_dirs(root / "setup3") == dirs and (root / "setup3" / "report.md").exists()
    text = (root / "REPORT.md").read_text()  # its wall time is the last run's, and says so
    assert "resumed: the last run's time only" in text and " --resume (what make" in text


def test_an_interrupted_reproduction_says_how_to_finish_it(tmp_path, monkeypatch, capsys):
    import pytest

    from apfcli.report import cli, reproduce

    def cut(*_a, **_k):
        raise KeyboardInterrupt
    monkeypatch.setattr(reproduce, "reproduce", cut)
    with pytest.raises(SystemExit) as e:
        cli.main(["--reproduce", str(tmp_path / "thesis"), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert e.value.code == 130 and len(err) == 1
    assert f"--reproduce {tmp_path / 'thesis'} --resume" in err[0] and "THESIS_RESUME=1" in err[0]
