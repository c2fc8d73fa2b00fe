"""Fixtures of the tracker tests: the test-fixture model (random weights, NOT a gaze model) and a
short video of a real face (scikit-image's astronaut, moving slightly)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

TEST_MODEL = Path(__file__).resolve().parent / "fixtures" / "test_model"


def face_frames(n: int = 12, width: int = 480, height: int = 360) -> list[np.ndarray]:
    import cv2
    from skimage import data

    face = data.astronaut()
    out = []
    for k in range(n):
        zoom = height / face.shape[0] * (1.0 + 0.01 * math.sin(2 * math.pi * k / n))
        cx, cy = (width - 1) / 2 + 2 * math.sin(2 * math.pi * k / n), (height - 1) / 2
        m = np.array([[zoom, 0, cx - zoom * (face.shape[1] - 1) / 2], [0, zoom, cy - zoom * (face.shape[0] - 1) / 2]])
        out.append(cv2.warpAffine(face, m, (width, height), borderValue=(128, 128, 128)))
    return out


@pytest.fixture(scope="session")
def frames() -> list[np.ndarray]:
    return face_frames()


@pytest.fixture(scope="session")
def face_video(tmp_path_factory, frames) -> Path:
    """An MJPG AVI at 15 fps of the frames."""
    import cv2

    p = tmp_path_factory.mktemp("video") / "face.avi"
    h, w = frames[0].shape[:2]
    wr = cv2.VideoWriter(str(p), cv2.VideoWriter_fourcc(*"MJPG"), 15, (w, h))
    for f in frames:
        wr.write(cv2.cvtColor(f, cv2.COLOR_RGB2BGR))
    wr.release()
    return p
