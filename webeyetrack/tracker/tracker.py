"""The tracker in Python: the same pipeline as the browser library, on frames you pass in.

    from webeyetrack.tracker import Tracker
    tr = Tracker(model_dir="models_tfjs/blazegaze", screen=Screen(34, 19))
    r = tr.process(frame_rgb, t_ms)                # TrackerResult: r.sample.state 'uncalibrated' at first
    tr.add_calibration_point((x, y), from_ms, to_ms)
    r = tr.process(next_frame_rgb, t_ms + 33, features=True)   # r.sample.state 'ok'; r.features: landmarks, pose, eye patch

``process`` returns the one result type shared with the browser (``result.py``, twin of
``web/src/tracker/result.js``): the GazeSample, the fixation events, per-stage times and, on request,
the frame's features.

Stages (one object each): :class:`webeyetrack.landmarks.FaceLandmarker` (MediaPipe face mesh,
video mode), :class:`webeyetrack.geometry.frame.FrameGeometry` (pose, eye state, eye-patch warp),
:class:`GazeModel` (BlazeGaze encoder + personalised head), :class:`CalibrationCollector`, and
:class:`GazePipeline` (state, One Euro smoothing, I-VT fixations). Without a model every face
sample is ``uncalibrated`` and calibration raises :class:`ModelError`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from webeyetrack import constants
from webeyetrack.geometry.camera import Intrinsics
from webeyetrack.geometry.eye_patch import warp_eye_patch
from webeyetrack.geometry.face_model import FaceModel
from webeyetrack.geometry.frame import FrameGeometry
from webeyetrack.geometry.head_pose import euler_angles_deg
from webeyetrack.geometry.screen import Screen, ScreenTransform, screen_transform

from .calibration import CalibrationCollector, CalibrationOptions, FrameRecord, binocular_iris
from .fixation import FixationOptions
from .gaze_model import AdaptResult, GazeModel, ModelError
from .one_euro import OneEuroOptions
from .pipeline import FrameSummary, GazePipeline
from .result import FrameTimings, ResultFeatures, TrackerResult, result_features


@dataclass
class Measurement:
    """Everything known about one frame before the gaze head runs."""

    t: float
    summary: FrameSummary
    embedding: np.ndarray | None
    pose: np.ndarray | None
    features: ResultFeatures | None = None  #: only when measured with ``features=True``
    timings: FrameTimings | None = None


class Tracker:
    def __init__(
        self,
        model_dir: str | Path | None = None,
        screen: Screen | None = None,
        focal_px: float | None = None,
        hfov_deg: float = constants.DEFAULT_HFOV_DEG,
        smoothing: OneEuroOptions | None | bool = None,
        fixation: FixationOptions | None = None,
        calibration: CalibrationOptions | None = None,
        ear_threshold: float = constants.EAR_CLOSED_THRESHOLD,
        landmarker=None,
    ):
        """``model_dir``: a BlazeGaze export (model_card.json + keras/*.h5); None = no model.
        ``focal_px``: camera focal length in px (None: from ``hfov_deg`` and the first frame's width).
        ``landmarker``: anything with ``detect(rgb) -> LandmarkResult`` (default MediaPipe, video mode)."""
        self.screen = screen or Screen()
        self.model = GazeModel(model_dir) if model_dir is not None else None
        # the model answers on its training screen; samples are on the participant's screen
        self.to_screen = screen_transform(self.model.screen, self.screen) if self.model is not None else ScreenTransform()
        self.focal_px = focal_px
        self.hfov_deg = hfov_deg
        self.ear_threshold = ear_threshold
        self.pipeline = GazePipeline(self.screen, smoothing, fixation, ear_threshold)
        self.collector = CalibrationCollector(calibration)
        self.face_model = FaceModel.load()
        self._landmarker = landmarker
        self.geometry: FrameGeometry | None = None
        self.last_adapt: AdaptResult | None = None

    @property
    def landmarker(self):
        if self._landmarker is None:
            from webeyetrack.landmarks import FaceLandmarker

            self._landmarker = FaceLandmarker(static_image_mode=False, max_num_faces=2)
        return self._landmarker

    def _configure(self, width: int, height: int) -> FrameGeometry:
        g = self.geometry
        if g is None or (g.intrinsics.width, g.intrinsics.height) != (width, height):
            intr = (Intrinsics.from_focal(width, height, self.focal_px) if self.focal_px
                    else Intrinsics.from_fov(width, height, self.hfov_deg))
            # the model's pose inputs must be computed as in its training data (card geometry)
            method = self.model.head_pose_method if self.model is not None else constants.HEAD_POSE_METHOD
            self.geometry = FrameGeometry(intr, self.face_model, self.ear_threshold, head_pose_method=method)
        return self.geometry

    def measure(self, frame_rgb: np.ndarray, t_ms: float, features: bool = False) -> Measurement:
        """Landmarks, geometry, eye patch and embedding of one RGB uint8 frame (H, W, 3);
        ``features``: also keep the frame's features (copies) for the result."""
        if frame_rgb is None or frame_rgb.ndim != 3 or frame_rgb.shape[2] != 3 or frame_rgb.dtype != np.uint8:
            raise ValueError("expected an RGB uint8 frame of shape (H, W, 3)")
        geom = self._configure(frame_rgb.shape[1], frame_rgb.shape[0])
        lm = self.landmarker.detect(frame_rgb)
        landmarks = lm.landmarks_px if lm.face_present else None
        t0 = time.perf_counter()
        f = geom.process(landmarks, None, lm.num_faces)
        t1 = time.perf_counter()
        emb = pose = patch = None
        ok = f.status == "ok" and f.patch_homography is not None
        if ok and (features or (f.eye_state == "open" and self.model is not None)):
            patch = warp_eye_patch(frame_rgb, f.patch_homography)
        t2 = time.perf_counter()
        if ok and f.eye_state == "open" and self.model is not None:
            emb = self.model.embed(patch)
            pose = self.model.head_input(f.recon.R, f.recon.face_origin_cm, f.eye_features)
        t3 = time.perf_counter()
        m = Measurement(
            t_ms, FrameSummary.from_features(f), emb, pose,
            features=result_features(f, landmarks, geom.intrinsics, frame_rgb, patch) if features else None,
            timings=FrameTimings(geometry=1000 * (t1 - t0), eye_patch=1000 * (t2 - t1), model=1000 * (t3 - t2)),
        )
        r = f.recon
        self.collector.add_frame(FrameRecord(
            t=t_ms, usable=emb is not None,
            face_origin_cm=tuple(float(v) for v in r.face_origin_cm) if r is not None else None,
            angles_deg=tuple(euler_angles_deg(r.R)) if r is not None else None,
            payload=(emb, pose) if emb is not None else None,
            iris=binocular_iris(f.eye_features),
        ))
        return m

    def emit(self, m: Measurement) -> TrackerResult:
        """Run the (personalised) head and the signal pipeline on a measurement."""
        raw = None
        if self.model is not None and self.model.personalised and m.embedding is not None:
            x, y = self.to_screen.apply(self.model.predict(m.embedding, m.pose))
            raw = (float(x), float(y))
        sample, events = self.pipeline.step(m.t, m.summary, raw)
        return TrackerResult(sample, events, m.features, m.timings)

    def process(self, frame_rgb: np.ndarray, t_ms: float, features: bool = False) -> TrackerResult:
        """One frame -> TrackerResult (``.sample`` the GazeSample, ``.events`` fixation events,
        ``.features`` the frame's features when ``features``, ``.timings``)."""
        return self.emit(self.measure(frame_rgb, t_ms, features))

    def _require_model(self) -> GazeModel:
        if self.model is None:
            raise ModelError("no gaze model loaded: calibration needs a BlazeGaze model (model_dir)")
        return self.model

    def add_calibration_point(self, target, from_ms: float, to_ms: float, adapt: bool = True) -> int:
        """Frames of [from_ms, to_ms] (eyes open, head still) become samples for ``target``
        (normalised); re-personalises on all points when ``adapt``. Returns the samples added."""
        self._require_model()
        p = self.collector.add_calibration_point(target, from_ms, to_ms)
        if adapt:
            self.personalise(to_ms)
        return len(p.records)

    def personalise(self, now_ms: float) -> AdaptResult | None:
        model = self._require_model()
        pts = self.collector.active_points(now_ms)
        recs = [(r.payload, p.target) for p in pts for r in p.records]
        if not recs:
            return None
        emb = np.stack([pl[0] for pl, _ in recs])
        pose = np.stack([pl[1] for pl, _ in recs])
        tgt = self.to_screen.invert(np.array([t for _, t in recs], np.float64)).astype(np.float32)
        self.last_adapt = model.adapt(emb, pose, tgt)
        self.pipeline.reset()
        return self.last_adapt

    def reset_calibration(self) -> None:
        self.collector.clear_points()
        if self.model is not None:
            self.model.reset_head()
        self.pipeline.reset()

    def close(self) -> None:
        if self._landmarker is not None and hasattr(self._landmarker, "close"):
            self._landmarker.close()
