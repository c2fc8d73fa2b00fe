"""Per-frame signal pipeline after the model: state, smoothing, fixations, GazeSample.

Twin of ``web/src/tracker/pipeline.js`` (parity on ``tests/tracker/vectors/pipeline.json``)::

    geometry status != 'ok'          -> 'noFace'
    eyes closed                      -> 'blink'
    no personalised head / no model  -> 'uncalibrated'
    otherwise                        -> 'ok' (raw PoG One-Euro smoothed)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from webeyetrack import constants
from webeyetrack.geometry.screen import Screen

from .fixation import FixationDetector, FixationEvent, FixationOptions
from .one_euro import OneEuroFilter, OneEuroOptions
from .sample import GazeSample, gaze_confidence, head_pose_from, make_gaze_sample


@dataclass(frozen=True)
class FrameSummary:
    status: str  #: 'ok' | 'no_face' | 'too_small'
    eye_state: str | None
    ear: tuple[float, float] | None
    R: tuple | None  #: 3x3 rows
    face_origin_cm: tuple[float, float, float] | None

    @classmethod
    def from_features(cls, f) -> FrameSummary:
        """From :class:`webeyetrack.geometry.frame.FrameFeatures`."""
        r = f.recon
        return cls(f.status, f.eye_state, tuple(f.ear) if f.ear is not None else None,
                   r.R.tolist() if r is not None else None,
                   tuple(float(v) for v in r.face_origin_cm) if r is not None else None)


class GazePipeline:
    def __init__(self, screen: Screen, smoothing: OneEuroOptions | None | bool = None,
                 fixation: FixationOptions | None = None, ear_threshold: float = constants.EAR_CLOSED_THRESHOLD):
        """``smoothing=False`` turns smoothing off; ``None`` uses the defaults."""
        self.screen = screen
        self.filter = None if smoothing is False else OneEuroFilter(smoothing if isinstance(smoothing, OneEuroOptions) else None)
        self.fixations = FixationDetector(fixation, screen)
        self.ear_threshold = ear_threshold

    def step(self, t_ms: float, frame: FrameSummary, raw_pog) -> tuple[GazeSample, list[FixationEvent]]:
        measured = frame.status == "ok" and frame.R is not None and frame.face_origin_cm is not None
        pose = head_pose_from(frame.R, frame.face_origin_cm) if measured else None
        distance = math.hypot(*frame.face_origin_cm) if measured else None
        if not measured:
            state = "noFace"
        elif frame.eye_state == "closed":
            state = "blink"
        elif raw_pog is None:
            state = "uncalibrated"
        else:
            state = "ok"
        x = y = None
        if state == "ok":
            x, y = self.filter.filter(t_ms, raw_pog) if self.filter else (float(raw_pog[0]), float(raw_pog[1]))
        fid, events = self.fixations.push(t_ms, x, y, distance)
        conf = gaze_confidence(frame.ear, self.ear_threshold, pose) if state == "ok" else 0.0
        return make_gaze_sample(t_ms, state, self.screen, x, y, pose, distance, fid, conf), events

    def reset(self) -> list[FixationEvent]:
        if self.filter:
            self.filter.reset()
        return self.fixations.flush()
