"""Quality plots as PNG bytes (matplotlib, Agg backend): validation errors, gaze over time and a
gaze heatmap over a stimulus. Axes are in normalised screen coordinates as the participant saw
the screen (+x right, +y down, so the y axis is drawn inverted)."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:  # pandas is imported where used: it costs ~0.5 s of server start-up
    import pandas as pd

import io
from pathlib import Path

import numpy as np
from webeyetrack.server.schemas import ValidationSummary


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    _plt().close(fig)
    return buf.getvalue()


def _screen_axes(ax, aspect: float) -> None:
    ax.set_xlim(-0.55, 0.55)
    ax.set_ylim(0.55, -0.55)
    ax.add_patch(_plt().Rectangle((-0.5, -0.5), 1, 1, fill=False, lw=1, color="0.5"))
    ax.set_aspect(1.0 / aspect)
    ax.set_xlabel("x (normalised, +right)")
    ax.set_ylabel("y (normalised, +down)")


def validation_png(summary: ValidationSummary, validation: dict) -> bytes:
    plt = _plt()
    aspect = summary.screen_width_cm / summary.screen_height_cm
    fig, ax = plt.subplots(figsize=(8, 8 / aspect + 0.8))
    for p, raw in zip(summary.points, validation["points"], strict=True):
        xy = np.array([[s["x"], s["y"]] for s in raw["samples"]]).reshape(-1, 2)
        ax.scatter(xy[:, 0], xy[:, 1], s=3, alpha=0.3, color="tab:blue")
        ax.plot(p.target_x, p.target_y, "k+", ms=14, mew=2)
        if p.mean_x is not None:
            ax.plot([p.target_x, p.mean_x], [p.target_y, p.mean_y], "r-", lw=1.5)
            ax.plot(p.mean_x, p.mean_y, "ro", ms=5)
            ax.annotate(f"{p.accuracy_deg:.2f}°", (p.target_x, p.target_y), textcoords="offset points",
                        xytext=(6, -10), fontsize=9)
    _screen_axes(ax, aspect)
    acc = "n/a" if summary.accuracy_deg is None else f"{summary.accuracy_deg:.2f}° ({summary.accuracy_cm:.2f} cm)"
    prec = "n/a" if summary.precision_rms_s2s_deg is None else f"{summary.precision_rms_s2s_deg:.2f}°"
    ax.set_title(f"Validation: accuracy {acc}, precision RMS-S2S {prec}\n"
                 f"screen {summary.screen_width_cm:.1f}x{summary.screen_height_cm:.1f} cm"
                 f"{' (assumed)' if summary.screen_size_assumed else ''}, distance {summary.viewing_distance_cm:.0f} cm",
                 fontsize=10)
    fig.tight_layout()
    return _png(fig)


def timeline_png(samples: pd.DataFrame, markers: pd.DataFrame, valid: pd.Series) -> bytes:
    plt = _plt()
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(10, 5), sharex=True)
    t = samples["t_ms"].to_numpy() / 1000.0
    for ax, col in ((ax1, "x"), (ax2, "y")):
        v = samples[col].where(valid).to_numpy(dtype=float)
        ax.plot(t, v, lw=0.8)
        ax.set_ylabel(f"{col} (normalised)")
        ax.set_ylim(-0.6, 0.6)
        lost = ~valid.to_numpy()
        if lost.any():
            ax.fill_between(t, -0.6, 0.6, where=lost, color="0.85", step="mid", label="no gaze")
        for m in markers.itertuples():
            ax.axvline(m.t_ms / 1000.0, color="tab:red" if m.kind.startswith("stimulus") else "0.6", lw=0.7)
    ax2.invert_yaxis()
    ax2.set_xlabel("time (s since session start)")
    ax1.set_title("Gaze over time (red lines: stimulus markers, grey: other markers / no gaze)", fontsize=10)
    fig.tight_layout()
    return _png(fig)


def contain_rect(img_w: int, img_h: int, scr_w: int, scr_h: int) -> tuple[float, float, float, float]:
    """Where an image shown with CSS ``object-fit: contain`` lands, in normalised screen coordinates
    (left, right, top, bottom)."""
    scale = min(scr_w / img_w, scr_h / img_h)
    w, h = img_w * scale / scr_w, img_h * scale / scr_h
    return -w / 2, w / 2, -h / 2, h / 2


def heatmap_png(xy: np.ndarray, title: str, screen: dict, image_path: Path | None = None,
                bins: int = 64, sigma_bins: float = 1.5) -> bytes:
    from scipy.ndimage import gaussian_filter

    plt = _plt()
    scr_w, scr_h = int(screen.get("width_px", 1920)), int(screen.get("height_px", 1080))
    aspect = scr_w / scr_h
    fig, ax = plt.subplots(figsize=(9, 9 / aspect + 0.8))
    ax.set_facecolor("black")
    if image_path is not None and image_path.exists():
        from PIL import Image

        with Image.open(image_path) as im:
            img = np.asarray(im.convert("RGB"))
        left, right, top, bottom = contain_rect(img.shape[1], img.shape[0], scr_w, scr_h)
        ax.imshow(img, extent=(left, right, bottom, top))
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    if len(xy):
        hist, xe, ye = np.histogram2d(xy[:, 0], xy[:, 1], bins=bins, range=[[-0.5, 0.5], [-0.5, 0.5]])
        hist = gaussian_filter(hist, sigma_bins)
        masked = np.ma.masked_less_equal(hist.T, hist.max() * 0.05)
        ax.imshow(masked, extent=(-0.5, 0.5, 0.5, -0.5), cmap="inferno", alpha=0.6, interpolation="bilinear")
    _screen_axes(ax, aspect)
    ax.set_title(f"{title} ({len(xy)} gaze samples)", fontsize=10)
    fig.tight_layout()
    return _png(fig)
