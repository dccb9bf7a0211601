"""A robustness study's plan: the family's maps, the claims, and the apf configs they need.

Each claim of the thesis data file names the preset it reads (`experiment`,
conf/experiment/<preset>.yaml). The plan expands each preset's sweep as Hydra's basic
sweeper does, composes every job once with the study's seeds and episodes, and keeps each
distinct config once (Table 7.1's κ = 15 row is also a point of the κ sweep). Per map, only
the map changes: every config of one world group trains in one trainer batch.
"""
from __future__ import annotations

import copy
import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from ..learn import AgentSpec, Shared
from ..report.thesis.context import load_thesis
from ..run.config import ConfigError, own_hydra, register_configs, to_plain, validate
from ..run.override_checks import check_dicts
from ..run.training import agent_specs, shared_of
from ..world.families import Family, FamilyMap, sample_many

# config keys that are the same world for the trainer (its tables) besides the map
WORLD_KEYS = ("potential", "reward", "goal", "vmax")
# apf keys the study sets itself: `set=` may not set them (a second, conflicting way to say
# what is trained and recorded); the study's own key instead
OWN_KEYS = ("seeds", "seed", "episodes", "plots", "progress", "resume")
# apf keys the study's design fixes: what to choose instead
FIXED_KEYS = {"setup": "the family draws every map: choose family= (or mapfamily.* keys)",
              "experiment": "the claims choose the presets: claims=[id,...]",
              "variant": "the claims choose the presets' variants: claims=[id,...]",
              "hydra": "a study's Hydra settings are its own command line's, not set=[...]'s"}


@dataclass
class Config:
    """One distinct apf config of the study: trained once per map."""

    plain: dict  # resolved, its setup.map replaced by each map's rows
    specs: list[AgentSpec]
    shared: Shared
    group: str  # configs of one group share a world and a trainer batch


@dataclass
class PresetJob:
    """One job of a preset's sweep, as the claims see it."""

    preset: str
    num: int
    overrides: list[str]
    config: int  # index into Plan.configs


@dataclass
class Plan:
    """Everything a map's study needs, the same in every worker process."""

    family: Family
    family_dict: dict
    settings: dict  # maps, seeds, seed, episodes, map_seed, set
    thesis: dict
    claims: list[dict]  # data-file entries of the selected claims
    configs: list[Config]
    jobs: list[PresetJob]
    maps: list[FamilyMap] = field(default_factory=list)

    @property
    def groups(self) -> list[list[int]]:
        """Config indices per world group, in order."""
        out: dict[str, list[int]] = {}
        for i, c in enumerate(self.configs):
            out.setdefault(c.group, []).append(i)
        return list(out.values())

    @property
    def agents(self) -> int:
        """Agents trained per map."""
        return sum(len(c.specs) for c in self.configs)

    def signature(self) -> dict:
        """What makes two studies the same (resume compares it)."""
        return {"family": self.family_dict, "settings": self.settings,
                "claims": [c["id"] for c in self.claims],
                "configs": [c.plain for c in self.configs]}


def families_of(setup: str | None) -> list[str]:
    """The map families (conf/mapfamily/*.yaml) that generalise a setup."""
    from ..world.families import families

    return [name for name, d in families().items() if str(d.get("setup")) == str(setup)]


def select_claims(thesis: dict, wanted: Any, setups: dict[str, str], family: Family) -> list[dict]:
    """The claims of the data file a study evaluates: `all` = every claim whose preset runs on
    the family's setup; else the ids listed, each of a preset on the family's setup (any
    preset for a family that names no setup)."""
    claims = thesis.get("claims", [])
    ids = [c["id"] for c in claims]
    if wanted in (None, "all", "") or wanted == ["all"]:
        picked = [c for c in claims if setups.get(c.get("experiment", "")) == family.setup]
        if not picked:
            raise ConfigError(f"claims: no claim of the thesis data runs on setup {family.setup!r} "
                              f"(family {family.name}); name some with claims=[id,...]")
        return picked
    if not isinstance(wanted, (str, list, tuple)):
        raise ConfigError(f"claims: must be all or a list [id,...], got {wanted!r}")
    names = [wanted] if isinstance(wanted, str) else [str(w) for w in wanted]
    if not names:
        raise ConfigError("claims: the list is empty; give claims=all or claims=[id,...]")
    unknown = [n for n in names if n not in ids]
    if unknown:
        mine = [c["id"] for c in claims if setups.get(c.get("experiment", "")) == family.setup]
        raise ConfigError(f"claims: unknown claim {unknown[0]!r} (claims of family {family.name}: "
                          f"{', '.join(mine) or 'none'}; all: {', '.join(ids)})")
    picked = [c for c in claims if c["id"] in names]
    if family.setup is not None:  # a claim is judged on maps of its own setup only
        for c in picked:
            got = setups.get(c.get("experiment", ""))
            if got != family.setup:
                mine = [x["id"] for x in claims if setups.get(x.get("experiment", "")) == family.setup]
                owner = ", ".join(families_of(got)) or "none"
                raise ConfigError(f"claims: {c['id']} is a claim of setup {got} (family {owner}, "
                                  f"preset {c.get('experiment')}), not of family {family.name}'s "
                                  f"setup {family.setup}; the claims of family {family.name}: "
                                  f"{', '.join(mine) or 'none'}")
    return picked


def _compose(overrides: list[str], hydra_config: bool = False):
    from hydra import compose

    return compose(config_name="config", overrides=overrides, return_hydra_config=hydra_config)


def preset_sweep(preset: str) -> list[list[str]]:
    """The job overrides of a preset's basic sweep (conf/experiment/<preset>.yaml)."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    from ..run.overrides import sweep_jobs

    master = _compose([f"+experiment={preset}"], hydra_config=True)
    params = master.hydra.sweeper.get("params") or {}
    parsed = OverridesParser.create().parse_overrides([f"{k}={v}" for k, v in params.items()])
    return sweep_jobs(parsed)


_SETUPS: dict[str, str] = {}  # preset -> its setup, composed once per process


def preset_setup(preset: str) -> str:
    """The setup a preset runs on."""
    if preset not in _SETUPS:
        _SETUPS[preset] = str(_compose([f"+experiment={preset}"]).setup.name)
    return _SETUPS[preset]


def shipped_study() -> Any:
    """conf/robustness.yaml as shipped (a DictConfig): the study's defaults, written there once."""
    from importlib import resources

    from omegaconf import OmegaConf

    return OmegaConf.create(resources.files("apfcli.conf").joinpath("robustness.yaml").read_text())


class _Composer:
    """A preset job's config as Hydra composes it, fast: jobs that choose the same config
    groups share one composition, and each job's value overrides (`kappa=5`) are set on a
    copy of it, as Hydra sets them after the defaults list."""

    def __init__(self, common: list[str]):
        from importlib import resources

        self.common = common
        self.conf = resources.files("apfcli.conf")
        self.bases: dict[tuple, Any] = {}

    def _is_group(self, override: str) -> bool:
        key = override.split("=", 1)[0].lstrip("+~")
        return self.conf.joinpath(key).is_dir()

    def __call__(self, preset: str, job: list[str]):
        from hydra.core.override_parser.overrides_parser import OverridesParser
        from omegaconf import OmegaConf, open_dict

        groups = tuple(o for o in job if self._is_group(o))
        base = self.bases.get((preset, groups))
        if base is None:
            base = self.bases[(preset, groups)] = _compose([f"+experiment={preset}", *groups, *self.common])
        cfg = copy.deepcopy(base)
        for o in OverridesParser.create().parse_overrides([o for o in job if o not in groups]):
            with open_dict(cfg):
                OmegaConf.update(cfg, o.key_or_group, o.value(), merge=True)
        return cfg


def check_set(extra: Sequence[str]) -> list[str]:
    """The study's `set=` entries, checked as `apf` checks its own overrides (apfcli/run/preflight.py:
    parsed, group options, dicts, `validate` on apf's default config with them) and refused
    for a key the study sets itself; returned as apf's preflight passes them on (a numbered
    group option quoted). ConfigError: `set: ...`, one line."""
    from hydra.core.global_hydra import GlobalHydra
    from hydra.core.hydra_config import HydraConfig
    from hydra.core.override_parser.overrides_parser import OverridesParser

    from ..run.preflight import check_command_line

    entries = [str(e) for e in extra]
    parser = OverridesParser.create()
    seen: dict[str, str] = {}
    for e in entries:
        if e.startswith("-") or "=" not in e:
            raise ConfigError(f"set: {e!r} is not an apf override key=value")
        try:
            o = parser.parse_override(e)
        except Exception as ex:  # noqa: BLE001 — Hydra's parse error, as one line
            raise ConfigError(f"set: {_hydra_line(ex)}") from ex
        key = o.key_or_group.lstrip("+~")
        top = key.split(".")[0]
        if top in OWN_KEYS:
            raise ConfigError(f"set: {top} is the study's own key: give {top}="
                              f"{e.split('=', 1)[1]} instead of set=[{e}]")
        if top in FIXED_KEYS:
            raise ConfigError(f"set: {e}: {FIXED_KEYS[top]}")
        if o.is_sweep_override():
            raise ConfigError(f"set: {e}: a study sets one value of a key (run one study per value)")
        if key in seen:
            raise ConfigError(f"set: {key} is given twice ({seen[key]}, {e}); give it once")
        seen[key] = e
    if not entries:
        return []
    with own_hydra():
        saved = HydraConfig.instance().cfg  # apf's check sets it; the study's own Hydra needs it back
        try:
            got = check_command_line(entries)
        except ConfigError as ex:
            raise ConfigError(f"set: {ex}") from ex
        except SystemExit as ex:  # argparse on a flag-like entry
            raise ConfigError(f"set: {' '.join(entries)}: not apf overrides") from ex
        finally:
            GlobalHydra.instance().clear()
            HydraConfig.instance().cfg = saved
    return [a for a in got.argv if "=" in a]


def _select(cfg, key: str) -> Any:
    from omegaconf import OmegaConf

    v = OmegaConf.select(cfg, key, throw_on_missing=False)
    return json.dumps(OmegaConf.to_container(v, resolve=True) if OmegaConf.is_config(v) else v,
                      sort_keys=True, default=str)


def _set_effects(extra: list[str], with_set: dict, without: dict, reference) -> None:
    """Every `set=` entry takes effect as written: no preset job overrides it, and no claim
    compares its values across jobs (ConfigError). `with_set`/`without`: (preset, job) ->
    the job's config composed with and without the entries; `reference`: apf's default
    config with them."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    for e, o in zip(extra, OverridesParser.create().parse_overrides(extra)):
        key = o.key_or_group.lstrip("+~")
        want = _select(reference, key)
        varied: dict[str, set] = {}
        for (preset, _job), cfg in without.items():
            varied.setdefault(preset, set()).add(_select(cfg, key))
        for preset, vals in varied.items():
            if len(vals) > 1:
                raise ConfigError(f"set: {e}: the claims of preset {preset} compare {key} across "
                                  f"its jobs ({', '.join(sorted(vals))}); one value for the "
                                  "whole study would change what they compare")
        for (preset, job), cfg in with_set.items():
            if _select(cfg, key) != want:
                raise ConfigError(f"set: {e} would have no effect: preset {preset}'s job "
                                  f"{' '.join(job) or '(its only one)'} sets {key} itself")


def _hydra_line(ex: Exception) -> str:
    from ..run.preflight import hydra_error_line

    return hydra_error_line(ex)


def make_plan(family_dict: dict, settings: dict, wanted_claims: Any = "all",
              thesis: dict | None = None, extra: Sequence[str] = ()) -> Plan:
    """The whole study, validated before anything runs: the family and its maps, the
    claims, every preset job composed with the study's seeds and episodes (ConfigError)."""
    from hydra import initialize_config_module

    fam = Family.of(family_dict)
    thesis = load_thesis() if thesis is None else thesis
    register_configs()
    presets_of = {c.get("experiment", "") for c in thesis.get("claims", [])}
    extra = check_set(extra)
    own = [f"seeds={settings['seeds']}", f"seed={settings['seed']}",
           f"episodes={settings['episodes']}", "plots=false", "progress=false"]
    common = [*own, *extra]
    configs: list[Config] = []
    index: dict[str, int] = {}
    jobs: list[PresetJob] = []
    with own_hydra(), initialize_config_module(config_module="apfcli.conf", version_base="1.3"):
        try:  # which preset runs on which setup: the claims a family may judge
            setups = {p: preset_setup(p) for p in sorted(presets_of) if p}
        except Exception as ex:  # noqa: BLE001 — a preset that fails to compose
            raise ConfigError(_hydra_line(ex)) from ex
        claims = select_claims(thesis, wanted_claims, setups, fam)
        compose = _Composer(common)
        bare = _Composer(own) if extra else None
        with_set: dict = {}
        without: dict = {}
        for preset in dict.fromkeys(c["experiment"] for c in claims):
            for num, job in enumerate(preset_sweep(preset)):
                try:
                    cfg = compose(preset, job)
                    if bare is not None:
                        with_set[(preset, tuple(job))] = cfg
                        without[(preset, tuple(job))] = bare(preset, job)
                        check_dicts(cfg, extra)
                    validate(cfg)
                except ConfigError as e:
                    raise ConfigError(f"{e} (preset {preset}, job {' '.join(job)})") from e
                except Exception as ex:  # noqa: BLE001 — Hydra's and OmegaConf's own errors
                    raise ConfigError(f"{_hydra_line(ex)} (preset {preset})") from ex
                plain = to_plain(cfg)
                key = json.dumps({k: v for k, v in plain.items() if k != "setup"}, sort_keys=True)
                if key not in index:
                    group = json.dumps([{k: plain[k] for k in WORLD_KEYS},
                                        repr(shared_of(cfg))], sort_keys=True)
                    index[key] = len(configs)
                    configs.append(Config(plain, agent_specs(cfg), shared_of(cfg), group))
                jobs.append(PresetJob(preset, num, list(job), index[key]))
        if extra:
            _set_effects(extra, with_set, without, _compose(extra))
    plan = Plan(fam, dict(family_dict), dict(settings), thesis, claims, configs, jobs)
    plan.maps = sample_many(fam, int(settings["maps"]), int(settings["map_seed"]))
    return plan
