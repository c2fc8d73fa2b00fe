"""The one result of the tracker, per frame: the GazeSample, the fixation events, per-stage times and,
when asked for, the frame's features (landmarks, pose, eye state, eye patch). Twin of
``web/src/tracker/result.js`` (same fields in snake_case; both are checked against
``tests/tracker/vectors/result_fields.json``)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from webeyetrack.geometry.camera import Intrinsics
from webeyetrack.geometry.eye_patch import eye_patch_corners_cm
from webeyetrack.geometry.frame import FrameFeatures

from .fixation import FixationEvent
from .sample import GazeSample


@dataclass(frozen=True)
class FrameTimings:
    """Per-stage time of one frame in the tracker, ms."""

    geometry: float  #: head pose + eye state
    eye_patch: float  #: perspective warp of the eye patch
    model: float  #: BlazeGaze encoder + head (0 without a model)


@dataclass(frozen=True)
class ResultFeatures:
    """What the tracker measured on one frame."""

    status: str  #: 'ok', 'no_face' or 'too_small'
    message: str
    num_faces: int
    eye_state: str | None
    ear: tuple[float, float] | None  #: eye aspect ratios (right, left)
    landmarks_px: np.ndarray | None  #: (478, 3) (u, v, z*width) px of the largest face
    R: tuple[float, ...] | None  #: head -> camera rotation, row-major (9)
    face_origin_cm: tuple[float, float, float] | None  #: camera frame, cm
    distance_cm: float | None
    face_width_cm: float | None
    eye_patch_corners_px: tuple[float, ...] | None  #: the patch's corners in the image (TL, TR, BR, BL: u, v)
    eye_patch: np.ndarray | None  #: (128, 512, 3) uint8 RGB
    eye_features: np.ndarray | None  #: see EYE_FEATURE_NAMES
    face_luma: float | None  #: mean luma (0-255) in the landmarks' box


class TrackerResult(NamedTuple):
    """``Tracker.process`` returns this (a named tuple: ``sample, events = result[:2]`` also works)."""

    sample: GazeSample
    events: list[FixationEvent]
    features: ResultFeatures | None  #: None unless requested
    timings: FrameTimings | None


def face_luma(image_rgb: np.ndarray, landmarks_px: np.ndarray, stride: int = 3) -> float | None:
    """Mean Rec. 601 luma of the landmarks' bounding box on every ``stride``-th pixel (as
    ``meanLuma(image, landmarkBox(lm))`` in ``web/src/image_stats.js``)."""
    h, w = image_rgb.shape[:2]
    u0, v0 = landmarks_px[:, 0].min(), landmarks_px[:, 1].min()
    u1, v1 = landmarks_px[:, 0].max(), landmarks_px[:, 1].max()
    x0, x1 = max(0, math.floor(u0)), min(w - 1, math.ceil(u1))
    y0, y1 = max(0, math.floor(v0)), min(h - 1, math.ceil(v1))
    if x1 < x0 or y1 < y0:
        return None
    box = image_rgb[y0:y1 + 1:stride, x0:x1 + 1:stride].astype(np.float64)
    return float(np.mean(0.299 * box[..., 0] + 0.587 * box[..., 1] + 0.114 * box[..., 2]))


def result_features(f: FrameFeatures, landmarks_px: np.ndarray | None, intrinsics: Intrinsics,
                    image_rgb: np.ndarray | None, eye_patch: np.ndarray | None) -> ResultFeatures:
    r = f.recon
    return ResultFeatures(
        status=f.status,
        message=f.message,
        num_faces=int(f.num_faces),
        eye_state=f.eye_state,
        ear=(float(f.ear[0]), float(f.ear[1])) if f.ear is not None else None,
        landmarks_px=None if landmarks_px is None else np.array(landmarks_px, np.float64).reshape(-1, 3),
        R=tuple(float(v) for v in np.asarray(r.R).ravel()) if r is not None else None,
        face_origin_cm=tuple(float(v) for v in r.face_origin_cm) if r is not None else None,
        distance_cm=float(r.distance_cm) if r is not None else None,
        face_width_cm=float(r.face_width_cm) if r is not None else None,
        eye_patch_corners_px=tuple(float(v) for v in intrinsics.project(eye_patch_corners_cm(r)).ravel()) if r is not None else None,
        eye_patch=None if eye_patch is None else np.array(eye_patch, np.uint8),
        eye_features=None if f.eye_features is None else np.array(f.eye_features, np.float64),
        face_luma=face_luma(image_rgb, np.asarray(landmarks_px).reshape(-1, 3)) if image_rgb is not None and landmarks_px is not None else None,
    )
