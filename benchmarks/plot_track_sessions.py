"""Draw a ``benchmarks/track_sessions.mjs`` report: per session and model, the accuracy on the
calibration dots, on the 5 dots with the head still and on the same dots after the head moved.

    .venv/bin/python benchmarks/plot_track_sessions.py REPORT.json [--out REPORT.png] [--label PATH=NAME ...]

One panel per phase; bars are models side by side, the dashed lines their means over sessions.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

PHASES = (("calibration", "calibration dots"), ("still", "head still"), ("moved", "after the head moved"))


def load(path: Path) -> tuple[list[str], list[str], dict[str, np.ndarray]]:
    """(session names, model paths, phase -> array sessions x models of cm, NaN where missing)."""
    rep = json.loads(path.read_text())
    sessions = rep.get("sessions") or []
    if not sessions:
        raise SystemExit(f"{path}: no sessions in this report")
    models = list(rep.get("models") or sessions[0]["models"].keys())
    out = {}
    for key, _ in PHASES:
        a = np.full((len(sessions), len(models)), np.nan)
        for i, s in enumerate(sessions):
            for j, m in enumerate(models):
                v = (s["models"].get(m) or {}).get(key)
                a[i, j] = np.nan if v is None else float(v)
        out[key] = a
    return [s["name"] for s in sessions], models, out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("report", type=Path)
    ap.add_argument("--out", type=Path, help="PNG to write (default: the report's name with .png)")
    ap.add_argument("--label", action="append", default=[], help="PATH=NAME: the legend's name of the model whose path ends with PATH")
    a = ap.parse_args(argv)
    names, models, data = load(a.report)
    labels = dict(x.split("=", 1) for x in a.label)
    def label(m: str) -> str:  # a --label PATH matches a model whose path ends with it
        hits = [v for k, v in labels.items() if m.rstrip("/").endswith(k.rstrip("/"))]
        return hits[0] if hits else "/".join(Path(m).parts[-2:])

    shown = [label(m) for m in models]
    short = [n.split("-30fps")[0] for n in names]
    fig, axes = plt.subplots(len(PHASES), 1, figsize=(max(8, 0.7 * len(names) * len(models) / 2 + 4), 9), sharex=True)
    width = 0.8 / len(models)
    x = np.arange(len(names))
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for ax, (key, title) in zip(axes, PHASES, strict=True):
        for j, label in enumerate(shown):
            v = data[key][:, j]
            c = colors[j % len(colors)]
            m = float(np.mean(v[np.isfinite(v)])) if np.isfinite(v).any() else None
            ax.bar(x + (j - (len(models) - 1) / 2) * width, v, width, color=c,
                   label=f"{label} (mean {m:.2f})" if m is not None else f"{label} (no figures)")
            if m is not None:
                ax.axhline(m, color=c, linestyle="--", linewidth=1)
        ax.set_ylabel("cm")
        ax.set_title(f"{title}: accuracy of each dot's mean answer")
        ax.legend(fontsize=8, loc="upper left")
        ax.grid(axis="y", alpha=0.3)
    axes[-1].set_xticks(x, short, rotation=30, ha="right", fontsize=8)
    fig.suptitle(f"{a.report.name}: {len(names)} sessions through webeyetrack track")
    fig.tight_layout()
    out = a.out or a.report.with_suffix(".png")
    fig.savefig(out, dpi=110)
    print(out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
