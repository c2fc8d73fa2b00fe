"""The scene: a screen with the camera above its top edge, a head in front of it, a target on the
screen, and the ground-truth labels of one rendered frame.

Geometry follows the shared contracts (see :mod:`webeyetrack.geometry.screen`): camera frame in cm,
screen in the camera's z = 0 plane, normalised targets in [-0.5, 0.5]^2 (+x right, +y down as
the participant sees the screen). Head pose ``X_cam = R @ X_head + t`` in the estimator's head
frame.

Head placement: ``distance_cm`` is the depth (camera z) of the midpoint of the two eyeball
centres; the head is placed with that midpoint at ``(x, y, distance)`` and rotated about it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from webeyetrack import constants
from webeyetrack.geometry import landmark_ids as ids
from webeyetrack.geometry.camera import Intrinsics
from webeyetrack.geometry.head_pose import euler_angles_deg, rotation_from_euler_deg
from webeyetrack.geometry.screen import Screen

from .identity import Subject, eye_kappa_deg, make_subject, subject_names
from .render import Lighting, RenderResult, render
from .webcam import Degradation, background, degrade, sample_lighting

#: Largest eye-in-head rotation we render (deg); beyond it a target is redrawn.
MAX_EYE_IN_HEAD_DEG = 38.0


@dataclass(frozen=True)
class ScreenRanges:
    """The participant's screen, drawn per pose group: a laptop or a monitor (diagonal in inches,
    16:9 or 16:10), the camera centred above its top edge by ``*_camera_cm``."""

    laptop_share: float = 0.5
    laptop_inch: tuple[float, float] = (13.0, 16.5)
    monitor_inch: tuple[float, float] = (21.5, 27.0)
    share_16_10: float = 0.3
    laptop_camera_cm: tuple[float, float] = (0.5, 1.5)
    monitor_camera_cm: tuple[float, float] = (1.0, 3.0)

    def sample(self, rng: np.random.Generator) -> Screen:
        laptop = rng.random() < self.laptop_share
        diag_cm = 2.54 * float(rng.uniform(*(self.laptop_inch if laptop else self.monitor_inch)))
        aspect = 16 / 10 if rng.random() < self.share_16_10 else 16 / 9
        h = diag_cm / math.hypot(aspect, 1.0)
        off = float(rng.uniform(*(self.laptop_camera_cm if laptop else self.monitor_camera_cm)))
        return Screen(width_cm=round(aspect * h, 2), height_cm=round(h, 2), camera_offset_cm=round(off, 2))


def model_screen() -> Screen:
    """The virtual screen dataset targets are normalised on (constants.MODEL_SCREEN_*)."""
    return Screen(width_cm=constants.MODEL_SCREEN_WIDTH_CM, height_cm=constants.MODEL_SCREEN_HEIGHT_CM,
                  camera_offset_cm=constants.MODEL_CAMERA_OFFSET_CM)


@dataclass(frozen=True)
class PoseRanges:
    """Sampling ranges (deg, cm). ``x``/``y``: eye-midpoint position in the camera frame (a
    person usually sits with their face near the middle of the webcam picture, a little below)."""

    yaw: tuple[float, float] = (-30.0, 30.0)
    pitch: tuple[float, float] = (-20.0, 20.0)
    roll: tuple[float, float] = (-8.0, 8.0)
    distance: tuple[float, float] = (40.0, 80.0)
    x: tuple[float, float] = (-7.0, 7.0)
    y: tuple[float, float] = (-2.0, 9.0)


@dataclass(frozen=True)
class CameraRanges:
    """Camera sampling: image sizes to choose from and a horizontal field of view range (deg)."""

    sizes: tuple[tuple[int, int], ...] = ((640, 480),)
    hfov_deg: tuple[float, float] = (52.0, 72.0)


def head_pose_for(subject: Subject, yaw: float, pitch: float, roll: float, eye_mid_cm: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(R, t)`` putting the subject's eyeball midpoint at ``eye_mid_cm`` (camera frame)."""
    R = rotation_from_euler_deg(yaw, pitch, roll)
    mid = (subject.eyes["right"].center + subject.eyes["left"].center) / 2.0
    return R, np.asarray(eye_mid_cm, dtype=np.float64) - R @ mid


def eye_in_head_deg(subject: Subject, R: np.ndarray, t: np.ndarray, target_cm: np.ndarray) -> float:
    """Largest angle (deg) between an eye's visual axis and the head's forward axis."""
    worst = 0.0
    fwd = R @ np.array([0.0, 0.0, -1.0])
    for eye in subject.eyes.values():
        c = R @ eye.center + t
        v = target_cm - c
        v /= np.linalg.norm(v)
        worst = max(worst, math.degrees(math.acos(float(np.clip(v @ fwd, -1, 1)))))
    return worst


def sample_target(rng: np.random.Generator, screen: Screen, subject: Subject, R: np.ndarray, t: np.ndarray,
                  margin: float = 0.02, tries: int = 30) -> np.ndarray:
    """A normalised screen target the eyes can reach without extreme rotation."""
    best, best_a = None, 1e9
    for _ in range(tries):
        n = rng.uniform(-0.5 + margin, 0.5 - margin, 2)
        a = eye_in_head_deg(subject, R, t, screen.norm_to_camera(n))
        if a <= MAX_EYE_IN_HEAD_DEG:
            return n
        if a < best_a:
            best, best_a = n, a
    return best


def labels(result: RenderResult, subject: Subject, intr: Intrinsics, screen: Screen, R: np.ndarray,
           t: np.ndarray, target_norm: np.ndarray, frame: str, **extra) -> dict:
    """The JSON-ready ground truth of one frame (fields documented in docs/synth/README.md)."""
    tn = np.asarray(target_norm, dtype=np.float64)
    tcm = screen.norm_to_cm(tn)
    tcam = screen.norm_to_camera(tn)
    m = result.mesh_cm
    corners = {"right": (ids.RIGHT_EYE_OUTER, ids.RIGHT_EYE_INNER), "left": (ids.LEFT_EYE_OUTER, ids.LEFT_EYE_INNER)}
    corner_mid = {s: (m[a] + m[b]) / 2.0 for s, (a, b) in corners.items()}
    eye_w = {s: float(np.linalg.norm(result.mesh_px[a] - result.mesh_px[b])) for s, (a, b) in corners.items()}
    yaw, pitch, roll = euler_angles_deg(R)
    blink = result.extras.get("blink", {"right": 0.0, "left": 0.0})

    def r(v, nd=5):
        return np.round(np.asarray(v, dtype=np.float64), nd).tolist()

    out = {
        "frame": frame,
        "subject": subject.name,
        "identity": subject.identity,
        "variation": subject.variation.index,
        "width": intr.width,
        "height": intr.height,
        "focal_px": round(float(intr.fx), 4),
        "principal_px": [round(float(intr.cx), 4), round(float(intr.cy), 4)],
        "head_R": r(R, 7),
        "head_t_cm": r(t),
        "head_euler_deg": r([yaw, pitch, roll], 4),
        "face_origin_cm": r((corner_mid["right"] + corner_mid["left"]) / 2.0),
        "eye_centers_cm": {s: r(result.eye_centers_cm[s]) for s in ("right", "left")},
        "gaze_dir": {s: r(result.gaze_dir[s], 7) for s in ("right", "left")},
        "optical_axis": {s: r(result.optical_axis[s], 7) for s in ("right", "left")},
        "target_norm": r(tn, 6),
        "target_cm": r(tcm),
        "target_camera_cm": r(tcam),
        "eye_to_target_cm": round(float(np.mean([np.linalg.norm(tcam - result.eye_centers_cm[s]) for s in ("right", "left")])), 4),
        "iris_px": {s: r(result.iris_px[s], 3) for s in ("right", "left")},
        "iris_diameter_px": round(result.iris_diameter_px, 3),
        "eye_width_px": {s: round(v, 3) for s, v in eye_w.items()},
        "mesh_px": r(result.mesh_px, 2),
        "blink": blink,
        "eyes_closed": bool(max(blink.values()) >= 0.6),
        "face_width_cm": round(subject.face_width_cm, 4),
        "iris_diameter_cm": round(subject.variation.iris_diameter_cm, 4),
        "kappa_deg": list(subject.variation.kappa_deg),  # the person's; each eye adds its own deviation
        "kappa_eye_deg": {s: list(eye_kappa_deg(subject.variation, subject.eyes[s].temporal_sign))
                          for s in ("right", "left")},
        "eyeball_radius_cm": round(subject.variation.eyeball_radius_cm, 4),
        "screen": {"width_cm": screen.width_cm, "height_cm": screen.height_cm,
                   "camera_offset_cm": screen.camera_offset_cm},
    }
    out.update(extra)
    return out


@dataclass
class FrameSampler:
    """Draws random frames: subject, head pose, target, blink, light, background, degradation."""

    seed: int = 0
    subjects: tuple[str, ...] | None = None
    n_subjects: int = 60
    poses: PoseRanges = PoseRanges()
    cameras: CameraRanges = CameraRanges()
    screen: Screen = Screen()
    focal_px: float | None = None  # fixed focal length (px); None samples the field of view
    degradation: float = 1.0  # strength, 0 = clean renders
    blink_prob: float = 0.0

    def __post_init__(self) -> None:
        self.rng = np.random.default_rng(self.seed)
        names = self.subjects or tuple(subject_names(self.n_subjects))
        self.names = tuple(names)

    def subject(self, name: str) -> Subject:
        ident, v = name.rsplit("-v", 1)
        return make_subject(ident, int(v))

    def intrinsics(self) -> Intrinsics:
        w, h = self.cameras.sizes[int(self.rng.integers(len(self.cameras.sizes)))]
        if self.focal_px:
            return Intrinsics.from_focal(w, h, self.focal_px)
        return Intrinsics.from_fov(w, h, float(self.rng.uniform(*self.cameras.hfov_deg)))

    def sample(self, frame: str = "", subject: str | None = None, yaw: float | None = None,
               pitch: float | None = None, distance: float | None = None,
               target_norm: np.ndarray | None = None) -> tuple[np.ndarray, dict, RenderResult]:
        """Render one frame; returns (image RGB uint8, labels, render result)."""
        rng = self.rng
        name = subject or self.names[int(rng.integers(len(self.names)))]
        subj = self.subject(name)
        intr = self.intrinsics()
        p = self.poses
        yaw = float(rng.uniform(*p.yaw)) if yaw is None else float(yaw)
        pitch = float(rng.uniform(*p.pitch)) if pitch is None else float(pitch)
        roll = float(rng.uniform(*p.roll))
        dist = float(rng.uniform(*p.distance)) if distance is None else float(distance)
        # Keep the head in the picture: limit the lateral offset by the field of view.
        half_w = 0.55 * dist * (intr.width / 2) / intr.fx
        half_h = 0.55 * dist * (intr.height / 2) / intr.fy
        x = float(np.clip(rng.uniform(*p.x), -half_w, half_w))
        y = float(np.clip(rng.uniform(*p.y), -half_h, half_h))
        R, t = head_pose_for(subj, yaw, pitch, roll, np.array([x, y, dist]))
        tn = sample_target(rng, self.screen, subj, R, t) if target_norm is None else np.asarray(target_norm, float)
        blink = 0.0
        if self.blink_prob > 0 and rng.random() < self.blink_prob:
            blink = float(rng.uniform(0.3, 1.0))
        light = sample_lighting(rng) if self.degradation > 0 else Lighting()
        bg = background(rng, intr.width, intr.height)
        res = render(subj, intr, R, t, self.screen.norm_to_camera(tn), blink=blink,
                     pupil_scale=float(rng.uniform(0.8, 1.25)), lighting=light, background=bg)
        deg = Degradation.sample(rng, self.degradation)
        img = degrade(res.image, deg, rng)
        lab = labels(res, subj, intr, self.screen, R, t, tn, frame,
                     degradation={"blur_sigma_px": round(deg.blur_sigma_px, 3), "jpeg_quality": deg.jpeg_quality,
                                  "noise_sigma": round(deg.noise_sigma, 3)})
        return img, lab, res
