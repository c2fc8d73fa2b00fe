"""One table and one plot of several runs' session benchmarks (issue #13: identity generalisation).

Reads the JSON that ``benchmarks/calibration_correction.py --out`` wrote for each run and prints, per
run, the accuracy of each dot's mean answer (cm) on the calibration dots (what personalisation has
just seen), the validation dots with the head still and the same dots after the head moved, for
no output correction and for a fixed one (``--correction``, default the shipped ridges, "gain
0.003") and for the run's own best; then the ratio final / calibration, pooled and the worst
session. The plot draws the same (one group of bars per run).

    .venv/bin/python benchmarks/identity_report.py "NAME=RUN/sessions.json" ... [--correction "gain 0.003"]
        [--out docs/training/identity_split/sessions.md] [--png docs/training/identity_split/sessions.png]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np


def summary(path: Path, correction: str) -> dict:
    d = json.loads(Path(path).read_text())
    rows = d["sessions"]
    out = {"sessions": len(rows), "identity": d.get("identity"), "best": d["best"],
           "subjects": [r["subject"] for r in rows], "screens": sorted({r["screen"] for r in rows})}
    for label, name in (("none", "none"), ("fixed", correction), ("best", d["best"])):
        cal = np.array([r["calibration"][name] for r in rows])
        still = np.array([r["still"][name] for r in rows])
        moved = np.array([r["moved"][name] for r in rows])
        ratio = moved / cal
        out[label] = {"correction": name, "calibration": float(np.nanmean(cal)), "still": float(np.nanmean(still)),
                      "moved": float(np.nanmean(moved)), "ratio_pooled": float(np.nanmean(moved) / np.nanmean(cal)),
                      "ratio_worst": float(np.nanmax(ratio)), "k0_moved": float(np.nanmean([r["k"][name]["0"][1] for r in rows]))}
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("runs", nargs="+", metavar="NAME=SESSIONS_JSON")
    ap.add_argument("--correction", default="gain 0.003", help="a row of calibration_correction.py's grid")
    ap.add_argument("--out", help="also write the table (markdown) here")
    ap.add_argument("--png", help="also draw it here")
    a = ap.parse_args()
    runs = []
    for spec in a.runs:
        name, sep, path = spec.partition("=")
        if not sep:
            ap.error(f"expected NAME=SESSIONS_JSON, got {spec!r}")
        try:
            runs.append((name, summary(Path(path), a.correction)))
        except (OSError, KeyError, ValueError) as exc:
            print(f"error: {path}: {exc}", file=sys.stderr)
            return 2
    lines = ["| run | sessions (faces; screens) | correction | calibration dots | head still | final dots (head moved) "
             "| final / calibration pooled (worst session) | k = 0, head moved |", "|---|---|---|---|---|---|---|---|"]
    for name, s in runs:
        faces = f"{s['sessions']} ({s['identity'] or 'both identities'}; {', '.join(s['screens'])})"
        for label in ("none", "fixed", "best"):
            c = s[label]
            if label == "best" and c["correction"] == s["fixed"]["correction"]:
                continue
            tag = {"none": "none", "fixed": c["correction"], "best": f"{c['correction']} (run's best)"}[label]
            lines.append(f"| {name} | {faces} | {tag} | {c['calibration']:.2f} | {c['still']:.2f} | {c['moved']:.2f} | "
                         f"{c['ratio_pooled']:.2f} ({c['ratio_worst']:.2f}) | {c['k0_moved']:.2f} |")
    text = "\n".join(lines)
    print(text)
    if a.out:
        Path(a.out).parent.mkdir(parents=True, exist_ok=True)
        Path(a.out).write_text(text + "\n")
    if a.png:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(max(6, 1.6 * len(runs) + 2), 4))
        x = np.arange(len(runs))
        for j, (key, colour) in enumerate((("calibration", "#4c72b0"), ("still", "#55a868"), ("moved", "#c44e52"))):
            ax.bar(x + (j - 1) * 0.26, [s["fixed"][key] for _, s in runs], 0.26, color=colour,
                   label={"calibration": "calibration dots", "still": "head still", "moved": "head moved (final)"}[key])
        ax.set_xticks(x, [n for n, _ in runs], fontsize=8)
        ax.set_ylabel("cm (each dot's mean answer)")
        ax.set_title(f"9-dot calibration + output correction '{a.correction}'", fontsize=10)
        ax.legend(fontsize=8)
        ax.grid(axis="y", alpha=0.3)
        fig.tight_layout()
        Path(a.png).parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(a.png, dpi=110)
    return 0


if __name__ == "__main__":
    sys.exit(main())
