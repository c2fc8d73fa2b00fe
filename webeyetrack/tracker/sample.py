"""GazeSample: what the tracker delivers per frame. Twin of ``web/src/tracker/sample.js``.

Gaze is never invented: only state ``ok`` carries a point; ``blink`` (eyes closed), ``noFace`` (no
measurable face) and ``uncalibrated`` (no personalised head, or no model) have ``None`` coordinates.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from webeyetrack.geometry.head_pose import euler_angles_deg

GAZE_STATES = ("ok", "blink", "noFace", "uncalibrated")


@dataclass(frozen=True)
class HeadPose:
    yaw_deg: float
    pitch_deg: float
    roll_deg: float
    R: tuple[float, ...]  #: head -> camera rotation, row-major (9)
    face_origin_cm: tuple[float, float, float]  #: midpoint of the eye centres, camera frame, cm


@dataclass(frozen=True)
class GazeSample:
    t: float  #: ms
    x: float | None  #: normalised PoG in [-0.5, 0.5], +x right (None unless 'ok')
    y: float | None  #: normalised, +y down
    x_px: float | None  #: px from the screen's top-left
    y_px: float | None
    state: str
    head_pose: HeadPose | None
    face_distance_cm: float | None  #: camera to face origin, cm
    fixation_id: int | None
    confidence: float  #: heuristic in [0, 1]; 0 unless 'ok'


def head_pose_from(R, face_origin_cm) -> HeadPose:
    yaw, pitch, roll = euler_angles_deg(R)
    flat = tuple(float(R[i][j]) for i in range(3) for j in range(3))
    o = tuple(float(v) for v in face_origin_cm)
    return HeadPose(yaw, pitch, roll, flat, (o[0], o[1], o[2]))


def gaze_confidence(ear, ear_threshold: float, pose: HeadPose | None) -> float:
    """Eye openness above the blink threshold (full at twice it) x cos(yaw) cos(pitch) (0 beyond 60 deg)."""
    if ear is None or pose is None:
        return 0.0
    openness = min(1.0, max(0.0, (min(ear[0], ear[1]) - ear_threshold) / ear_threshold))

    def c(deg: float) -> float:
        return 0.0 if abs(deg) >= 60 else math.cos(math.radians(deg))

    return openness * c(pose.yaw_deg) * c(pose.pitch_deg)


def make_gaze_sample(t: float, state: str, screen, x: float | None = None, y: float | None = None,
                     head_pose: HeadPose | None = None, face_distance_cm: float | None = None,
                     fixation_id: int | None = None, confidence: float = 0.0) -> GazeSample:
    if state not in GAZE_STATES:
        raise ValueError(f"unknown gaze state {state!r}")
    if not math.isfinite(t):
        raise ValueError("sample time must be finite")
    ok = state == "ok"
    if ok and not (x is not None and y is not None and math.isfinite(x) and math.isfinite(y)):
        raise ValueError("state 'ok' needs finite x and y")
    xx, yy = (x, y) if ok else (None, None)
    return GazeSample(
        t=t, x=xx, y=yy,
        x_px=None if xx is None else (xx + 0.5) * screen.width_px,
        y_px=None if yy is None else (yy + 0.5) * screen.height_px,
        state=state, head_pose=head_pose, face_distance_cm=face_distance_cm,
        fixation_id=fixation_id if ok else None,
        confidence=min(1.0, max(0.0, confidence)) if ok else 0.0,
    )
