"""Eyeballs: gaze geometry (visual/optical axes, vergence, kappa), lid motion and ray casting.

All inputs are in the **camera frame** (cm) unless said otherwise. The eyeball is a sphere of
radius ``radius`` about its rotation centre; the iris is the spherical cap within
``asin(iris_radius / radius)`` of the optical axis, the pupil a smaller cap, and the corneal
glint the specular reflection of a point light on that sphere.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .identity import EyeModel

#: Upper lid displacement per radian of eye elevation (head frame, cm/rad; positive = lid up).
UPPER_LID_FOLLOW_CM_PER_RAD = 0.7
LOWER_LID_FOLLOW_CM_PER_RAD = 0.2


@dataclass(frozen=True)
class EyeAppearance:
    iris_rgb: np.ndarray  # (3,)
    sclera_rgb: np.ndarray  # (3,)
    iris_texture: np.ndarray  # (A, Rr) multiplicative pattern
    pupil_radius: float  # cm
    iris_radius: float  # cm
    radius: float  # cm


def orthonormal_frame(axis: np.ndarray, up_hint: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors perpendicular to ``axis``: e1 ~ perpendicular to ``up_hint``, e2 = axis x e1."""
    e1 = np.cross(up_hint, axis)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(axis, e1)
    return e1, e2


def iris_points(center: np.ndarray, axis: np.ndarray, radius: float, iris_radius: float, up_hint: np.ndarray) -> np.ndarray:
    """Iris centre (centre of the limbus circle) and 4 limbus points (side, top, other side,
    bottom), (5, 3) in the frame of the inputs."""
    c = center + math.sqrt(max(radius**2 - iris_radius**2, 0.0)) * axis
    e1, e2 = orthonormal_frame(axis, up_hint)
    # e2 points along -up_hint ("down" if up_hint is up); "top" is -e2.
    return np.stack([c, c + iris_radius * e1, c - iris_radius * e2, c - iris_radius * e1, c + iris_radius * e2])


def shade_eye(
    rays: np.ndarray,
    center: np.ndarray,
    axis: np.ndarray,
    app: EyeAppearance,
    up_hint: np.ndarray,
    light_pos: np.ndarray,
    light_dir: np.ndarray,
) -> np.ndarray:
    """Colour (N, 3) float RGB 0-255 of camera rays ``rays`` (N, 3, any length) on the eyeball.

    Rays that miss the sphere (the far eye corners) get a shadowed pinkish sclera.
    """
    d = rays / np.linalg.norm(rays, axis=1, keepdims=True)
    b = d @ center
    disc = b * b - (center @ center - app.radius**2)
    hit = disc > 0
    tt = b - np.sqrt(np.maximum(disc, 0.0))
    P = d * tt[:, None]
    n = (P - center) / app.radius
    cosang = np.clip(n @ axis, -1.0, 1.0)
    sin_ang = np.sqrt(np.maximum(1.0 - cosang**2, 0.0))
    rho = app.radius * sin_ang / app.iris_radius  # distance from the axis in iris radii (front cap)
    front = cosang > 0
    e1, e2 = orthonormal_frame(axis, up_hint)
    phi = np.arctan2(n @ e2, n @ e1)
    A, Rr = app.iris_texture.shape
    ai = ((phi + np.pi) / (2 * np.pi) * A).astype(np.int64) % A
    ri = np.clip((rho * Rr).astype(np.int64), 0, Rr - 1)
    iris_col = app.iris_rgb[None, :] * app.iris_texture[ai, ri][:, None]
    pupil_rho = app.pupil_radius / app.iris_radius
    pupil_edge = np.clip((rho - pupil_rho) / 0.06, 0.0, 1.0)[:, None]
    iris_col = iris_col * pupil_edge + np.array([14.0, 11.0, 11.0]) * (1 - pupil_edge)
    # Sclera: slightly redder and darker away from the cornea.
    away = np.clip((1.0 - cosang) / 1.2, 0.0, 1.0)[:, None]
    sclera = app.sclera_rgb[None, :] * (1 - 0.18 * away) + np.array([30.0, -10.0, -12.0]) * away
    limbus = np.clip((rho - 0.97) / 0.08, 0.0, 1.0)[:, None]
    limbus = np.where(front[:, None], limbus, 1.0)
    col = iris_col * (1 - limbus) + sclera * limbus
    lam = 0.6 + 0.4 * np.clip(n @ light_dir, 0.0, 1.0)
    col = col * lam[:, None]
    # Corneal glint: Blinn-Phong highlight of the point light, on the cornea only.
    to_l = light_pos[None, :] - P
    to_l /= np.linalg.norm(to_l, axis=1, keepdims=True)
    h = to_l - d
    h /= np.linalg.norm(h, axis=1, keepdims=True)
    spec = np.clip(np.sum(n * h, axis=1), 0.0, 1.0) ** 900
    spec *= (front & (rho < 1.05)).astype(np.float64)
    col = col + 255.0 * spec[:, None]
    miss = np.array([168.0, 122.0, 118.0])
    return np.where(hit[:, None], col, miss[None, :])


def elevation(axis_head: np.ndarray) -> float:
    """Elevation (rad, + = up) of a head-frame gaze direction (head y is down, -z is forward)."""
    return math.asin(float(np.clip(-axis_head[1], -1.0, 1.0)))


def move_lids(X: np.ndarray, eye: EyeModel, elev_rad: float, blink: float) -> None:
    """Move one eye's lid vertices (head frame, in place) for gaze elevation and blink (0..1)."""
    up_i = eye.upper[1:-1]
    lo_i = eye.lower[1:-1]
    d_up = -UPPER_LID_FOLLOW_CM_PER_RAD * elev_rad
    d_lo = -LOWER_LID_FOLLOW_CM_PER_RAD * elev_rad
    y_up = X[up_i, 1] + d_up
    y_lo = X[lo_i, 1] + d_lo
    y_up = np.minimum(y_up, y_lo - 0.03)
    # Blink: the upper lid falls onto the lower one.
    y_up_b = y_up + blink * (y_lo - 0.005 - y_up)
    delta = y_up_b - X[up_i, 1]
    X[up_i, 1] = y_up_b
    X[eye.ring1, 1] += 0.6 * delta
    X[eye.ring2, 1] += 0.25 * delta
    X[lo_i, 1] = y_lo
    X[eye.lower_ring1, 1] += 0.5 * d_lo
