"""Per-frame geometry: landmarks -> eye state, metric head pose, eye patch, eye features.

``FrameGeometry`` is the one place where the geometry stages are chained, exactly as at inference
(the tracker, ``webeyetrack preprocess`` and the synthetic dataset writer all call it). It holds
the only state the geometry needs, the person's :class:`FaceScaleEstimator`, explicitly.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from webeyetrack import constants
from webeyetrack.geometry import landmark_ids as ids
from webeyetrack.geometry.camera import Intrinsics
from webeyetrack.geometry.eye_patch import eye_patch_homography, warp_eye_patch
from webeyetrack.geometry.eye_state import eye_aspect_ratio, eye_state
from webeyetrack.geometry.face_model import FaceModel
from webeyetrack.geometry.head_pose import (
    FaceReconstruction,
    FaceScaleEstimator,
    MeasurementError,
    reconstruct_face,
)

#: Names of :attr:`FrameFeatures.eye_features`, in order.
EYE_FEATURE_NAMES = ("iris_right_x", "iris_right_y", "iris_left_x", "iris_left_y", "ear_right", "ear_left")


@dataclass(frozen=True)
class FrameFeatures:
    """What the geometry says about one frame.

    ``status`` is ``"ok"``, ``"no_face"`` or ``"too_small"`` (a face whose pose cannot be
    measured); only ``"ok"`` carries a pose and an eye patch. ``eye_state`` is ``"open"`` or
    ``"closed"`` whenever there is a face.
    """

    status: str
    num_faces: int = 0
    eye_state: str | None = None
    ear: tuple[float, float] | None = None
    recon: FaceReconstruction | None = None
    patch_homography: np.ndarray | None = None
    eye_patch: np.ndarray | None = None  # (128, 512, 3) uint8 RGB
    eye_features: np.ndarray | None = None  # see EYE_FEATURE_NAMES
    message: str = ""
    extras: dict = field(default_factory=dict)

    @property
    def face(self) -> bool:
        return self.status != "no_face"


def iris_offsets(landmarks_px: np.ndarray) -> np.ndarray:
    """Iris centre relative to the eye-corner midpoint, in each eye's own frame, per eye width.

    Eye frame: x along the corners from the subject's right to left (image right for a frontal
    face), y perpendicular, pointing down. Returns (right_x, right_y, left_x, left_y).
    """
    lm = np.asarray(landmarks_px, dtype=np.float64)[:, :2]
    out = []
    for a, b, iris in (
        (ids.RIGHT_EYE_OUTER, ids.RIGHT_EYE_INNER, ids.RIGHT_IRIS_CENTER),
        (ids.LEFT_EYE_INNER, ids.LEFT_EYE_OUTER, ids.LEFT_IRIS_CENTER),
    ):
        axis = lm[b] - lm[a]
        width = float(np.linalg.norm(axis))
        ex = axis / width
        ey = np.array([-ex[1], ex[0]])
        rel = lm[iris] - (lm[a] + lm[b]) / 2.0
        out += [float(rel @ ex) / width, float(rel @ ey) / width]
    return np.array(out)


class FrameGeometry:
    """Chains the geometry stages for one camera and one person."""

    def __init__(
        self,
        intrinsics: Intrinsics,
        face_model: FaceModel,
        ear_threshold: float = constants.EAR_CLOSED_THRESHOLD,
        scale_estimator: FaceScaleEstimator | None = None,
        head_pose_method: str = constants.HEAD_POSE_METHOD,
    ):
        if head_pose_method not in constants.HEAD_POSE_METHODS:
            raise ValueError(f"unknown head-pose method {head_pose_method!r}; known: {constants.HEAD_POSE_METHODS}")
        self.head_pose_method = head_pose_method
        self.intrinsics = intrinsics
        self.face_model = face_model
        self.ear_threshold = ear_threshold
        self.scale = scale_estimator if scale_estimator is not None else FaceScaleEstimator()

    def process(
        self, landmarks_px: np.ndarray | None, image_rgb: np.ndarray | None = None, num_faces: int | None = None
    ) -> FrameFeatures:
        """Geometry of one frame. ``image_rgb`` is needed only for the eye patch."""
        if landmarks_px is None:
            return FrameFeatures(status="no_face", num_faces=0, message="no face in the frame")
        n = 1 if num_faces is None else num_faces
        ears = eye_aspect_ratio(landmarks_px)
        state = eye_state(ears, self.ear_threshold)
        try:
            frame_recon = reconstruct_face(
                landmarks_px, self.intrinsics, self.face_model, self.scale.value(), self.head_pose_method
            )
        except MeasurementError as exc:
            return FrameFeatures(status="too_small", num_faces=n, eye_state=state, ear=ears, message=str(exc))
        # The person's width: this frame's value joins the running median (if usable), and the
        # pose is recomputed with the updated median so every frame uses the best estimate.
        before = self.scale.value()
        self.scale.offer(frame_recon.frame_face_width_cm, frame_recon.R, eyes_open=state == "open")
        after = self.scale.value()
        recon = frame_recon
        if after is not None and after != before:
            recon = reconstruct_face(landmarks_px, self.intrinsics, self.face_model, after, self.head_pose_method)
        H = eye_patch_homography(recon, self.intrinsics)
        patch = warp_eye_patch(image_rgb, H) if image_rgb is not None else None
        feats = np.concatenate([iris_offsets(landmarks_px), np.asarray(ears)])
        return FrameFeatures(
            status="ok",
            num_faces=n,
            eye_state=state,
            ear=ears,
            recon=recon,
            patch_homography=H,
            eye_patch=patch,
            eye_features=feats,
        )
