"""The normalised eye patch: a homography that maps the eye region to an upright, centred
128 x 512 (height x width) RGB strip (paper, Implementation, "Data Preprocessing").

The source region is a rectangle lying in the face plane (the head frame's x-y plane through the
face origin), ``EYE_PATCH_WIDTH_PER_EYE_DISTANCE`` eye-distances wide and a quarter of that high,
projected into the image with the intrinsics. Its four corners map to the patch's corners, so the
patch is upright (roll removed), centred on the eyes and of constant size whatever the distance.
Patch x runs along the head's x (the subject's right eye is on the left, as in the camera image),
patch y along the head's y (down). Pixel centres are at integer coordinates (OpenCV convention):
the rectangle's corners map to (-0.5, -0.5) and (W - 0.5, H - 0.5).
"""

from __future__ import annotations

import cv2
import numpy as np

from webeyetrack import constants
from webeyetrack.geometry.camera import Intrinsics
from webeyetrack.geometry.head_pose import FaceReconstruction

PATCH_H = constants.EYE_PATCH_HEIGHT
PATCH_W = constants.EYE_PATCH_WIDTH


def eye_patch_corners_cm(recon: FaceReconstruction) -> np.ndarray:
    """The eye rectangle's corners (top-left, top-right, bottom-right, bottom-left), camera frame, cm."""
    eye_dist = float(np.linalg.norm(recon.eye_centers_cm["left"] - recon.eye_centers_cm["right"]))
    half_w = constants.EYE_PATCH_WIDTH_PER_EYE_DISTANCE * eye_dist / 2.0
    half_h = half_w * PATCH_H / PATCH_W
    ax, ay = recon.R[:, 0], recon.R[:, 1]
    o = recon.face_origin_cm
    return np.array(
        [o - half_w * ax - half_h * ay, o + half_w * ax - half_h * ay, o + half_w * ax + half_h * ay, o - half_w * ax + half_h * ay]
    )


def eye_patch_homography(recon: FaceReconstruction, intr: Intrinsics) -> np.ndarray:
    """3x3 homography from image pixels to eye-patch pixels."""
    src = intr.project(eye_patch_corners_cm(recon)).astype(np.float64)
    dst = np.array([[-0.5, -0.5], [PATCH_W - 0.5, -0.5], [PATCH_W - 0.5, PATCH_H - 0.5], [-0.5, PATCH_H - 0.5]])
    return homography_from_points(src, dst)


def homography_from_points(src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """Exact homography through four point pairs (direct linear solve, h33 = 1)."""
    A = np.zeros((8, 8))
    b = np.zeros(8)
    for i, ((x, y), (u, v)) in enumerate(zip(src, dst, strict=True)):
        A[2 * i] = [x, y, 1, 0, 0, 0, -u * x, -u * y]
        A[2 * i + 1] = [0, 0, 0, x, y, 1, -v * x, -v * y]
        b[2 * i], b[2 * i + 1] = u, v
    h = np.linalg.solve(A, b)
    return np.append(h, 1.0).reshape(3, 3)


def warp_eye_patch(image_rgb: np.ndarray, H: np.ndarray) -> np.ndarray:
    """Bilinear warp of the image into the (128, 512, 3) uint8 patch; outside the image is black."""
    return cv2.warpPerspective(
        image_rgb, H, (PATCH_W, PATCH_H), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0
    )
