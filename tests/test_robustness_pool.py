"""apf-robustness feeds one training pool with every map of a study: each map's result is
written the moment its last agent is done, so a study stopped by a signal keeps every
finished map and `resume=true` studies only the rest; and the progress is one line over
the whole pool's agent-moves with the maps done."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

ROBUSTNESS = str(Path(sys.executable).with_name("apf-robustness"))
ENV = {k: v for k, v in os.environ.items() if k not in ("HYDRA_FULL_ERROR",)}
MAPS = 6
# three configs (κ = 14, 18, 25) of one seed a map; one pool process, so maps finish one by
# one while the pool trains the others
ARGS = ["family=setup3", f"maps={MAPS}", "seeds=1", "episodes=2000", "workers=1", "plots=false",
        "claims=[setup3_path_through_gap]"]


def test_a_stopped_study_keeps_its_finished_maps_and_resume_does_the_rest(tmp_path):
    out = tmp_path / "study"
    p = subprocess.Popen([ROBUSTNESS, *ARGS, "progress=true", f"out={out}"], cwd=tmp_path,
                         env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    t0 = time.monotonic()
    while not list((out / "maps").glob("*.json")):
        assert p.poll() is None and time.monotonic() - t0 < 240, p.communicate()
        time.sleep(0.02)
    p.send_signal(signal.SIGTERM)
    _, err = p.communicate(timeout=120)
    assert p.returncode != 0 and "Traceback" not in err, err
    assert "agent-moves" in err and f"/{MAPS} maps" in err  # one line over the pool
    kept = {f.name: f.read_bytes() for f in (out / "maps").glob("*.json")}
    assert 1 <= len(kept) < MAPS, sorted(kept)
    assert all(json.loads(b)["complete"] is True for b in kept.values())
    again = subprocess.run([ROBUSTNESS, *ARGS, "progress=false", "resume=true", f"out={out}"],
                           cwd=tmp_path, env=ENV, capture_output=True, text=True, timeout=600)
    assert again.returncode == 0, again.stderr
    assert f"{MAPS} maps ({len(kept)} done)" in again.stderr
    files = {f.name: f.read_bytes() for f in (out / "maps").glob("*.json")}
    assert len(files) == MAPS and all(files[n] == b for n, b in kept.items())


def _untimed(path: Path) -> dict:
    """A map file but for its times (and the digest over them)."""
    r = json.loads(path.read_text())
    for k in ("train_s", "wall_s", "digest"):
        r.pop(k)
    return r


def test_a_study_cut_after_its_first_block_keeps_it_and_resumes_to_the_same_bytes(tmp_path):
    """The maps enter the pool block by block in map order (one pool slot: a block is one
    map of three agents here), so a study cut as its first block is written holds exactly
    that block's maps; studying the rest gives the map files of an uncut study."""
    from apfcli.robustness import runner
    from apfcli.robustness.plan import make_plan

    fam = yaml.safe_load((Path(__file__).resolve().parents[1] / "conf" / "mapfamily"
                          / "setup3.yaml").read_text())
    plan = make_plan(fam, {"maps": 4, "map_seed": 0, "seeds": 1, "seed": 0, "episodes": 12,
                           "set": []}, ["setup3_path_through_gap"])
    whole, cut = tmp_path / "whole", tmp_path / "cut"
    runner.run_maps(plan, whole, [0, 1, 2, 3], 1, width=1)
    written: list = []

    def stop_after_first(r: dict) -> None:
        written.append(r["index"])
        raise KeyboardInterrupt
    with pytest.raises(KeyboardInterrupt):
        runner.run_maps(plan, cut, [0, 1, 2, 3], 1, on_done=stop_after_first, width=1)
    assert written == [0] and sorted(runner.done_maps(cut)) == [0]
    runner.run_maps(plan, cut, [i for i in range(4) if i not in runner.done_maps(cut)], 1,
                    width=1)
    names = sorted(p.name for p in (whole / "maps").glob("*.json"))
    assert len(names) == 4 and names == sorted(p.name for p in (cut / "maps").glob("*.json"))
    for n in names:
        assert _untimed(whole / "maps" / n) == _untimed(cut / "maps" / n), n
