"""`apf-report --thesis ROOT`: REPORT.md, the comparison of the preset sweeps with the thesis."""
from __future__ import annotations

import json
import os
from datetime import datetime
from pathlib import Path
from typing import Any

from ..jobs import ReportError
from ..numbers import CI_NOTE
from ..render import md_table, rich_table, write_text
from .claims import evaluate_claims
from .context import PRESETS, ThesisContext, load_thesis
from .provenance import provenance, provenance_md
from .qspread import qspread_section
from .tables import (
    absolute_md,
    thesis_kappa,
    thesis_paper_agreement,
    thesis_setups,
    thesis_table71,
    thesis_table72,
)
from .verdicts import claims_md, write_claims_json


def thesis_report(root: Path | str, *, console=None, timing: dict | None = None) -> Path:
    """Compare the preset sweeps under ROOT with the thesis; write ROOT/REPORT.md, figures/."""
    root = Path(root)
    if not root.is_dir():
        raise ReportError(f"{root}: no such directory")
    thesis = load_thesis()
    ctx = ThesisContext(root, thesis)
    if len(ctx.missing) == len(PRESETS):
        raise ReportError(f"{root}: none of the preset sweeps ({', '.join(PRESETS)}) has a "
                          "complete run; run `make reproduce-thesis` first")
    figdir = root / "figures"
    figdir.mkdir(parents=True, exist_ok=True)
    for old in (f for ext in ("png", "svg", "pdf") for f in figdir.glob(f"*.{ext}")):
        old.unlink()  # a previous report's figures, in whichever format
    if timing is None and (root / "timing.json").exists():
        try:
            timing = json.loads((root / "timing.json").read_text())
        except ValueError:
            timing = None
    t71, f71, c71 = thesis_table71(ctx, figdir)
    t72, f72, c72 = thesis_table72(ctx, figdir)
    tk, fk, ck = thesis_kappa(ctx, figdir)
    ts, fs, cs = thesis_setups(ctx, figdir)
    claims = evaluate_claims(ctx)
    qs_md, fq, _ = qspread_section(ctx, figdir)
    paper = thesis_paper_agreement(thesis)
    prov = provenance(ctx, root, timing)

    def figs_md(fs):
        return "".join(f"\n![{f.stem}](figures/{f.name})\n" for f in fs)

    md = ["# apf against the thesis\n",
          f"{thesis['source']}. The thesis' numbers and claims: `apfcli/report/thesis/data.yaml`; "
          f"the runs: the presets `conf/experiment/{{{','.join(PRESETS)}}}.yaml` under `{root}` "
          f"(one `apf -m +experiment=NAME` each, a `report.md` in each). Written by "
          f"`python -m apfcli.report --thesis` on {datetime.now().strftime('%Y-%m-%d %H:%M')}.\n",
          provenance_md(prov)]
    if timing:
        md.append(_timing_md(timing))
    if ctx.missing:
        md.append(f"**Missing sweeps:** {', '.join(ctx.missing)} (no complete runs).\n")
    md.append(CI_NOTE + " The claims are decided by rank tests on the per-seed values (their "
              "section says how); in the tables, ✓ marks a thesis value inside the toolkit's "
              "interval.\n")
    md.append("**Caveat on every comparison:** the thesis' maps are lost; setups 1–3 are "
              "reconstructions (docs/model.md §1), and α, γ and the number of runs behind Table 7.1 "
              "are not stated in the thesis. Absolute numbers are therefore not expected to match; "
              "the claims (the shape of the results) are what can be checked.\n")
    md.append(setup1_caveat(root))
    md.append(claims_md(ctx, claims))
    md.append(absolute_md(ctx))
    md.append("\n## Tables\n")
    md.append(t71 + figs_md(f71))
    md.append(t72 + figs_md(f72))
    md.append(tk + figs_md(fk))
    md.append(ts + figs_md(fs))
    md.append(qs_md + figs_md(fq))
    md.append("\n## The thesis' two versions of its tables\n\n"
              "Table 2 of the paper (Part I, §IV.A) and Table 7.1 are the same numbers. Table 3 of "
              "the paper (§IV.B) is Table 7.2 rounded; "
              + ("every cell agrees to the paper's rounding." if not paper else
                 "these cells disagree beyond rounding: " + "; ".join(paper) + ".") +
              " The chapter-7 values are used above.\n")
    out = root / "REPORT.md"
    write_text(out, "\n".join(md))
    write_claims_json(root / "claims.json", claims, thesis, prov)
    if console is not None:
        for t in [c71, *c72, *ck, *cs]:
            console.print(t)
        vt = rich_table("Thesis claims", ["claim", "section", "verdict"],
                        [[c["claim"], c["section"], v.verdict] for c, v in claims])
        console.print(vt)
        console.print(f"[dim]wrote[/] {out}, claims.json and {len(f71 + f72 + fk + fs + fq)} "
                      f"figure(s) in {figdir}",
                      highlight=False)
    return out


def setup1_caveat(root: Path) -> str:
    """The caveat on the setup-1 verdicts, with a link to how each claim fares on other maps."""
    docs = Path(__file__).resolve().parents[3] / "docs" / "robustness.md"
    try:
        link = f"[docs/robustness.md]({os.path.relpath(docs, Path(root).resolve())})"
    except ValueError:  # another drive (Windows): no relative path
        link = "docs/robustness.md"
    if not docs.parent.is_dir():  # an installed package: no docs beside it
        link = "docs/robustness.md in apf's repository"
    return ("**Caveat on the setup-1 verdicts:** setup 1's map was chosen as the simplest map "
            "on which the thesis' setup-1 findings hold (docs/model.md §1.4), so the verdicts of "
            "the claims on Table 7.1, Table 7.2 and Fig. 7.8 are partly true by construction: "
            "that the map was picked for them is why they hold, not evidence that they hold in "
            f"general. How each claim fares on other maps, where apf can measure it: {link} "
            "(`apf-robustness`).\n")


def _timing_md(t: dict[str, Any]) -> str:
    rows = [[name, f"{s:.0f} s"] for name, s in t.get("presets", {}).items()]
    return (f"**Wall time of `make reproduce-thesis`: {t.get('total_s', 0):.0f} s "
            f"({t.get('total_s', 0) / 60:.1f} min)** up to writing this report (its own few "
            f"seconds and the venv check of `make` aside"
            + ("; resumed: the last run's time only, which trained the jobs and maps an "
               "interrupted run had not written" if t.get("resumed") else "")
            + f"), with the {t.get('launcher', '?')} launcher"
            + (f", {t['parallel']} sweeps at a time" if t.get("parallel", 1) > 1 else "")
            + (f", extra overrides `{' '.join(t['overrides'])}`" if t.get("overrides") else "")
            + f", on {t.get('cpus', '?')} CPU(s), finished {t.get('finished', '?')}.\n\n"
            + md_table(["sweep", "wall time"], rows, "lr"))
