"""Pinhole camera intrinsics (OpenCV convention: x right, y down, z forward; pixels; cm)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from webeyetrack import constants


@dataclass(frozen=True)
class Intrinsics:
    """Focal lengths and principal point in pixels, for an image of ``width`` x ``height``."""

    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int

    @classmethod
    def from_focal(
        cls, width: int, height: int, focal_px: float, cx: float | None = None, cy: float | None = None
    ) -> Intrinsics:
        """Real intrinsics: a known focal length (square pixels); principal point default = centre."""
        if focal_px <= 0:
            raise ValueError("focal length must be positive")
        return cls(
            float(focal_px),
            float(focal_px),
            (width - 1) / 2.0 if cx is None else float(cx),
            (height - 1) / 2.0 if cy is None else float(cy),
            int(width),
            int(height),
        )

    @classmethod
    def from_fov(cls, width: int, height: int, hfov_deg: float = constants.DEFAULT_HFOV_DEG) -> Intrinsics:
        """Assumed intrinsics: focal length from a horizontal field of view, principal point at the
        image centre ``((W-1)/2, (H-1)/2)``. ``f = W / (2 tan(hfov/2))``."""
        if not 1.0 < hfov_deg < 179.0:
            raise ValueError("horizontal field of view must be between 1 and 179 degrees")
        f = width / (2.0 * math.tan(math.radians(hfov_deg) / 2.0))
        return cls.from_focal(width, height, f)

    @property
    def matrix(self) -> np.ndarray:
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    def project(self, points_cm: np.ndarray) -> np.ndarray:
        """Project camera-frame points (N, 3) in cm to pixels (N, 2)."""
        p = np.asarray(points_cm, dtype=np.float64)
        return np.stack([self.fx * p[:, 0] / p[:, 2] + self.cx, self.fy * p[:, 1] / p[:, 2] + self.cy], axis=1)

    def rays(self, pixels: np.ndarray) -> np.ndarray:
        """Back-project pixels (N, 2) to rays (N, 3) with z = 1."""
        px = np.asarray(pixels, dtype=np.float64)
        return np.stack([(px[:, 0] - self.cx) / self.fx, (px[:, 1] - self.cy) / self.fy, np.ones(len(px))], axis=1)
