"""Eye aspect ratio (EAR) and open/closed eye state, from landmarks in pixels."""

from __future__ import annotations

import numpy as np

from webeyetrack import constants
from webeyetrack.geometry import landmark_ids as ids


def _ear(lm: np.ndarray, idx: tuple[int, ...]) -> float:
    p1, p2, p3, p4, p5, p6 = (lm[i, :2] for i in idx)
    horizontal = np.linalg.norm(p1 - p4)
    if horizontal <= 1e-9:
        return 0.0
    return float((np.linalg.norm(p2 - p6) + np.linalg.norm(p3 - p5)) / (2.0 * horizontal))


def eye_aspect_ratio(landmarks_px: np.ndarray) -> tuple[float, float]:
    """EAR of the (right, left) eye: (|p2-p6| + |p3-p5|) / (2 |p1-p4|), in image pixels (u, v)."""
    lm = np.asarray(landmarks_px, dtype=np.float64)
    return _ear(lm, ids.RIGHT_EYE_EAR), _ear(lm, ids.LEFT_EYE_EAR)


def eye_state(ears: tuple[float, float], threshold: float = constants.EAR_CLOSED_THRESHOLD) -> str:
    """``"closed"`` when the mean EAR of both eyes is below ``threshold``, else ``"open"``."""
    return "closed" if (ears[0] + ears[1]) / 2.0 < threshold else "open"
