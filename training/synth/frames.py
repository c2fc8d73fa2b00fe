"""``webeyetrack synth frames``: random renders as PNG files plus ``labels.jsonl``."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
from tqdm import tqdm

from .scene import CameraRanges, FrameSampler


def write_frames(
    out: Path,
    n: int,
    seed: int = 0,
    n_subjects: int = 60,
    width: int = 640,
    height: int = 480,
    focal_px: float | None = None,
    degradation: float = 1.0,
    blink_prob: float = 0.05,
    progress: bool = True,
) -> Path:
    """Render ``n`` frames into ``out`` (``000000.png``, ...) and ``out/labels.jsonl`` (one JSON
    object per frame, fields in docs/synth/README.md). Returns the labels path."""
    if n <= 0:
        raise ValueError("n must be positive")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    sampler = FrameSampler(
        seed=seed,
        n_subjects=n_subjects,
        cameras=CameraRanges(sizes=((width, height),)),
        focal_px=focal_px,
        degradation=degradation,
        blink_prob=blink_prob,
    )
    path = out / "labels.jsonl"
    with path.open("w") as f:
        for i in tqdm(range(n), desc="synth frames", unit="frame", disable=not progress):
            name = f"{i:06d}.png"
            img, lab, _ = sampler.sample(frame=name)
            cv2.imwrite(str(out / name), cv2.cvtColor(img, cv2.COLOR_RGB2BGR))
            f.write(json.dumps(lab, separators=(",", ":")) + "\n")
    return path
