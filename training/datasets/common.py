"""What every real-dataset loader yields, and the conversion of those records into contract-(2) shards.

Frames of all datasets go through exactly the inference preprocessing: MediaPipe FaceMesh landmarks
(:class:`webeyetrack.landmarks.FaceLandmarker`) -> :class:`webeyetrack.geometry.frame.FrameGeometry`
(metric head pose, eye patch, eye features). Frames with no face, a face too small to measure, or
closed eyes are dropped and counted in the manifest, as the synthetic engine does.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm


@dataclass
class RawSample:
    """One labelled frame of a real dataset, before preprocessing.

    ``target_norm``: normalised PoG ([-0.5, 0.5]^2, +x right, +y down as the subject sees the
    screen). ``screen_cm``: (width, height) of the screen in cm. ``target_camera_cm``: the target in
    the camera frame (OpenCV axes, cm) when the dataset gives it, for the eye-to-target distance.
    ``camera``: (fx, fy, cx, cy) in pixels when the dataset is calibrated, else None (the converter
    then assumes the default field of view). ``pose_group``: a session id within the subject
    (frames recorded in one sitting), the closest real analogue of a synthetic head-pose cluster.
    """

    dataset: str
    subject: str
    frame_id: int
    target_norm: np.ndarray
    screen_cm: np.ndarray
    image_path: Path | None = None
    video_path: Path | None = None
    video_frame: int | None = None
    camera: tuple[float, float, float, float] | None = None
    target_camera_cm: np.ndarray | None = None
    pose_group: int = 0
    extras: dict = field(default_factory=dict)

    @property
    def target_cm(self) -> np.ndarray:
        """Target in cm from the screen's top-left."""
        return (np.asarray(self.target_norm, np.float64) + 0.5) * np.asarray(self.screen_cm, np.float64)


def read_frame(sample: RawSample, _cache: dict = {}) -> np.ndarray:  # noqa: B006 - per-process video cache
    """RGB uint8 image of a sample (an image file, or a frame of a video)."""
    import cv2

    if sample.image_path is not None:
        img = cv2.imread(str(sample.image_path), cv2.IMREAD_COLOR)
        if img is None:
            raise FileNotFoundError(f"cannot read image {sample.image_path}")
        return cv2.cvtColor(img, cv2.COLOR_BGR2RGB)
    if sample.video_path is None or sample.video_frame is None:
        raise ValueError(f"{sample.dataset}/{sample.subject}/{sample.frame_id}: no image and no video frame")
    cap = _cache.get(sample.video_path)
    if cap is None:
        for old in list(_cache.values()):
            old.release()
        _cache.clear()
        cap = cv2.VideoCapture(str(sample.video_path))
        _cache[sample.video_path] = cap
    cap.set(cv2.CAP_PROP_POS_FRAMES, sample.video_frame)
    ok, img = cap.read()
    if not ok:
        raise ValueError(f"cannot read frame {sample.video_frame} of {sample.video_path}")
    return cv2.cvtColor(img, cv2.COLOR_BGR2RGB)


def convert_to_shards(
    samples: Iterable[RawSample],
    out_dir: str | Path,
    landmarker=None,
    shard_size: int = 256,
    limit: int = 0,
    frame_reader: Callable[[RawSample], np.ndarray] = read_frame,
) -> dict:
    """Preprocess ``samples`` like inference does and write a contract-(2) shard directory.

    ``landmarker`` defaults to :class:`webeyetrack.landmarks.FaceLandmarker` (static images).
    Returns ``{"written": n, "dropped": {...}}``. Raises ``ValueError`` if no frame survives.
    """
    from webeyetrack.geometry.camera import Intrinsics
    from webeyetrack.geometry.face_model import FaceModel
    from webeyetrack.geometry.frame import FrameGeometry

    from ..blazegaze.data import write_shard_dir

    own = landmarker is None
    if own:
        from webeyetrack.landmarks import FaceLandmarker

        landmarker = FaceLandmarker(static_image_mode=True)
    face_model = FaceModel.load()
    geoms: dict[tuple, FrameGeometry] = {}
    cols: dict[str, list] = {k: [] for k in (
        "patch", "head_R", "face_origin_cm", "target_norm", "target_cm", "eye_features", "ear", "subject",
        "frame_id", "true_head_R", "true_face_origin_cm", "true_eye_to_target_cm", "pose_group")}
    dropped = {"no_face": 0, "too_small": 0, "eyes_closed": 0, "unreadable": 0}
    datasets = set()
    try:
        for n, s in enumerate(tqdm(samples, desc="preprocess", unit="frame")):
            if limit and n >= limit:
                break
            try:
                img = frame_reader(s)
            except (FileNotFoundError, ValueError):
                dropped["unreadable"] += 1
                continue
            h, w = img.shape[:2]
            intr = (Intrinsics(s.camera[0], s.camera[1], s.camera[2], s.camera[3], w, h) if s.camera
                    else Intrinsics.from_fov(w, h))
            key = (s.dataset, s.subject, w, h, s.camera)
            geom = geoms.setdefault(key, FrameGeometry(intr, face_model))  # per person: running face width
            lm = landmarker.detect(img)
            feats = geom.process(lm.landmarks_px if lm.face_present else None, img, lm.num_faces)
            if feats.status != "ok":
                dropped["no_face" if feats.status == "no_face" else "too_small"] += 1
                continue
            if feats.eye_state != "open":
                dropped["eyes_closed"] += 1
                continue
            r = feats.recon
            eyes = (np.asarray(r.eye_centers_cm["right"]) + np.asarray(r.eye_centers_cm["left"])) / 2
            if s.target_camera_cm is not None:
                dist = float(np.linalg.norm(np.asarray(s.target_camera_cm) - eyes))
            else:
                dist = float(np.linalg.norm(eyes))  # target on the camera's plane: ~ eye-to-camera
            datasets.add(s.dataset)
            cols["patch"].append(feats.eye_patch)
            cols["head_R"].append(np.asarray(r.R, np.float32))
            cols["face_origin_cm"].append(np.asarray(r.face_origin_cm, np.float32))
            cols["target_norm"].append(np.asarray(s.target_norm, np.float32))
            cols["target_cm"].append(s.target_cm.astype(np.float32))
            cols["eye_features"].append(np.asarray(feats.eye_features, np.float32))
            cols["ear"].append(np.asarray(feats.ear, np.float32))
            cols["subject"].append(f"{s.dataset}-{s.subject}")
            cols["frame_id"].append(int(s.frame_id))
            # Real datasets have no true head pose: the estimate stands in (documented in the manifest).
            cols["true_head_R"].append(np.asarray(r.R, np.float32))
            cols["true_face_origin_cm"].append(np.asarray(r.face_origin_cm, np.float32))
            cols["true_eye_to_target_cm"].append(np.float32(dist))
            cols["pose_group"].append(int(s.pose_group))
    finally:
        if own:
            landmarker.close()
    if not cols["patch"]:
        raise ValueError(f"no usable frame (dropped: {dropped})")
    arrays = {
        k: (np.array(v, dtype="<U64") if k == "subject" else np.asarray(
            v, dtype={"frame_id": np.int64, "pose_group": np.int32, "patch": np.uint8}.get(k, np.float32)))
        for k, v in cols.items()
    }
    write_shard_dir(out_dir, arrays, shard_size, generator={
        "source": sorted(datasets), "preprocessing": "FaceLandmarker + FrameGeometry (as at inference)",
        "true_head_pose": "not in the dataset: copies of the estimate"}, dropped=dropped)
    return {"written": len(arrays["patch"]), "dropped": dropped}
