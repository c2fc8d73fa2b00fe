"""MPIIFaceGaze (Zhang et al. 2017) in its published layout.

    ROOT/p00 .. p14/
        p00.txt                 one line per image (28 whitespace-separated fields):
                                image path (day01/0005.jpg), gaze target on screen (x, y) in px,
                                6 facial landmarks (12 px values), head pose rvec (3) and tvec (3) of
                                the 3D face model, face centre (3, mm, camera frame), gaze target
                                (3, mm, camera frame), evaluated eye ("left"/"right")
        day01/0005.jpg ...
        Calibration/Camera.mat      cameraMatrix (3x3), distCoeffs
        Calibration/screenSize.mat  height_pixel, width_pixel, height_mm, width_mm
        Calibration/monitorPose.mat rvects, tvecs (screen pose in the camera frame)

``pose_group`` is the recording day (each day is one sitting).
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np
import scipy.io

from .common import RawSample


def _mat(path: Path) -> dict:
    if not path.is_file():
        raise FileNotFoundError(f"MPIIFaceGaze: missing {path}")
    return scipy.io.loadmat(str(path))


def load_subject(subject_dir: Path) -> Iterator[RawSample]:
    d = Path(subject_dir)
    pid = d.name
    cam = _mat(d / "Calibration" / "Camera.mat")["cameraMatrix"]
    scr = _mat(d / "Calibration" / "screenSize.mat")
    wpx, hpx = float(np.squeeze(scr["width_pixel"])), float(np.squeeze(scr["height_pixel"]))
    screen_cm = np.array([float(np.squeeze(scr["width_mm"])) / 10, float(np.squeeze(scr["height_mm"])) / 10])
    ann = d / f"{pid}.txt"
    if not ann.is_file():
        raise FileNotFoundError(f"MPIIFaceGaze: missing annotation file {ann}")
    days: dict[str, int] = {}
    for n, line in enumerate(ann.read_text().splitlines()):
        parts = line.split()
        if not parts:
            continue
        if len(parts) != 28:
            raise ValueError(f"{ann}:{n + 1}: expected 28 fields, got {len(parts)}")
        rel = parts[0]
        day = rel.split("/")[0]
        px = np.array([float(parts[1]), float(parts[2])])
        target_mm = np.array([float(v) for v in parts[24:27]])
        yield RawSample(
            dataset="mpiifacegaze", subject=pid, frame_id=n,
            target_norm=px / np.array([wpx, hpx]) - 0.5, screen_cm=screen_cm,
            image_path=d / rel, camera=(float(cam[0, 0]), float(cam[1, 1]), float(cam[0, 2]), float(cam[1, 2])),
            target_camera_cm=target_mm / 10.0, pose_group=days.setdefault(day, len(days)),
            extras={"eye": parts[27]},
        )


def load(root: str | Path) -> Iterator[RawSample]:
    """Every annotated image of every subject ``pNN`` under ``root``."""
    root = Path(root)
    subjects = sorted(p for p in root.glob("p[0-9][0-9]") if p.is_dir())
    if not subjects:
        raise FileNotFoundError(f"MPIIFaceGaze: no p00..p14 folders under {root}")
    for d in subjects:
        yield from load_subject(d)
