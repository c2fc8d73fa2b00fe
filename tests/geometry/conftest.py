import numpy as np
import pytest

from webeyetrack.geometry.camera import Intrinsics
from webeyetrack.geometry.face_model import FaceModel


@pytest.fixture(scope="session")
def face_model() -> FaceModel:
    return FaceModel.load()


@pytest.fixture(scope="session")
def synth_lm():
    return _synthetic_landmarks


def _synthetic_landmarks(fm: FaceModel, intr: Intrinsics, R, t, scale=0.92, iris_cm=1.2):
    """Ideal MediaPipe-like landmarks of the canonical face at pose (R, t): perspective u, v and
    z = depth offset from the nose in pixels at the nose's depth. Iris rings of ``iris_cm``."""
    v = fm.vertices * scale
    pts = list(v)
    for a, b in ((33, 133), (362, 263)):
        c = (v[a] + v[b]) / 2 + np.array([0, 0.1, -0.5])
        pts.append(c)
        r = iris_cm / 2
        for dx, dy in ((r, 0), (0, -r), (-r, 0), (0, r)):
            pts.append(c + np.array([dx, dy, 0]))
    P = np.array(pts) @ np.asarray(R).T + t
    uv = intr.project(P)
    zn = P[4, 2]
    z = (P[:, 2] - zn) * intr.fx / zn
    return np.column_stack([uv, z]), P
