"""Metric face reconstruction and head pose from MediaPipe landmarks (paper, Method, "Metric Face
Reconstruction and Headpose"), with the camera intrinsics.

Steps (each a function below; :func:`reconstruct_face` runs them in order):

1. **Reprojection.** Every landmark ``(u, v, z)`` is lifted onto its camera ray. MediaPipe's ``z``
   is a depth offset in the same pixel scale as ``u``, so at nose depth ``Z_n`` landmark ``i`` has
   depth ``Z_i = Z_n (1 + (z_i - z_nose) / f_x)`` and ``X_i = Z_i (u_i - c_x) / f_x``, ``Y_i`` alike.
   The cloud at ``Z_n`` is ``Z_n`` times the cloud at unit depth (:func:`unit_depth_cloud`).
2. **Face scale from the iris.** Nose-centred and normalised to unit face width (landmarks 356 and
   127), the face is scaled to centimetres by ``alpha * d_w / d_iris`` with ``alpha = 1.2 cm``
   (:func:`face_width_from_iris`). :class:`FaceScaleEstimator` keeps a robust running median of
   that per-person width instead of trusting, or freezing, one frame.
3. **Depth by radial Procrustes.** Starting at ``z0 = 60 cm`` on the nose's ray, the metric face is
   projected, the least-squares radial scale ``k`` between the projected and observed landmarks
   (both centred on the nose) is found, and the depth is moved by similar triangles to ``z / k``,
   each step clipped to 5 cm, until the step is below 0.25 cm or after 10 iterations
   (:func:`refine_depth`). XY follow the nose's ray, so the projected nose stays on the observed.
4. **Rotation by weighted Procrustes** of MediaPipe's canonical face (33 weighted landmarks from its
   geometry pipeline metadata) onto the metric cloud (:func:`weighted_procrustes`), then refined
   in perspective by orthogonal iteration (Lu, Hager & Mjolsness 2000; :func:`refine_rotation`):
   repeated weighted Procrustes of the (metric-scaled) canonical face onto its own points projected
   onto the observed landmarks' lines of sight. This uses MediaPipe's ``u, v`` only; its relative
   depth ``z`` is noisy and compressed (on renders with known depth it came out ~0.84 of the true
   depth offsets and biased pitch by ~6 deg, against ~4 deg after this step).
5. **Face origin**: midpoint of the two eye centres, eye centre = midpoint of corners 33/133 and
   362/263, in the camera frame (cm).

``method`` (default :data:`constants.HEAD_POSE_METHOD`) picks the variant: ``"paper"`` as above
(the shipped BlazeGaze was trained on it), ``"perspective"`` measures the iris by its horizontal
ring diameters only (:func:`iris_diameter`) and refines the rotation with equal weights on the 33
landmarks (:func:`rotation_weights`); see ``constants.py`` and docs/headpose/ for the measurements.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from webeyetrack import constants
from webeyetrack.geometry import landmark_ids as ids
from webeyetrack.geometry.camera import Intrinsics
from webeyetrack.geometry.face_model import FaceModel


class MeasurementError(ValueError):
    """The landmarks cannot give a metric pose (face too small, degenerate geometry)."""


@dataclass(frozen=True)
class FaceReconstruction:
    """Metric head pose and face geometry of one frame (camera frame, cm)."""

    R: np.ndarray  # (3, 3) head -> camera rotation
    t_cm: np.ndarray  # (3,) head-frame origin in the camera frame
    scale: float  # canonical face -> this face (X_cam = R @ (scale * X_head) + t)
    face_origin_cm: np.ndarray  # (3,) midpoint of the eye centres
    eye_centers_cm: dict  # {"right": (3,), "left": (3,)}
    landmarks_cm: np.ndarray  # (478, 3) metric landmarks in the camera frame
    face_width_cm: float  # face width used (landmarks 127-356)
    frame_face_width_cm: float  # this frame's own iris-based estimate
    iris_diameter_px: float
    depth_iterations: int

    @property
    def distance_cm(self) -> float:
        """Distance from the camera to the face origin."""
        return float(np.linalg.norm(self.face_origin_cm))


def weighted_procrustes(
    src: np.ndarray, dst: np.ndarray, w: np.ndarray, with_scale: bool = True
) -> tuple[np.ndarray, float, np.ndarray]:
    """Similarity transform minimising ``sum_i w_i |dst_i - (s R src_i + t)|^2`` (Umeyama).

    Returns ``(R, s, t)`` with ``R`` a proper rotation (det +1); ``with_scale=False`` fixes s = 1.
    """
    src = np.asarray(src, dtype=np.float64)
    dst = np.asarray(dst, dtype=np.float64)
    w = np.asarray(w, dtype=np.float64)
    wn = w / w.sum()
    mu_s = wn @ src
    mu_d = wn @ dst
    a = src - mu_s
    b = dst - mu_d
    cov = (b * wn[:, None]).T @ a  # sum w (dst)(src)^T
    u, sv, vt = np.linalg.svd(cov)
    d = np.sign(np.linalg.det(u @ vt)) or 1.0
    D = np.diag([1.0, 1.0, d])
    R = u @ D @ vt
    if with_scale:
        var_s = float(wn @ (a * a).sum(axis=1))
        s = float((sv * np.diag(D)).sum() / var_s)
    else:
        s = 1.0
    t = mu_d - s * R @ mu_s
    return R, s, t


def refine_rotation(
    rays: np.ndarray,
    model: np.ndarray,
    w: np.ndarray,
    R: np.ndarray,
    t: np.ndarray,
    iterations: int = constants.ROTATION_REFINE_ITERATIONS,
) -> tuple[np.ndarray, np.ndarray]:
    """Orthogonal iteration: the pose ``(R, t)`` of the metric ``model`` points (N, 3) whose
    projections best fit the observed lines of sight ``rays`` (N, 3), weighted by ``w``.

    Each step projects the posed model points onto their lines of sight and solves a weighted
    Procrustes (rotation and translation, no scale) onto those projections.
    """
    rays = np.asarray(rays, dtype=np.float64)
    V = np.einsum("ni,nj->nij", rays, rays) / (rays * rays).sum(axis=1)[:, None, None]
    for _ in range(iterations):
        q = np.einsum("nij,nj->ni", V, model @ R.T + t)
        R, _, t = weighted_procrustes(model, q, w, with_scale=False)
    return R, t


def unit_depth_cloud(landmarks_px: np.ndarray, intr: Intrinsics) -> np.ndarray:
    """Landmarks lifted onto their camera rays with the nose at depth 1 (step 1 of the module)."""
    lm = np.asarray(landmarks_px, dtype=np.float64)
    depth = 1.0 + (lm[:, 2] - lm[ids.NOSE_TIP, 2]) / intr.fx
    x = (lm[:, 0] - intr.cx) / intr.fx * depth
    y = (lm[:, 1] - intr.cy) / intr.fy * depth
    return np.stack([x, y, depth], axis=1)


def _check_method(method: str) -> str:
    if method not in constants.HEAD_POSE_METHODS:
        raise ValueError(f"unknown head-pose method {method!r}; known: {constants.HEAD_POSE_METHODS}")
    return method


def iris_diameter(points: np.ndarray, method: str = constants.HEAD_POSE_METHOD) -> float:
    """Mean iris diameter over both eyes of a (478, 2 or 3) point set.

    ``"paper"``: both ring diameters of each iris (horizontal 469-471 and vertical 470-472, and the
    left eye's alike); ``"perspective"``: the horizontal ones only, which the lids do not cut.
    """
    ds = []
    for a, b, c, d in (ids.RIGHT_IRIS_RING, ids.LEFT_IRIS_RING):
        ds.append(np.linalg.norm(points[a] - points[c]))
        if _check_method(method) == "paper":
            ds.append(np.linalg.norm(points[b] - points[d]))
    return float(np.mean(ds))


def rotation_weights(face_model: FaceModel, method: str = constants.HEAD_POSE_METHOD) -> np.ndarray:
    """Weights of the 33 Procrustes landmarks in the perspective rotation refinement: MediaPipe's
    (``"paper"``) or all equal (``"perspective"``)."""
    if _check_method(method) == "paper":
        return face_model.procrustes_weights
    return np.full(len(face_model.procrustes_ids), 1.0 / len(face_model.procrustes_ids))


def face_width_from_iris(cloud: np.ndarray, method: str = constants.HEAD_POSE_METHOD) -> float:
    """Face width (landmarks 127-356) in cm implied by a 1.2 cm iris: ``alpha * d_w / d_iris``."""
    d_iris = iris_diameter(cloud, method)
    d_w = float(np.linalg.norm(cloud[ids.FACE_LEFT_EDGE] - cloud[ids.FACE_RIGHT_EDGE]))
    if d_iris <= 0 or d_w <= 0:
        raise MeasurementError("degenerate landmarks (zero iris or face width)")
    return constants.IRIS_DIAMETER_CM * d_w / d_iris


def refine_depth(
    metric_shape: np.ndarray,
    observed_px: np.ndarray,
    nose_ray: np.ndarray,
    intr: Intrinsics,
    z0: float = constants.DEPTH_INIT_CM,
    step_cap: float = constants.DEPTH_STEP_CAP_CM,
    tol: float = constants.DEPTH_TOLERANCE_CM,
    max_iter: int = constants.DEPTH_MAX_ITERATIONS,
) -> tuple[float, int]:
    """Radial-Procrustes depth refinement (step 3). ``metric_shape`` is nose-centred, in cm.

    Returns the nose depth in cm and the number of iterations used.
    """
    obs = np.asarray(observed_px, dtype=np.float64)[:, :2]
    c_obs = obs - obs[ids.NOSE_TIP]
    z = float(z0)
    for it in range(1, max_iter + 1):
        pts = metric_shape + nose_ray * z
        proj = intr.project(pts)
        c_proj = proj - proj[ids.NOSE_TIP]
        denom = float((c_proj * c_proj).sum())
        if denom <= 0:
            raise MeasurementError("degenerate projection during depth refinement")
        k = float((c_proj * c_obs).sum()) / denom  # observed ~ k * projected
        if k <= 0:
            raise MeasurementError("projected and observed faces disagree in orientation")
        step = float(np.clip(z / k - z, -step_cap, step_cap))
        z += step
        if abs(step) < tol:
            return z, it
    return z, max_iter


class FaceScaleEstimator:
    """Robust running estimate of one person's metric face width (cm).

    Every frame offers its own iris-based width; frames with a strongly turned head, closed eyes
    or an implausible value are ignored. The estimate is the median of the last ``window``
    accepted values, so it keeps adapting (a new person, better lighting) without following
    single-frame noise. Until a frame is accepted, :meth:`value` returns None.
    """

    def __init__(
        self,
        window: int = constants.FACE_SCALE_WINDOW,
        max_angle_deg: float = constants.FACE_SCALE_MAX_ANGLE_DEG,
        width_range_cm: tuple[float, float] = constants.FACE_WIDTH_RANGE_CM,
    ):
        self._values: deque[float] = deque(maxlen=window)
        self.max_angle_deg = max_angle_deg
        self.width_range_cm = width_range_cm

    def offer(self, width_cm: float, R: np.ndarray, eyes_open: bool = True) -> bool:
        """Add one frame's estimate if usable; returns whether it was accepted."""
        yaw, pitch, _ = euler_angles_deg(R)
        ok = (
            eyes_open
            and math.isfinite(width_cm)
            and self.width_range_cm[0] <= width_cm <= self.width_range_cm[1]
            and abs(yaw) <= self.max_angle_deg
            and abs(pitch) <= self.max_angle_deg
        )
        if ok:
            self._values.append(float(width_cm))
        return ok

    def value(self) -> float | None:
        if not self._values:
            return None
        return float(np.median(np.fromiter(self._values, dtype=np.float64)))

    def reset(self) -> None:
        self._values.clear()

    def __len__(self) -> int:
        return len(self._values)


def euler_angles_deg(R: np.ndarray) -> tuple[float, float, float]:
    """(yaw, pitch, roll) in degrees of a head->camera rotation, R = Ry(yaw) Rx(pitch) Rz(roll).

    Head frame: x subject's left, y down, z into the head. Positive yaw turns the face towards the
    camera's +x (the subject's left as seen in the image), positive pitch turns the face down.
    """
    R = np.asarray(R, dtype=np.float64)
    pitch = math.asin(max(-1.0, min(1.0, -R[1, 2])))
    yaw = math.atan2(R[0, 2], R[2, 2])
    roll = math.atan2(R[1, 0], R[1, 1])
    return math.degrees(yaw), math.degrees(pitch), math.degrees(roll)


def rotation_from_euler_deg(yaw: float, pitch: float, roll: float) -> np.ndarray:
    """Inverse of :func:`euler_angles_deg`: R = Ry(yaw) @ Rx(pitch) @ Rz(roll)."""
    y, p, r = (math.radians(a) for a in (yaw, pitch, roll))
    Ry = np.array([[math.cos(y), 0, math.sin(y)], [0, 1, 0], [-math.sin(y), 0, math.cos(y)]])
    Rx = np.array([[1, 0, 0], [0, math.cos(p), -math.sin(p)], [0, math.sin(p), math.cos(p)]])
    Rz = np.array([[math.cos(r), -math.sin(r), 0], [math.sin(r), math.cos(r), 0], [0, 0, 1]])
    return Ry @ Rx @ Rz


def reconstruct_face(
    landmarks_px: np.ndarray,
    intr: Intrinsics,
    face_model: FaceModel,
    face_width_cm: float | None = None,
    method: str = constants.HEAD_POSE_METHOD,
) -> FaceReconstruction:
    """Metric head pose of one face. ``face_width_cm`` is the person's face width (e.g. from a
    :class:`FaceScaleEstimator`); None uses this frame's own iris-based width. ``method``:
    ``"paper"`` or ``"perspective"`` (module doc)."""
    _check_method(method)
    lm = np.asarray(landmarks_px, dtype=np.float64)
    if lm.shape != (478, 3):
        raise ValueError(f"expected (478, 3) landmarks, got {lm.shape}")
    iris_px = iris_diameter(lm[:, :2], "paper")  # the measurability test is the same for both methods
    if iris_px < constants.MIN_IRIS_DIAMETER_PX:
        raise MeasurementError(
            f"face too small to measure: iris diameter {iris_px:.1f} px < {constants.MIN_IRIS_DIAMETER_PX} px"
        )
    unit = unit_depth_cloud(lm, intr)
    frame_width = face_width_from_iris(unit, method)
    width = float(face_width_cm) if face_width_cm else frame_width
    # Nose-centred, unit face width, then metric (paper eqs. for x^F and x^F').
    d_w = float(np.linalg.norm(unit[ids.FACE_LEFT_EDGE] - unit[ids.FACE_RIGHT_EDGE]))
    shape = (unit - unit[ids.NOSE_TIP]) / d_w * width
    nose_ray = unit[ids.NOSE_TIP] / unit[ids.NOSE_TIP, 2]
    z_nose, iters = refine_depth(shape, lm, nose_ray, intr)
    cloud = shape + nose_ray * z_nose
    sel = face_model.procrustes_ids
    w = face_model.procrustes_weights
    R, s, t = weighted_procrustes(face_model.vertices[sel], cloud[sel], w)
    R, t = refine_rotation(intr.rays(lm[sel, :2]), s * face_model.vertices[sel], rotation_weights(face_model, method), R, t)
    right = (cloud[ids.RIGHT_EYE_OUTER] + cloud[ids.RIGHT_EYE_INNER]) / 2.0
    left = (cloud[ids.LEFT_EYE_INNER] + cloud[ids.LEFT_EYE_OUTER]) / 2.0
    return FaceReconstruction(
        R=R,
        t_cm=t,
        scale=s,
        face_origin_cm=(right + left) / 2.0,
        eye_centers_cm={"right": right, "left": left},
        landmarks_cm=cloud,
        face_width_cm=width,
        frame_face_width_cm=frame_width,
        iris_diameter_px=iris_px,
        depth_iterations=iters,
    )
