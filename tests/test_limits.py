"""Nothing passes the checks and then fails (docs/model.md §9): bounds from resources, returns
with no finite value, integers beyond int64, maps beyond the documented size, overrides that
Hydra would not run as written, run-directory names. All in-process: validate() and the
command-line check are the same code the `apf` command runs before anything else.
"""
from __future__ import annotations

import copy
import functools
import math
import os

import numpy as np
import pytest
from defaults import thesis_world
from omegaconf import OmegaConf, open_dict

from apfcli.run import limits
from apfcli.run.config import ConfigError, map_rows, safe_name, validate
from apfcli.run.preflight import check_command_line
from apfcli.world import optimal, parse_map

OPEN = ["S....", ".....", "....G"]


@functools.cache
def _base() -> object:
    from hydra import compose, initialize_config_module

    from apfcli.run.config import register_configs

    register_configs()
    with initialize_config_module(config_module="apfcli.conf", version_base="1.3"):
        return compose(config_name="config", overrides=["episodes=5"])


def config(overrides: dict):
    """The shipped config with `overrides`, validated. Composed once: `level` and `setup`
    are set as their option files would set them (a name; setup=file: no rows), since
    composing is the slow part and validate() is what is tested."""
    c = copy.deepcopy(_base())
    with open_dict(c):
        for k, v in overrides.items():
            if k == "level":
                c.level.name = str(v)
            elif k == "setup":
                c.setup.name = str(v)
                if v == "file":
                    c.setup.map = []
            else:
                OmegaConf.update(c, k, v, merge=isinstance(v, list))
    validate(c)
    return c


def refused(overrides, key, *words):
    """config(overrides) raises ConfigError '<key>: ...' with every word in it."""
    with pytest.raises(ConfigError) as e:
        config(overrides)
    msg = str(e.value)
    assert msg.startswith(f"{key}: ") and "\n" not in msg, msg
    for w in words:
        assert w in msg, (w, msg)
    return msg


# --------------------------------------------------------------------------- integers

@pytest.mark.parametrize("key", ["episodes", "eval_every", "max_steps", "seeds", "seed", "vmax",
                                 "start.random_episodes"])
def test_integers_beyond_int64_are_config_errors(key):
    refused({key: 10**30}, key, "64-bit integer", "1.00e+30")


def test_seed_range_stays_in_int64():
    refused({"seed": 2**63 - 2, "seeds": 4}, "seed", "seed + seeds - 1")


# --------------------------------------------------------------------------- resources

def test_moves_beyond_the_limit_name_the_estimate_and_the_limit():
    refused({"seeds": 10**9, "episodes": 2500}, "seeds", "2500 × 50 × 1000000000",
            "1.25e+14 moves", "limits.moves=1e+10")
    refused({"max_steps": 10**10, "episodes": 2500}, "max_steps", "2.5e+13 moves", "limits.moves")
    refused({"episodes": 10**12}, "episodes", "limits.moves")
    config({"seeds": 10**3, "limits.moves": 1e12, "episodes": 5})  # raised: fine


def test_memory_beyond_the_limit_names_the_estimate_and_the_limit():
    msg = refused({"seeds": 5000, "episodes": 100, "limits.memory_gb": 1}, "seeds",
                  "needs about", "GiB", "more than 1 GiB (limits.memory_gb=1)")
    need = float(msg.split("needs about ")[1].split()[0])
    assert 1 < need < 100
    # the default: half of this machine's memory
    limit, how = limits.memory_limit(limits.limits_of(config({"episodes": 5})))
    ram = limits.physical_memory()
    assert limit == ram / 2 and "half of this machine's" in how
    with pytest.raises(ConfigError, match=r"^limits\.memory_gb: must be > 0"):
        config({"limits.memory_gb": 0})


def test_memory_estimate_grows_with_what_a_job_holds():
    job = limits.job_size(config({"episodes": 2500}), parse_map(*map_rows(config({}))))
    base, _, _ = limits.memory_estimate(job)
    assert 100 * 2**20 < base < 1 * 2**30  # a default run: a few hundred MiB at most

    def est(**kw):
        import dataclasses
        return limits.memory_estimate(dataclasses.replace(job, **kw))

    assert est(seeds=1000)[0] > est(seeds=100)[0] > base
    assert est(max_steps=10**7)[2] == "max_steps"  # the greedy traces
    assert est(max_steps=10**7, pays=True)[1:] == ("the yardsticks", "max_steps")
    assert est(max_steps=10**5, pays=True)[0] > 5 * est(max_steps=10**5)[0]
    assert est(seeds=10**5)[2] == "seeds"
    assert est(width=41, height=41, obstacles=800, clusters=100)[0] > 3 * base


def test_batches_are_cut_to_fit_memory():
    c = config({"episodes": 100, "limits.memory_gb": 4})
    g = parse_map(*map_rows(c))
    n1 = limits.max_agents(c, g, 100)
    n4 = limits.max_agents(c, g, 100, processes=4)
    assert 100 < n4 < n1 / 3
    import dataclasses
    j = dataclasses.replace(limits.job_size(c, g), seeds=n1)
    assert limits.memory_estimate(j)[0] <= 4 * 2**30 < limits.memory_estimate(
        dataclasses.replace(j, seeds=n1 + 1))[0]


# --------------------------------------------------------------------------- maps

def test_map_side_limit_is_enforced_as_documented(tmp_path):
    big = ["S" + "." * 41] + ["." * 42] * 40 + ["." * 41 + "G"]
    refused({"setup.map": big}, "setup.map", "42x42", "41x41", "limits.map_side=41")
    config({"setup.map": big, "limits.map_side": 42, "episodes": 5})
    p = tmp_path / "big.txt"
    p.write_text("\n".join(["S" + "." * 299] + ["." * 300] * 298 + ["." * 299 + "G"]) + "\n")
    refused({"setup": "file", "setup.path": str(p)}, "setup.path", "larger than any map")


@pytest.mark.parametrize("path", ["/dev/zero", "/dev/null", "/"])
def test_map_path_that_is_no_regular_file(path):
    if not os.path.exists(path):
        pytest.skip(f"{path} missing here")
    refused({"setup": "file", "setup.path": path}, "setup.path", "not a regular file")


def test_map_path_that_is_a_fifo(tmp_path):
    fifo = tmp_path / "map.fifo"
    os.mkfifo(fifo)  # opening it would wait for a writer for ever
    refused({"setup": "file", "setup.path": str(fifo)}, "setup.path", "not a regular file")


def test_setup_path_needs_setup_file(tmp_path):
    (tmp_path / "m.txt").write_text("\n".join(OPEN))
    refused({"setup": "1", "setup.path": str(tmp_path / "m.txt")}, "setup.path",
            "setup 1 has its own map", "setup=file")
    assert config({"setup": "file", "setup.path": str(tmp_path / "m.txt")}).setup.name == "file"


# --------------------------------------------------------------------------- returns

def test_gamma_one_with_a_positive_cycle_is_refused_at_once():
    refused({"gamma": 1, "reward.step": 1}, "gamma", "1 with moves away from G", "+3",
            "no finite value")
    refused({"gamma": 1, "reward.bands": [{"lower": -10, "upper": 0, "reward": 20}]}, "gamma",
            "+10")
    config({"gamma": 1, "episodes": 5})  # every move costs: Q* exists


def test_gamma_too_close_to_one_for_value_iteration_is_refused():
    refused({"gamma": 0.99999, "reward.step": 1}, "gamma", "0.99999", "sweeps", "100000")
    config({"gamma": 0.99, "reward.step": 1})  # converges in time
    config({"gamma": 0.99999, "reward.step": 1e-9})  # G pays more: converges in a few sweeps


def test_value_iteration_names_the_real_gamma():
    w = thesis_world(parse_map(OPEN), reward={"step": 1.0, "goal": 0.0})  # circling pays
    with pytest.raises(ConfigError, match=r"^gamma: .*gamma=0\.95"):
        optimal.q_star(w, 0.95, max_iter=10)
    w = thesis_world(parse_map(OPEN), reward={"goal": 1e308, "step": -1e308})
    with pytest.raises(ConfigError, match=r"^gamma: value iteration for Q\* leaves float64"):
        optimal.q_star(w, 0.9)


@pytest.mark.parametrize("overrides,key", [
    ({"level": "pbrs", "q": 1e308}, "q"), ({"reward.goal": 1e308}, "reward.goal"),
    ({"reward.step": -1e307}, "reward.step"), ({"reward.wall_hit": -1e306}, "reward.wall_hit"),
    ({"q_init": "potential", "q": 1e305}, "q"),
])
def test_values_that_overflow_float64_are_refused(overrides, key):
    refused(overrides, key, "too large", "float64")


@pytest.mark.parametrize("level", ["pbrs", "3b_pbrs"])
def test_every_shaped_level_counts_its_shaping_in_the_returns(level):
    """The shaping gains of every level the registry marks shaped (not only pbrs) are in the
    bound on Q: without them 3b_pbrs reached the softmax check, which blamed its logits."""
    refused({"level": level, "q": 1e298}, "q", "too large", "Q-values and their sums")


@pytest.mark.parametrize("overrides,key,what", [
    ({"level": "3b", "tau": 1e-320}, "tau", "too small"),
    ({"level": "3a", "tau": 1e-300}, "tau", "too small"),
    ({"level": "3b", "q": 1e308}, "q", "too large"),
    ({"level": "3c", "q": 1e200}, "q", "too large"),
])
def test_softmax_logits_that_overflow_float64_are_refused(overrides, key, what):
    refused(overrides, key, what, "softmax", "float64")


def test_a_tiny_tau_that_fits_float64_trains_without_a_warning():
    """The bound refuses only what overflows: τ = 1e-200 gives logits near 1e203, which the
    softmax handles without inf - inf, so the run is finite and numpy says nothing."""
    import warnings

    from apfcli.run.training import train_config

    cfg = config({"level": "3b", "tau": 1e-200, "episodes": 3, "max_steps": 10,
                  "progress": False})
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        run = train_config(cfg)
    assert np.isfinite(run.results[0].q).all()


# --------------------------------------------------------------------------- the command line

def test_a_list_for_a_config_group_is_refused():
    with pytest.raises(ConfigError, match=r"^level: takes one option, got the list \[1,2\]; "
                                          r".*apf -m level=1,2$"):
        check_command_line(["level=[1,2]"])


def test_a_list_for_any_single_choice_group_is_refused():
    """Every group of the schema takes one option: escape was left off the hand-kept list
    and `escape=[none,water]` went on to fail inside the run."""
    from apfcli.run.config import SINGLE_GROUPS

    assert "escape" in SINGLE_GROUPS
    with pytest.raises(ConfigError, match=r"^escape: takes one option, got the list \[none,water\]"):
        check_command_line(["escape=[none,water]"])


def test_a_dict_override_is_what_runs_or_refused():
    from apfcli.run.override_checks import check_dicts

    with pytest.raises(ConfigError, match=r"^potential\.table: \{0:-10,2:-3\} would be merged "
                                          r"into the default.*keeping 1 as \{1: -5\.0\}"):
        check_dicts(_base(), ["potential.table={0:-10,2:-3}"])  # (merging only adds keys)
    check_dicts(_base(), ["potential.table={0:-20,1:-10,2:-6}", "kappa=3"])  # as written
    with pytest.raises(ConfigError, match=r"^potential\.table: .* \(sweep job 1"):
        check_command_line(["-m", "potential.table={0:-10,1:-5,2:-3},{0:-10,2:-3}"])  # wired in: every job


def test_run_directory_names_are_sanitised():
    assert safe_name("/../../x") == "_.._.._x"
    assert "/" not in safe_name("a/b\\c") and len(safe_name("x" * 500)) <= 64
    from hydra import compose, initialize_config_module
    from omegaconf import OmegaConf

    from apfcli.run.config import register_configs
    register_configs()
    with initialize_config_module(config_module="apfcli.conf", version_base="1.3"):
        cfg = compose(config_name="config", overrides=["setup.name=/../../x"],
                      return_hydra_config=True)
    run_dir = os.path.normpath(OmegaConf.select(cfg, "hydra.run.dir"))
    assert run_dir.startswith(os.path.join("outputs", "runs")) and "/../" not in run_dir


def test_move_reward_bound_is_the_best_a_move_can_earn():
    c = config({"episodes": 5})
    best, largest = limits.move_reward_bound(c, 0.9)
    assert best == -10.0 and math.isclose(largest, 10 + 10 * 0.9 + 10 * 0.81 + 50 + 50 + 500)
    w = thesis_world(parse_map(OPEN))
    r = w.reward(0.9)[~w.goal]
    assert r.max() <= best and np.abs(w.reward(0.9)).max() <= largest
