"""The Eye of the Typer dataset (Papoutsaki et al. 2018), Dot Test segments, after the authors'
synchronising extraction, in this layout:

    ROOT/P_01/ ...                          one folder per participant
        specs.json (optional)               {"screen_px": [w, h], "screen_cm": [w, h]}
        <video-stem>/                       one folder per extracted webcam video, e.g.
                                            1491423217564_3_-study-dot_test
            gazePredictions.csv             header + one row per frame: frameImageFile,
                                            frameTimeStamp, tobiiLeftEyeGazeX, tobiiLeftEyeGazeY,
                                            tobiiRightEyeGazeX, tobiiRightEyeGazeY, ... (Tobii gaze in
                                            0..1 display-area coordinates, +y down)
            <frame images named in the csv>

Only ``*dot_test*`` videos are used (9-point calibration/evaluation grids at the start and end of
the session). The normalised target is the mean of the two eyes' Tobii gaze minus 0.5; frames
where either eye's value is outside [0, 1] (Tobii lost the eye) are skipped. ``pose_group`` is the
index of the dot test within the session (0 = first, used for calibration in the paper).
"""

from __future__ import annotations

import csv
import json
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from .common import RawSample

DEFAULT_SCREEN_CM = (34.5, 19.4)  # the study laptops' 15.6-inch 16:9 panel
COLUMNS = ("frameImageFile", "tobiiLeftEyeGazeX", "tobiiLeftEyeGazeY", "tobiiRightEyeGazeX", "tobiiRightEyeGazeY")


def load_participant(pdir: Path, screen_cm=DEFAULT_SCREEN_CM) -> Iterator[RawSample]:
    pdir = Path(pdir)
    specs = pdir / "specs.json"
    if specs.is_file():
        screen_cm = json.loads(specs.read_text()).get("screen_cm", screen_cm)
    videos = sorted(p for p in pdir.iterdir() if p.is_dir() and "dot_test" in p.name
                    and (p / "gazePredictions.csv").is_file())
    n = 0
    for gi, vdir in enumerate(videos):
        with open(vdir / "gazePredictions.csv", newline="") as fh:
            reader = csv.DictReader(fh)
            missing = [c for c in COLUMNS if c not in (reader.fieldnames or [])]
            if missing:
                raise ValueError(f"{vdir / 'gazePredictions.csv'}: missing columns {missing}")
            for row in reader:
                g = np.array([float(row[c]) for c in COLUMNS[1:]])
                if not np.all((g >= 0) & (g <= 1)):
                    continue
                img = Path(row["frameImageFile"])
                yield RawSample(
                    dataset="eyeofthetyper", subject=pdir.name, frame_id=n,
                    target_norm=np.array([(g[0] + g[2]) / 2, (g[1] + g[3]) / 2]) - 0.5,
                    screen_cm=np.asarray(screen_cm, float),
                    image_path=img if img.is_absolute() else vdir / img.name,
                    pose_group=gi, extras={"video": vdir.name},
                )
                n += 1


def load(root: str | Path, **kw) -> Iterator[RawSample]:
    parts = sorted(p for p in Path(root).glob("P_*") if p.is_dir())
    if not parts:
        raise FileNotFoundError(f"Eye of the Typer: no P_* participant folders under {root}")
    for p in parts:
        yield from load_participant(p, **kw)
