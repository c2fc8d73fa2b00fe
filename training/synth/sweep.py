"""Head-pose sweeps with exact ground truth, for measuring the estimator's head-pose accuracy.

>>> from webeyetrack.training.synth.sweep import render_pose_sweep
>>> for image_rgb, lab in render_pose_sweep(100, seed=0):
...     R_true, t_true = np.array(lab["head_R"]), np.array(lab["head_t_cm"])

``lab`` is the frame's label dict (see docs/synth/README.md): ``head_R`` / ``head_t_cm`` are in
the estimator's head frame (``X_cam = R @ X_head + t``, cm), ``face_origin_cm`` is the midpoint
of the true eye-corner midpoints (the estimator's definition), ``focal_px`` / ``principal_px``
give the camera (build it with ``Intrinsics.from_focal(lab["width"], lab["height"],
lab["focal_px"])``).
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from .identity import subject_names
from .scene import CameraRanges, FrameSampler, PoseRanges


def render_pose_sweep(
    n: int,
    seed: int = 0,
    yaw_range: tuple[float, float] = (-25.0, 25.0),
    pitch_range: tuple[float, float] = (-15.0, 15.0),
    dist_range: tuple[float, float] = (45.0, 75.0),
    focal_px: float = 600.0,
    width: int = 640,
    height: int = 480,
    roll_range: tuple[float, float] = (-5.0, 5.0),
    n_subjects: int = 20,
    degradation: float = 1.0,
) -> Iterator[tuple[np.ndarray, dict]]:
    """Yield ``n`` renders ``(image_rgb (H, W, 3) uint8, labels dict)`` with head poses drawn
    uniformly from the ranges (deg; ``dist_range`` is the camera depth of the eye midpoint, cm),
    subjects cycling over ``n_subjects`` identity x variation combinations, eyes open, a random
    on-screen target, webcam degradation of the given strength (0 = clean)."""
    if n < 0:
        raise ValueError("n must be >= 0")
    if width <= 0 or height <= 0 or focal_px <= 0:
        raise ValueError("width, height and focal_px must be positive")
    sampler = FrameSampler(
        seed=seed,
        subjects=tuple(subject_names(n_subjects)),
        poses=PoseRanges(yaw=yaw_range, pitch=pitch_range, roll=roll_range, distance=dist_range),
        cameras=CameraRanges(sizes=((width, height),)),
        focal_px=focal_px,
        degradation=degradation,
    )
    for i in range(n):
        img, lab, _ = sampler.sample(frame=f"{i:06d}.png", subject=sampler.names[i % len(sampler.names)])
        yield img, lab
