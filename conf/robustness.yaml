# apf-robustness: the thesis' claims measured across a map family (docs/robustness.md).
#     apf-robustness family=setup1 maps=64 seeds=8 out=outputs/robustness/setup1
# `family=NAME` chooses conf/mapfamily/NAME.yaml (the `mapfamily` group). Every other key:
# docs/robustness.md; the schema is apfcli/robustness/cli.py (RobustnessConf).
defaults:
  - robustness_schema
  - mapfamily: setup1
  - override hydra/job_logging: none
  - override hydra/hydra_logging: none
  - _self_

maps: 64          # distinct maps of the family (generator seeds map_seed, map_seed + 1, ...)
map_seed: 0
seeds: 8          # training seeds per config: seed, ..., seed + seeds - 1, on every map;
                  # 8 lets every claim's test reach α (docs/robustness.md, Power)
seed: 0
episodes: 2500
claims: all       # all: every claim whose preset runs on the family's setup; or [id, ...]
set: []           # extra apf overrides for every config, e.g. [max_steps=60]
out: outputs/robustness/${mapfamily.name}
resume: false     # true: keep the maps DIR/maps/ already holds for this same study
workers: 0        # processes over maps; 0 = one per CPU, at most one per 256 agents
progress: true
plots: true       # the gallery and the forest plot of the effects
shard: null       # in a multirun: this job's maps are those with index % shards == shard
shards: 8         # -m without shard=...: shard=range(shards), one job per shard

hydra:
  help:
    app_name: apf-robustness
    template: |-
      apf-robustness: the thesis' claims measured across a map family (docs/robustness.md)

        apf-robustness family=setup1 maps=64 seeds=8 out=DIR [key=value ...]
        apf-robustness -m family=setup1 maps=200 shards=20 hydra/launcher=submitit_slurm

      family=NAME: a map family, conf/mapfamily/NAME.yaml (apf --list families; family=X is mapfamily=X)
      claims=all or [id,...]; resume=true continues a study in out=DIR

      == Config ==
      $CONFIG
  run:
    dir: ${out}
  sweep:
    dir: ${out}/shards
    subdir: ${hydra.job.num}
  job:
    chdir: false
  callbacks:
    robustness:   # after a multirun (every shard done): robustness.json, ROBUSTNESS.md
      _target_: apfcli.robustness.cli.Aggregate
