"""Screen geometry: normalised point of gaze <-> cm <-> px, and the screen plane in the camera frame.

* Normalised PoG: [-0.5, 0.5]^2, (0, 0) at the screen centre, +x right and +y down as the
  participant sees the screen.
* Screen cm / px: origin at the screen's top-left corner, +x right, +y down.
* Placement: the camera sits at the top centre, ``camera_offset_cm`` above the screen's top edge,
  and the screen lies in the camera's z = 0 plane facing the user. The camera faces the user, so
  the user's right is the camera's -x: screen point (x_s, y_s) cm is at camera
  ``(W/2 - x_s, camera_offset_cm + y_s, 0)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from webeyetrack import constants


@dataclass(frozen=True)
class Screen:
    width_cm: float = constants.DEFAULT_SCREEN_WIDTH_CM
    height_cm: float = constants.DEFAULT_SCREEN_HEIGHT_CM
    width_px: int = 1920
    height_px: int = 1080
    camera_offset_cm: float = constants.DEFAULT_CAMERA_OFFSET_CM

    def norm_to_cm(self, norm) -> np.ndarray:
        n = np.asarray(norm, dtype=np.float64)
        return np.stack([(n[..., 0] + 0.5) * self.width_cm, (n[..., 1] + 0.5) * self.height_cm], axis=-1)

    def cm_to_norm(self, cm) -> np.ndarray:
        c = np.asarray(cm, dtype=np.float64)
        return np.stack([c[..., 0] / self.width_cm - 0.5, c[..., 1] / self.height_cm - 0.5], axis=-1)

    def norm_to_px(self, norm) -> np.ndarray:
        n = np.asarray(norm, dtype=np.float64)
        return np.stack([(n[..., 0] + 0.5) * self.width_px, (n[..., 1] + 0.5) * self.height_px], axis=-1)

    def px_to_norm(self, px) -> np.ndarray:
        p = np.asarray(px, dtype=np.float64)
        return np.stack([p[..., 0] / self.width_px - 0.5, p[..., 1] / self.height_px - 0.5], axis=-1)

    def norm_to_camera(self, norm) -> np.ndarray:
        """Screen point(s) in the camera frame, cm."""
        c = self.norm_to_cm(norm)
        return np.stack(
            [self.width_cm / 2.0 - c[..., 0], self.camera_offset_cm + c[..., 1], np.zeros(c.shape[:-1])], axis=-1
        )

    def camera_to_norm(self, point_cm) -> np.ndarray:
        """Camera-frame point(s) on the screen plane (z = 0) to normalised screen coordinates."""
        p = np.asarray(point_cm, dtype=np.float64)
        cm = np.stack([self.width_cm / 2.0 - p[..., 0], p[..., 1] - self.camera_offset_cm], axis=-1)
        return self.cm_to_norm(cm)

    def ray_to_norm(self, origin_cm, direction) -> np.ndarray:
        """Where a ray (camera frame) meets the screen plane, normalised. Raises if it never does."""
        o = np.asarray(origin_cm, dtype=np.float64)
        d = np.asarray(direction, dtype=np.float64)
        if abs(d[2]) < 1e-12 or -o[2] / d[2] <= 0:
            raise ValueError("the ray does not reach the screen plane")
        return self.camera_to_norm(o + d * (-o[2] / d[2]))


def angular_error_deg(err_cm: float, distance_cm: float) -> float:
    """On-screen error (cm) seen from ``distance_cm`` away, in degrees of visual angle."""
    return math.degrees(math.atan2(err_cm, distance_cm))


@dataclass(frozen=True)
class ScreenTransform:
    """Per-axis affine map of normalised points from one screen to another: ``n' = n * scale + offset``.

    Both screens lie in the camera's z = 0 plane (the placement above), so a point of gaze is one
    physical point on that plane and re-expressing it on another screen is exact.
    """

    scale: tuple[float, float] = (1.0, 1.0)
    offset: tuple[float, float] = (0.0, 0.0)

    def apply(self, norm) -> np.ndarray:
        n = np.asarray(norm, dtype=np.float64)
        return n * np.asarray(self.scale) + np.asarray(self.offset)

    def invert(self, norm) -> np.ndarray:
        n = np.asarray(norm, dtype=np.float64)
        return (n - np.asarray(self.offset)) / np.asarray(self.scale)

    @property
    def identity(self) -> bool:
        return self.scale == (1.0, 1.0) and self.offset == (0.0, 0.0)


def screen_transform(src: Screen, dst: Screen) -> ScreenTransform:
    """The map taking normalised points on ``src`` to the same camera-plane points on ``dst``
    (``dst.camera_to_norm(src.norm_to_camera(n))`` in closed form).

    BlazeGaze answers on the screen it was trained for (its model card's ``output_screen``); the
    tracker re-expresses that answer on the participant's screen, and calibration targets the
    other way, so a model trained on one screen size serves any other."""
    sx = src.width_cm / dst.width_cm
    sy = src.height_cm / dst.height_cm
    oy = (src.camera_offset_cm - dst.camera_offset_cm + 0.5 * (src.height_cm - dst.height_cm)) / dst.height_cm
    return ScreenTransform((float(sx), float(sy)), (0.0, float(oy)))
