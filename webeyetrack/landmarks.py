"""Face landmarks behind one small interface: MediaPipe FaceMesh (0.10.21, ``refine_landmarks``).

``FaceLandmarker.detect(image_rgb) -> LandmarkResult`` with 478 landmarks in **pixels**
(``u, v`` plus MediaPipe's relative depth scaled by the image width, see :mod:`webeyetrack`).
When several faces are visible the largest (by landmark bounding-box area) is returned and
``num_faces`` says how many were found. No face gives ``face_present=False`` and no landmarks.

The browser twin is ``web/src/landmarks.js`` (npm ``@mediapipe/face_mesh`` 0.4.1633559619).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

NUM_LANDMARKS = 478


@dataclass(frozen=True)
class LandmarkResult:
    face_present: bool
    landmarks_px: np.ndarray | None  # (478, 3) float64, pixels (see module doc); None without a face
    num_faces: int
    image_size: tuple[int, int]  # (width, height) in pixels


class FaceLandmarker:
    """MediaPipe FaceMesh with iris refinement.

    ``static_image_mode=True`` runs the detector on every image (folders of photos);
    ``False`` tracks across video frames (faster, temporally smoother).
    """

    def __init__(
        self,
        static_image_mode: bool = True,
        max_num_faces: int = 4,
        min_detection_confidence: float = 0.5,
        min_tracking_confidence: float = 0.5,
    ):
        from mediapipe.python.solutions import face_mesh

        self._mesh = face_mesh.FaceMesh(
            static_image_mode=static_image_mode,
            max_num_faces=max_num_faces,
            refine_landmarks=True,
            min_detection_confidence=min_detection_confidence,
            min_tracking_confidence=min_tracking_confidence,
        )

    def detect(self, image_rgb: np.ndarray) -> LandmarkResult:
        """Find the largest face in an RGB uint8 image of shape (H, W, 3)."""
        if image_rgb is None or image_rgb.ndim != 3 or image_rgb.shape[2] != 3:
            raise ValueError("expected an RGB image of shape (H, W, 3)")
        h, w = image_rgb.shape[:2]
        image = np.ascontiguousarray(image_rgb, dtype=np.uint8)
        res = self._mesh.process(image)
        faces = res.multi_face_landmarks or []
        if not faces:
            return LandmarkResult(False, None, 0, (w, h))
        best, best_area = None, -1.0
        for face in faces:
            pts = np.array([(p.x * w, p.y * h, p.z * w) for p in face.landmark], dtype=np.float64)
            span = pts[:, :2].max(axis=0) - pts[:, :2].min(axis=0)
            area = float(span[0] * span[1])
            if area > best_area:
                best, best_area = pts, area
        if best.shape[0] != NUM_LANDMARKS:
            raise RuntimeError(f"MediaPipe returned {best.shape[0]} landmarks, expected {NUM_LANDMARKS}")
        return LandmarkResult(True, best, len(faces), (w, h))

    def close(self) -> None:
        self._mesh.close()

    def __enter__(self) -> FaceLandmarker:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
