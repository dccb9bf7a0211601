"""What the shortest run no longer does changes nothing. A run's composed config read back
from apf's cache is the config Hydra composes (apfcli/compose_cache.py): the same nodes,
flags and types, the same run directory; anything a composition depends on — the
overrides, the folder, a config file, the schema — makes it compose again. A plain
`key=value` override, which the check no longer parses, is what Hydra parses it as."""
from __future__ import annotations

import json
import os
import pickle
import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import pytest
from omegaconf import OmegaConf

from apfcli import compose_cache

ROOT = Path(__file__).resolve().parents[1]
APF = str(Path(sys.executable).parent / "apf")


@pytest.fixture
def cache(tmp_path, monkeypatch):
    d = tmp_path / "cache"
    monkeypatch.setenv("APF_CACHE_DIR", str(d))
    monkeypatch.delenv("APF_COMPOSE_CACHE", raising=False)
    monkeypatch.chdir(tmp_path)
    return d / "composed"


@pytest.fixture
def loader():
    from hydra import initialize_config_module
    from hydra.core.global_hydra import GlobalHydra

    from apfcli.config import register_configs

    register_configs()
    GlobalHydra.instance().clear()
    with initialize_config_module("apfcli.conf", job_name="cli", version_base="1.3"):
        yield GlobalHydra.instance().config_loader()


def compose(loader, overrides, counted=None):
    from hydra.types import RunMode

    if counted is not None:
        load = loader.load_configuration

        def counting(*a, **kw):
            counted.append(1)
            return load(*a, **kw)
        loader.load_configuration = counting
    try:
        return compose_cache.load_configuration(loader, "config", overrides, RunMode.RUN)
    finally:
        if counted is not None:
            loader.load_configuration = load


def same(a, b) -> bool:
    """The same config; what resolvers returned while composing (${now:...}) aside."""
    a, b = (pickle.loads(pickle.dumps(x)) for x in (a, b))
    for x in (a, b):
        OmegaConf.clear_cache(x)
    return (pickle.dumps(a) == pickle.dumps(b)
            and OmegaConf.to_yaml(a) == OmegaConf.to_yaml(b)
            and OmegaConf.is_struct(a) == OmegaConf.is_struct(b)
            and OmegaConf.is_readonly(a.hydra) == OmegaConf.is_readonly(b.hydra))


@pytest.mark.parametrize("overrides", [
    ["episodes=1", "plots=false"],
    ["level='3b'", "tau=5", "q=40", "setup='2'", "seeds=3"],
    ["potential.table={0:-8,1:-4}", "hydra.run.dir=x/y", "hydra.job.chdir=true"],
    ["escape=water", "logger=csv", "figures.format=svg"],
])
def test_a_cached_composition_is_hydras(cache, loader, overrides, monkeypatch):
    fresh = compose(loader, overrides, counted := [])
    assert len(counted) == 1 and len(list(cache.glob("*.pickle"))) == 1
    again = compose(loader, overrides, counted := [])
    assert counted == [] and same(fresh, again)  # read back, not composed
    monkeypatch.setenv("APF_COMPOSE_CACHE", "0")
    assert same(compose(loader, overrides, counted := []), fresh) and counted == [1]


def test_a_cached_composition_tells_the_time_anew(cache, loader):
    # ${now:...} (the run directory's name) is what it is when the run starts, not what it
    # was when the kept config was composed
    import time

    compose(loader, ["kappa=6"])
    time.sleep(1.05)
    before = time.strftime("%H-%M-%S")
    fresh = OmegaConf.select(compose(loader, ["kappa=6"], counted := []), "hydra.run.dir")
    after = time.strftime("%H-%M-%S")
    assert counted == []
    if before <= after:  # (not across midnight)
        assert before <= fresh.split("/")[-1][:8] <= after  # now, not a second ago
    assert not any(OmegaConf.get_cache(pickle.loads(p.read_bytes())) for p in cache.glob("*.pickle"))


def test_what_a_composition_depends_on_makes_it_compose_again(cache, loader, tmp_path,
                                                                monkeypatch):
    compose(loader, ["kappa=2"])
    for overrides in (["kappa=3"], ["kappa=2", "seeds=2"]):  # other overrides
        assert compose(loader, overrides, counted := []).kappa == float(overrides[0][6:])
        assert counted == [1]
    (tmp_path / "elsewhere").mkdir()
    monkeypatch.chdir(tmp_path / "elsewhere")  # hydra.runtime.cwd
    cfg = compose(loader, ["kappa=2"], counted := [])
    assert counted == [1] and cfg.hydra.runtime.cwd == str(tmp_path / "elsewhere")
    # the schema (Hydra's ConfigStore): a changed default composes again
    from hydra.core.config_store import ConfigStore

    from apfcli.config import ApfConfig

    compose(loader, ["kappa=2"], counted := [])
    assert counted == []
    node = ConfigStore.instance().repo["apf_schema.yaml"].node
    old = node.tau
    try:
        node.tau = 7.0
        assert compose(loader, ["kappa=2"], counted := []).tau == 7.0 and counted == [1]
    finally:
        node.tau = old
    assert ApfConfig.tau == old


def test_an_edited_config_file_composes_again(cache, tmp_path):
    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    from apfcli.config import register_configs

    conf = tmp_path / "conf"
    shutil.copytree(ROOT / "conf", conf)
    register_configs()
    GlobalHydra.instance().clear()
    with initialize_config_dir(str(conf), job_name="cli", version_base="1.3"):
        loader = GlobalHydra.instance().config_loader()
        assert compose(loader, []).kappa == 15.0
        assert compose(loader, [], counted := []).kappa == 15.0 and counted == []
        text = (conf / "level" / "1.yaml").read_text()
        (conf / "level" / "1.yaml").write_text(text + "\ncutoff: -3.0\n")
        assert compose(loader, [], counted := []).level.cutoff == -3.0 and counted == [1]


def test_a_composition_that_reads_the_environment_or_warns_is_not_kept(cache, loader,
                                                                        monkeypatch):
    monkeypatch.setenv("APF_TEST_VALUE", "1")
    cfg = compose(loader, ["hydra.job.env_copy=[APF_TEST_VALUE]"])
    assert cfg.hydra.job.env_set.APF_TEST_VALUE == "1"
    assert not cache.exists() or not list(cache.glob("*.pickle"))
    load = loader.load_configuration

    def warning(*a, **kw):
        warnings.warn("a composition's warning", UserWarning, stacklevel=1)
        return load(*a, **kw)
    loader.load_configuration = warning
    with pytest.warns(UserWarning, match="a composition's warning"):
        compose(loader, ["kappa=4"])  # shown as Hydra would show it
    assert not list(cache.glob("*.pickle"))


def test_a_broken_or_foreign_cache_file_is_composed_over(cache, loader):
    compose(loader, ["kappa=5"])
    (path,) = cache.glob("*.pickle")
    path.write_bytes(b"not a pickle")
    assert compose(loader, ["kappa=5"], counted := []).kappa == 5.0 and counted == [1]
    assert pickle.loads(path.read_bytes()).kappa == 5.0  # written anew


def test_the_run_directory_is_the_same_from_the_cache(tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("APF_NO_PREFLIGHT", "HYDRA_FULL_ERROR")}
    env["APF_CACHE_DIR"] = str(tmp_path / "cache")
    args = [APF, "episodes=3", "plots=false", "progress=false", "kappa=3", "hydra.run.dir=r"]
    outs = []
    for name, extra in (("miss", {}), ("hit", {}), ("off", {"APF_COMPOSE_CACHE": "0"})):
        p = subprocess.run(args, cwd=tmp_path, env={**env, **extra}, capture_output=True,
                           text=True, timeout=300)
        assert p.returncode == 0, p.stderr
        shutil.move(tmp_path / "r", tmp_path / name)
        outs.append(p.stdout.split(" — trained")[0])
    assert len(list((tmp_path / "cache" / "composed").glob("*.pickle"))) == 1
    assert len(set(outs)) == 1
    for f in ("config.yaml", "hydra.yaml", "overrides.yaml"):
        hit, off = ((tmp_path / d / ".hydra" / f).read_text() for d in ("hit", "off"))
        assert hit == off, f
    hit, off = (json.loads((tmp_path / d / "summary.json").read_text()) for d in ("hit", "off"))
    for s in (hit, off):
        for k in ("wall_time_s", "train_time_s", "summary_sha256"):
            s.pop(k)
    assert hit == off


@pytest.mark.parametrize("line", [
    "episodes=1", "hydra.run.dir=/tmp/x/run", "setup.path=maps/a.txt", "kappa=1e+3",
    "kappa=-2.5", "level=3b", "setup=2", "potential.prior=full", "x=", "a.b_c=d:e", "q=+1",
    "tau=inf", "plots=false", "name=null", "x=1e", "seed=0x10", "x=a-b/c.d",
])
def test_a_plain_override_is_what_hydra_parses_it_as(line):
    # the check does not parse `key=value` lines (apfcli.overrides.plain_key): Hydra's parser
    # reads each as a plain value of that key, never a list, dict, sweep or deletion
    from hydra.core.override_parser.overrides_parser import OverridesParser

    from apfcli.overrides import plain_key

    key = plain_key(line)
    assert key == line.split("=")[0]
    o = OverridesParser.create().parse_override(line)
    assert o.key_or_group == key and o.package is None and not o.is_delete()
    assert not o.is_sweep_override() and not isinstance(o.value(), (list, dict))


@pytest.mark.parametrize("line", ["kappa=1,2", "q=[1,2]", "t={0:-8}", "+x=1", "~plots", "a@b=1",
                                  "x=${y}", "x='a b'", "x=range(3)", "k=choice(1,2)", "x=a b"])
def test_anything_else_is_parsed(line):
    from apfcli.overrides import plain_key

    assert plain_key(line) is None
