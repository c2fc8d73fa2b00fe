"""EYEDIAP (Funes Mora et al. 2014), screen-target sessions, in its published layout.

    ROOT/Data/<participant>_<A|B>_<CS|DS|FT>_<S|M>/      e.g. 1_A_CS_S (CS/DS: screen targets)
        rgb_vga.mov                   the 640x480 RGB video
        rgb_vga_calibration.txt       [resolution] w h / [intrinsics] 3 rows / [R] 3 rows / [T] 1 row
        screen_coordinates.txt        header line, then per frame "frame;x;y;X;Y;Z": target on the
                                      screen in px and in the RGB camera's frame (m)

Only continuous/discrete screen sessions (CS, DS) carry screen targets; floating-target (FT)
sessions are skipped. The screen resolution and physical size are not in those files:
``screen_px`` and ``screen_cm`` default to the lab monitor's 1920x1080 px and 53.1 x 29.9 cm
(a 24-inch 16:9 panel) and can be overridden. ``pose_group`` is 0 for static-head (S) and 1 for
moving-head (M) sessions of the same participant.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np

from .common import RawSample

DEFAULT_SCREEN_PX = (1920, 1080)
DEFAULT_SCREEN_CM = (53.1, 29.9)


def read_calibration(path: Path) -> dict[str, np.ndarray]:
    """Sections of an EYEDIAP ``*_calibration.txt`` file as arrays."""
    if not path.is_file():
        raise FileNotFoundError(f"EYEDIAP: missing {path}")
    out: dict[str, list] = {}
    key = None
    for line in path.read_text().splitlines():
        line = line.strip()
        if not line:
            continue
        if line.startswith("[") and line.endswith("]"):
            key = line[1:-1].lower()
            out[key] = []
        elif key is not None:
            out[key].append([float(v) for v in line.replace(";", " ").split()])
    return {k: np.array(v) for k, v in out.items()}


def load_session(session: Path, screen_px=DEFAULT_SCREEN_PX, screen_cm=DEFAULT_SCREEN_CM,
                 every: int = 1) -> Iterator[RawSample]:
    session = Path(session)
    parts = session.name.split("_")
    if len(parts) != 4 or parts[2] not in ("CS", "DS", "FT"):
        raise ValueError(f"EYEDIAP: unexpected session name {session.name!r} (want e.g. 1_A_CS_S)")
    if parts[2] == "FT":
        return
    cal = read_calibration(session / "rgb_vga_calibration.txt")
    K = cal["intrinsics"]
    coords = session / "screen_coordinates.txt"
    if not coords.is_file():
        raise FileNotFoundError(f"EYEDIAP: missing {coords}")
    lines = coords.read_text().splitlines()
    video = session / "rgb_vga.mov"
    for line in lines[1:]:
        vals = [v for v in line.replace(",", ";").split(";") if v.strip()]
        if len(vals) < 6:
            continue
        frame = int(float(vals[0]))
        if frame % every:
            continue
        x, y, X, Y, Z = (float(v) for v in vals[1:6])
        if not np.isfinite([x, y]).all() or (x == 0 and y == 0):
            continue
        yield RawSample(
            dataset="eyediap", subject=parts[0], frame_id=frame,
            target_norm=np.array([x / screen_px[0], y / screen_px[1]]) - 0.5,
            screen_cm=np.asarray(screen_cm, float), video_path=video, video_frame=frame,
            camera=(float(K[0, 0]), float(K[1, 1]), float(K[0, 2]), float(K[1, 2])),
            target_camera_cm=np.array([X, Y, Z]) * 100.0,
            pose_group=0 if parts[3] == "S" else 1,
            extras={"session": session.name},
        )


def load(root: str | Path, **kw) -> Iterator[RawSample]:
    data = Path(root) / "Data"
    sessions = sorted(p for p in data.glob("*_*_*_*") if p.is_dir()) if data.is_dir() else []
    if not sessions:
        raise FileNotFoundError(f"EYEDIAP: no session folders under {data}")
    for s in sessions:
        yield from load_session(s, **kw)
