"""Synthetic gaze data engine: rendered webcam faces with exact ground truth (issue #3).

Pipeline, one object per stage:

* :mod:`.identity` - a face identity lifted from a package-shipped photo onto a metric 3D mesh
  (MediaPipe canonical topology, head frame of :mod:`webeyetrack`), and :class:`~.identity.Subject`
  = identity x procedural variation (face shape, skin tone, eyes, iris, glasses, kappa).
* :mod:`.eyes` - ray-cast eyeballs (sclera, iris, pupil, corneal glint) and eyelid motion.
* :mod:`.render` - re-posing with a pinhole camera and a per-triangle affine texture warp.
* :mod:`.webcam` - backgrounds, lighting and webcam degradation.
* :mod:`.scene` - screen, targets, head poses, and the per-frame ground-truth labels.
* :mod:`.sweep`, :mod:`.check`, :mod:`.session`, :mod:`.dataset` - what the CLI runs.

Nothing here needs a GPU; everything is numpy + OpenCV on one core.
"""
