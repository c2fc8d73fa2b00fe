"""WebEyeTrack: webcam eye tracking with metric head pose and few-shot personalised BlazeGaze.

Conventions used everywhere in this package (and in the JavaScript library under ``web/``):

* **Camera frame** (OpenCV): x right, y down, z forward (away from the camera, into the scene).
  Lengths are in **centimetres**.
* **Image / pixel frame**: u right, v down, origin at the top-left pixel's centre.
* **Landmarks**: MediaPipe FaceMesh with iris refinement, 478 points, as an (478, 3) array in
  pixels: ``(u, v, z)`` where ``z`` is MediaPipe's relative depth multiplied by the image width
  (so it has the same scale as ``u``), smaller = nearer the camera.
* **Head frame**: MediaPipe's canonical face model turned into the OpenCV convention (its y and z
  flipped): x towards the subject's left (image right for a frontal face), y down, z into the head.
  ``R`` (3x3) and ``t`` (cm) map head-frame points into the camera frame: ``X_cam = R @ X_head + t``.
  A face looking straight into the camera has ``R = I``.
* **Point of gaze (PoG)**: normalised screen coordinates in [-0.5, 0.5]^2 with (0, 0) at the screen
  centre, +x right and +y down as the participant sees the screen.
* **Time**: milliseconds.
* "Right eye" always means the subject's right eye (MediaPipe's iris 468, corners 33/133).
"""

import os as _os

# TensorFlow (pulled in by mediapipe) is very chatty on import; keep the CLI output readable.
_os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "2")

__version__ = "0.1.0"
