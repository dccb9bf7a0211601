"""The run machinery: what turns a command line or a Python call into a run directory.

    cli.py            `apf`, the Hydra entry point: check, train, write (docs/model.md §9)
    preflight.py      a whole command line checked before Hydra runs (every job of a sweep)
    config.py         the Hydra schema, `validate`, `from_dict` (§9, §12)
    overrides.py, override_checks.py, hydra_errors.py
                      Hydra's override grammar, overrides it would not run as written, one
                      line for its exceptions
    limits.py         a job's memory and moves estimated from its config, refused if too big
    training.py       one config trained: config -> world -> trainer -> metrics (§5.5)
    feed.py           one training pool for many jobs (a sweep, a reproduction, a study)
    rundir.py, verify.py, lock.py, guard.py, signals.py
                      the run directory: what it holds, checked before it is read, one
                      writer at a time, stopped cleanly on SIGINT/SIGTERM (§8, §9)
    ui/               what a person sees: help, consoles, progress, tables

It sits above the world, the agent, the learner, the measures, the loggers and the figures
(none of them imports it) and below the reports, Gymnasium and the launchers. Nothing is
imported here: `apf --help` pays only for what it shows.
"""
