"""``webeyetrack preprocess INPUT --out OUT.jsonl``: the geometry of every frame of a video, of one
image, or of every image in a folder, one JSON object per frame.

Fields: ``frame`` (file name, or frame index for a video), ``t_ms`` (video time; null for
images), ``face`` (bool), ``num_faces``, ``status`` (``ok`` | ``no_face`` | ``too_small`` |
``unreadable``), ``eye_state`` (``open``/``closed``), ``ear`` ([right, left]), ``R`` (3x3, head to
camera), ``face_origin_cm`` ([x, y, z], camera frame), ``face_width_cm`` and ``face_scale_cm``
(the same number: the metric face width 127-356 in use), ``distance_cm``, ``euler_deg``
([yaw, pitch, roll]), ``eye_patch`` (file name, with ``--patches``) and ``message`` when something
is wrong. Frames without a measurable face carry no pose.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from webeyetrack import constants

IMAGE_SUFFIXES = {".png", ".jpg", ".jpeg", ".bmp", ".webp", ".tif", ".tiff"}


def register(sub: argparse._SubParsersAction) -> None:
    from webeyetrack.cli import add_deprecated_alias

    p = sub.add_parser("preprocess", help="per-frame geometry (eye state, head pose, eye patch) of a video or images")
    p.add_argument("input", type=Path, help="a video file, an image file or a folder of images")
    p.add_argument("--out", type=Path, required=True, help="output JSON-lines file (replaced only once complete)")
    cam = p.add_mutually_exclusive_group()
    cam.add_argument("--focal-px", type=float, help="real focal length in pixels")
    cam.add_argument("--hfov-deg", type=float, help="assumed horizontal field of view without --focal-px (default 60)")
    add_deprecated_alias(cam, "--fov-deg", "--hfov-deg", "hfov_deg", type=float)
    p.add_argument("--cx", type=float, help="principal point x in px (default: image centre)")
    p.add_argument("--cy", type=float, help="principal point y in px (default: image centre)")
    p.add_argument("--patches", type=Path, help="write each eye patch as a PNG into this folder")
    p.add_argument("--ear-threshold", type=float, default=None, help="EAR below which the eyes count as closed")
    p.add_argument("--head-pose-method", choices=list(constants.HEAD_POSE_METHODS), default=constants.HEAD_POSE_METHOD,
                   help="'paper' (the paper's steps) or 'perspective' (horizontal iris diameter, equal refinement "
                        f"weights: about 3.3 vs 4.6 deg median rotation error, docs/headpose/); default {constants.HEAD_POSE_METHOD}")
    p.set_defaults(func=run)


def _intrinsics(args, width: int, height: int):
    from webeyetrack import constants
    from webeyetrack.geometry.camera import Intrinsics

    if args.focal_px:
        return Intrinsics.from_focal(width, height, args.focal_px, args.cx, args.cy)
    intr = Intrinsics.from_fov(width, height, getattr(args, "hfov_deg", None) or constants.DEFAULT_HFOV_DEG)
    if args.cx is not None or args.cy is not None:
        intr = Intrinsics.from_focal(width, height, intr.fx, args.cx, args.cy)
    return intr


def _image_files(folder: Path) -> list[Path]:
    files = sorted(p for p in folder.iterdir() if p.is_file() and p.suffix.lower() in IMAGE_SUFFIXES)
    if not files:
        from webeyetrack.cli import CLIError

        raise CLIError(f"{folder} holds no images ({', '.join(sorted(IMAGE_SUFFIXES))})")
    return files


def _iter_images(files: list[Path]) -> Iterator[tuple[str, float | None, np.ndarray | None, str]]:
    import cv2

    for path in files:
        bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
        if bgr is None:
            yield path.name, None, None, f"cannot read image {path.name}"
        else:
            yield path.name, None, cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB), ""


def _open_video(path: Path):
    import cv2

    from webeyetrack.cli import CLIError

    cap = cv2.VideoCapture(str(path))
    ok, first = cap.read() if cap.isOpened() else (False, None)
    if not ok:
        cap.release()
        raise CLIError(f"cannot decode video {path} (not a video, or a codec OpenCV's FFmpeg lacks)")
    cap.set(cv2.CAP_PROP_POS_FRAMES, 0)
    return cap


def _iter_video(cap) -> Iterator[tuple[int, float, np.ndarray, str]]:
    import cv2

    fps = cap.get(cv2.CAP_PROP_FPS) or 0.0
    index = 0
    while True:
        ok, bgr = cap.read()
        if not ok:
            break
        t_ms = cap.get(cv2.CAP_PROP_POS_MSEC)
        if (not t_ms and index) and fps > 0:
            t_ms = index * 1000.0 / fps
        yield index, float(t_ms), cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB), ""
        index += 1


def frame_record(frame, t_ms, feats, patch_name: str | None = None) -> dict:
    """The JSON object of one frame (see the module doc)."""
    from webeyetrack.geometry.head_pose import euler_angles_deg

    rec: dict = {"frame": frame, "t_ms": t_ms, "face": feats.face, "num_faces": feats.num_faces, "status": feats.status}
    if feats.face:
        rec["eye_state"] = feats.eye_state
        rec["ear"] = [round(float(e), 5) for e in feats.ear]
    if feats.status == "ok":
        r = feats.recon
        rec.update(
            R=np.round(r.R, 6).tolist(),
            face_origin_cm=np.round(r.face_origin_cm, 4).tolist(),
            face_width_cm=round(r.face_width_cm, 4),
            face_scale_cm=round(r.face_width_cm, 4),
            distance_cm=round(r.distance_cm, 4),
            euler_deg=[round(a, 3) for a in euler_angles_deg(r.R)],
        )
        if patch_name:
            rec["eye_patch"] = patch_name
    if feats.message:
        rec["message"] = feats.message
    return rec


def run(args: argparse.Namespace) -> int:
    import cv2

    from webeyetrack.cli import CLIError
    from webeyetrack.geometry.face_model import FaceModel, FaceModelError

    src: Path = args.input
    if not src.exists():
        raise CLIError(f"{src} does not exist")
    try:
        face_model = FaceModel.load()
    except FaceModelError as exc:
        raise CLIError(str(exc)) from exc
    is_video = src.is_file() and src.suffix.lower() not in IMAGE_SUFFIXES
    if is_video:
        cap = _open_video(src)
        total = int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) or None
        frames = _iter_video(cap)
    else:
        files = _image_files(src) if src.is_dir() else [src]
        total = len(files)
        frames = _iter_images(files)
    # Written next to --out and renamed at the end: a failed run leaves an existing --out as it was.
    partial = args.out.with_name(args.out.name + ".partial")
    try:
        if args.patches:
            args.patches.mkdir(parents=True, exist_ok=True)
        args.out.parent.mkdir(parents=True, exist_ok=True)
        out = partial.open("w")
    except OSError as exc:
        if is_video:
            cap.release()
        raise CLIError(f"cannot write {exc.filename or args.out}: {exc.strerror or exc}") from None
    kw = {"head_pose_method": args.head_pose_method}
    if args.ear_threshold is not None:
        kw["ear_threshold"] = args.ear_threshold
    counts: dict[str, int] = {}
    try:
        _write_frames(frames, total, is_video, args, face_model, kw, counts, out)
        out.close()
        partial.replace(args.out)
    finally:
        out.close()
        partial.unlink(missing_ok=True)
        if is_video:
            cap.release()
    summary = ", ".join(f"{k}: {v}" for k, v in sorted(counts.items()))
    print(f"wrote {args.out} ({sum(counts.values())} frames; {summary})", file=sys.stderr)
    return 0


def _write_frames(frames, total, is_video, args, face_model, kw, counts: dict[str, int], out) -> None:
    """Measure every frame and write its record to ``out``; ``counts`` tallies the statuses."""
    import cv2
    from tqdm import tqdm

    from webeyetrack.geometry.frame import FrameFeatures, FrameGeometry
    from webeyetrack.landmarks import FaceLandmarker

    geo = None
    with FaceLandmarker(static_image_mode=not is_video) as lmk:
        for frame, t_ms, img, err in tqdm(frames, total=total, unit="frame", disable=None, file=sys.stderr):
            if img is None:
                rec = {"frame": frame, "t_ms": t_ms, "face": False, "num_faces": 0, "status": "unreadable", "message": err}
                print(f"warning: {err}", file=sys.stderr)
            else:
                h, w = img.shape[:2]
                # A video is one person in front of one camera: keep the face-scale history.
                # Images are independent: fresh geometry (and intrinsics for their size) each.
                if geo is None or not is_video:
                    geo = FrameGeometry(_intrinsics(args, w, h), face_model, **kw)
                res = lmk.detect(img)
                feats = (
                    geo.process(res.landmarks_px, img if args.patches else None, res.num_faces)
                    if res.face_present
                    else FrameFeatures(status="no_face", message="no face in the frame")
                )
                patch_name = None
                if args.patches and feats.eye_patch is not None:
                    stem = Path(str(frame)).stem if not is_video else f"{frame:06d}"
                    patch_name = f"{stem}_eyes.png"
                    cv2.imwrite(str(args.patches / patch_name), cv2.cvtColor(feats.eye_patch, cv2.COLOR_RGB2BGR))
                rec = frame_record(frame, t_ms, feats, patch_name)
            counts[rec["status"]] = counts.get(rec["status"], 0) + 1
            out.write(json.dumps(rec) + "\n")
