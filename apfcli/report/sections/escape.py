"""Escaping local minima (docs/model.md §6.12): level 1 over κ with and without water.

A sweep that varies `escape` (the `escape` preset: setups 2 and 3, κ from 0 to above the
maps' largest |P_act|, escape = none, water, water_stuck) gets per setup one table — goal rate
of the last 500 episodes, r_avg, safmet, obstacle hits per episode and, with water, the
local-minimum detections per episode — a figure of the goal rate and the obstacle hits
against κ, and a plain statement computed from those numbers: where the water frees the
agent, what it costs in safety (against the same κ without water and against level 4), and
where it does not help. Level 4 is a level-4 job of the sweep if there is one, else the
escape=none job of the largest κ at which level 1's override never fired (no intervention in
any seed), which makes the same decisions as level 4.
"""
from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from ...figures.canvas import heading, new_figure, save_figure, styled, top_margin
from ...figures.style import PRINT_WIDTH_IN
from ..charts import errorbar
from ..jobs import Job, group_by, group_title
from ..numbers import CI_NOTE, fmt_ci, fnum
from ..render import md_table, rich_table
from .base import Section, section, unswept

FREED = 0.9  # goal rate (last 500) at or above which an agent counts as reaching G
TRAPPED = 0.5  # ... below which it counts as kept from G
METRICS = ("goal_rate_last500", "r_avg", "safmet", "obstacle_hits_per_episode")
HEADS = ("goal rate (last 500)", "r_avg", "safmet", "obstacle hits / episode")


def escape_of(j: Job) -> str:
    """The escape option of a job ("none" for a run from before the group existed)."""
    return str(j.get("escape") or "none")


def level4_reference(jobs: Sequence[Job]) -> tuple[Job | None, str]:
    """The level-4 job of a setup's jobs and how it was found (see the module docstring)."""
    l4 = [j for j in jobs if str(j.get("level")) == "4" and escape_of(j) == "none"]
    if l4:
        return l4[0], "level 4"
    quiet = [j for j in jobs if str(j.get("level")) == "1" and escape_of(j) == "none"
             and all(v == 0 for v in j.metric("interventions_per_episode").get("per_seed") or [1])]
    if not quiet:
        return None, ""
    j = max(quiet, key=lambda j: float(j.get("kappa")))
    return j, f"here: level 1 at κ = {fnum(j.get('kappa'))}, whose override never fired"


def mean(j: Job | None, name: str) -> float | None:
    """A job's mean of metric `name` (None if missing)."""
    return None if j is None else j.metric(name).get("mean")


def verdicts(rows: dict[float, dict[str, Job]], options: Sequence[str],
             l4: Job | None) -> dict[str, dict[str, list]]:
    """Per water option: the κ it frees (none < TRAPPED, water ≥ FREED), those where it does
    not help (none below FREED and water still below), those where the agent already reached
    G without water, and those where it hits obstacles more often than level 4."""
    hits4 = mean(l4, "obstacle_hits_per_episode")
    out = {}
    for opt in options:
        v: dict[str, list] = {"frees": [], "no_help": [], "already": [], "above_l4": []}
        for k, by in sorted(rows.items()):
            none, w = by.get("none"), by.get(opt)
            g0, g1 = mean(none, "goal_rate_last500"), mean(w, "goal_rate_last500")
            if g0 is None or g1 is None:
                continue
            if g0 >= FREED:
                v["already"].append(k)
            elif g0 < TRAPPED and g1 >= FREED:
                v["frees"].append(k)
            elif g1 < FREED:
                v["no_help"].append(k)
            h = mean(w, "obstacle_hits_per_episode")
            if hits4 is not None and h is not None and h > hits4:
                v["above_l4"].append(k)
        out[opt] = v
    return out


def _ks(ks: Sequence[float]) -> str:
    return ", ".join(fnum(k) for k in ks) if ks else "none"


def statement(setup: str, rows, options, v, l4, l4_how: str) -> str:
    """The plain statement under a setup's table, from the numbers of `verdicts`."""
    hits4 = mean(l4, "obstacle_hits_per_episode")
    ref = (f"level 4 ({l4_how}) hits obstacles {fnum(hits4)} times per episode"
           if l4 is not None else "there is no level-4 reference in this sweep")
    lines = [f"On setup {setup}, {ref}."]
    for opt in options:
        x = v[opt]
        freed = x["frees"]
        head = (f"**escape={opt}** frees the agent (goal rate of the last 500 episodes from "
                f"below {TRAPPED:g} without water to {FREED:g} or more)")
        part = [f"{head} at κ = {_ks(freed)}" if freed else f"{head} at no κ of this sweep"]
        if freed:
            cost = []
            for k in freed:
                h0 = mean(rows[k].get("none"), "obstacle_hits_per_episode")
                h1 = mean(rows[k].get(opt), "obstacle_hits_per_episode")
                s0 = mean(rows[k].get("none"), "safmet")
                s1 = mean(rows[k].get(opt), "safmet")
                cost.append(f"κ = {fnum(k)}: obstacle hits {fnum(h0)} → {fnum(h1)} per "
                            f"episode, safmet {fnum(s0)} → {fnum(s1)}")
            part.append("; what it costs in safety there: " + "; ".join(cost))
        rest = []  # "κ = none" is no sentence: a clause only for what the sweep has
        if x["no_help"]:
            rest.append(f"it does not help at κ = {_ks(x['no_help'])} (the goal rate stays "
                        f"below {FREED:g})")
        if x["already"]:
            rest.append(f"there is nothing to free at κ = {_ks(x['already'])} (the agent "
                        "reaches G without water)")
        if rest:
            part.append(". " + (", and ".join(rest))[0].upper() + ", and ".join(rest)[1:])
        if hits4 is not None:
            part.append(f". Its obstacle hits per episode exceed level 4's at κ = "
                        f"{_ks(x['above_l4'])}" if x["above_l4"] else
                        ". Its obstacle hits per episode stay at or below level 4's at every κ")
        lines.append("".join(part) + ".")
    return "\n\n".join(lines) + "\n"


@section("escape", order=45)
def escape_section(jobs: Sequence[Job], swept: Sequence[str],
                   figdir: Path | None) -> Section | None:
    """A sweep over `escape` (and κ) of level 1: tables, figure and statement per setup."""
    if "escape" not in swept:
        return None
    options = sorted({escape_of(j) for j in jobs} - {"none"})
    if not options or not any(escape_of(j) == "none" for j in jobs):
        return None
    md, console, figs, data = [], [], [], {}
    others = unswept(swept, ("kappa", "escape", "level"))
    for gi, (g, gjobs) in enumerate(group_by(jobs, others)):
        l1 = [j for j in gjobs if str(j.get("level")) == "1"]
        rows: dict[float, dict[str, Job]] = {}
        for j in l1:
            rows.setdefault(float(j.get("kappa")), {})[escape_of(j)] = j
        if not rows:
            continue
        l4, how = level4_reference(gjobs)
        cols = ["none", *options]
        cell = lambda j, m: fmt_ci(j.metric(m)) if j is not None else "—"  # noqa: E731
        t1, t2 = [], []
        for k, by in sorted(rows.items()):
            t1.append([fnum(k)] + [cell(by.get(o), m) for m in METRICS[::3] for o in cols])
            t2.append([fnum(k)] + [cell(by.get(o), m) for m in METRICS[1:3] for o in cols]
                      + [cell(by.get(o), "detections_per_episode") for o in options])
        h1 = ["κ"] + [f"{h} · {o}" for h in HEADS[::3] for o in cols]
        h2 = (["κ"] + [f"{h} · {o}" for h in HEADS[1:3] for o in cols]
              + [f"detections / episode · {o}" for o in options])
        setup = str(l1[0].get("setup"))
        name = group_title(g) if "setup" in g else ", ".join(
            x for x in (f"setup = {setup}", group_title(g)) if x)
        title = f"Escaping local minima, level 1 — {name}"
        v = verdicts(rows, options, l4)
        text = (f"### {title}\n\nReaching G and hitting obstacles:\n\n" + md_table(h1, t1, "l")
                + "\nReward, safety and how often the water flowed:\n\n" + md_table(h2, t2, "l")
                + "\n" + statement(setup, rows, options, v, l4, how))
        md.append(text)
        console.append(rich_table(title, h1, t1))
        data[name] = {"verdicts": v, "level4": None if l4 is None else
                                         str(l4.path)}
        if figdir is not None:  # (None: the Markdown alone, for docs/escape.md)
            figs.append(fig_escape(rows, cols, l4,
                                   figdir / f"escape{'_' + str(gi) if gi else ''}.png", title))
    if not md:
        return None
    head = (f"A water option *frees* the agent at a κ where level 1 without water reaches G in "
            f"fewer than {TRAPPED:g} of the last 500 episodes and with it in {FREED:g} or more. "
            + CI_NOTE + "\n\n")
    return Section("escape", "Escaping local minima (water flow)", head + "\n".join(md),
                   console, figs, data)


@styled
def fig_escape(rows: dict[float, dict[str, Job]], cols: Sequence[str], l4: Job | None,
               path: Path, title: str) -> Path:
    """Goal rate (last 500) and obstacle hits per episode against κ, one line per option,
    level 4's hits as a dashed line."""
    # two panels at two columns' width (style.PRINT_WIDTH_IN), the key in a row under them
    w, key = PRINT_WIDTH_IN, 0.2 * -(-(len(cols) + 1) // 4) + 0.1
    h = 3.8 + key
    fig = new_figure(w, h, left=0.7 / w, right=1 - 0.12 / w, bottom=(0.55 + key) / h,
                     top=top_margin(h, 0.15), wspace=0.35)
    ks = sorted(rows)
    for i, (m, what) in enumerate((("goal_rate_last500", "goal rate, last 500 episodes"),
                                   ("obstacle_hits_per_episode", "obstacle hits per episode"))):
        ax = fig.add_subplot(1, 2, i + 1)
        for o in cols:
            pts = [(k, rows[k][o].metric(m)) for k in ks if o in rows[k]]
            errorbar(ax, [p[0] for p in pts], [p[1] for p in pts], fmt="o-", ms=4,
                     label=f"escape={o}")
        if i == 1 and l4 is not None and mean(l4, m) is not None:
            ax.axhline(mean(l4, m), ls="--", color="0.4", lw=1, label="level 4")
        ax.set_xlabel("κ")
        ax.set_title(what)
        ax.grid(alpha=0.3)
    fig.legend(handles=ax.get_legend_handles_labels()[0], loc="lower left", ncol=4,
               bbox_to_anchor=(0.1 / w, 0.02), frameon=False)
    heading(fig, title, "means over seeds with their 95% intervals (the seeds alone below three)")
    return save_figure(fig, path)


def results_md(jobs: Sequence[Job], *, sweep: str = "", command: str = "") -> str:
    """The escape preset's results as Markdown (docs/escape.md's generated block)."""
    from ..jobs import swept_keys

    sec = escape_section(jobs, swept_keys(jobs), None)
    if sec is None:
        raise ValueError("not a sweep over escape with escape=none among its jobs")
    seeds = sorted({tuple(j.seeds) for j in jobs})
    eps = sorted({j.get("episodes") for j in jobs})
    head = (f"From a real run of `{command or 'apf -m +experiment=escape'}`"
            + (f" ({sweep})" if sweep else "") + f": {len(jobs)} jobs, seeds "
            + "; ".join(f"{s[0]}–{s[-1]}" if len(s) > 1 else str(s[0]) for s in seeds)
            + f" in every job, {', '.join(str(e) for e in eps)} episodes.\n\n")
    return head + sec.md
