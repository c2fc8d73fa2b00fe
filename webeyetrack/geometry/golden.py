"""Golden vectors shared by the Python and JavaScript geometry tests.

``python -m webeyetrack.geometry.golden [--out tests/golden]`` runs MediaPipe on the openly
licensed face photos that ship in registry packages (scikit-image's ``astronaut``, matplotlib's
``grace_hopper.jpg``) and rotated/scaled variants, runs the Python geometry on the landmarks and
writes ``geometry_vectors.json`` plus the raw images it needs. The JS tests
(web/test/unit/geometry_parity.test.js) load the same landmarks and must reproduce the outputs.

Format of ``geometry_vectors.json``:

* ``tolerances``: ``rel`` (relative, floats), ``abs_floor`` (absolute, for values near zero),
  ``patch_mean_abs`` (mean absolute eye-patch pixel difference, 0..255 units).
* ``cases[]``: ``name``, ``image`` (``file`` = gzip of raw RGB bytes, row-major HxWx3 uint8;
  ``width``, ``height``), ``intrinsics`` (fx, fy, cx, cy, width, height), ``landmarks_px``
  (478x3), ``num_faces`` and ``expected``: ``ear`` [right, left], ``eye_state``,
  ``iris_diameter_px``, ``frame_face_width_cm``, ``face_width_cm``, ``R`` (3x3), ``t_cm``,
  ``scale``, ``face_origin_cm``, ``eye_centers_cm`` {right, left}, ``depth_iterations``,
  ``euler_deg`` [yaw, pitch, roll], ``patch_homography`` (3x3), ``patch_file`` (gzip raw RGB
  128x512x3), ``eye_features`` (see frame.EYE_FEATURE_NAMES). Computed per frame, without a
  face-scale history. ``expected_perspective``: ``frame_face_width_cm``, ``R``, ``t_cm``,
  ``scale``, ``face_origin_cm``, ``depth_iterations`` of the ``"perspective"`` head-pose method.
* ``procrustes_cases[]``: ``src``, ``dst``, ``w`` and the expected ``R``, ``s``, ``t``.
* ``screen_cases[]``: ``screen`` (Screen fields), ``norm`` and the expected ``cm``, ``px``,
  ``camera``, and ``other_norm``: the same point on ``other_screen`` (screen_transform).
* ``sequence``: landmarks of several frames of one person (``frames``), ``intrinsics``, and the
  ``face_width_cm`` that FrameGeometry's running estimate gives after each frame.

``landmark_vectors.json`` (``--landmarks-only`` writes just this one) pins the browser's CPU landmark
path (web/src/landmarks/) to Python's FaceMesh in video mode: ``cases[]`` with ``name`` (a case of
``geometry_vectors.json``, whose image and static-mode ``landmarks_px`` it reuses) and
``tracked_px`` (478x3): the landmarks of the ``TRACKED_FRAMES``-th call of FaceMesh
(``static_image_mode=False``) on that same image, i.e. after the region of interest has been
tracked from the previous frame's landmarks instead of the detector.
"""

from __future__ import annotations

import argparse
import gzip
import json
from pathlib import Path

import cv2
import numpy as np

from webeyetrack import paths
from webeyetrack.geometry.camera import Intrinsics
from webeyetrack.geometry.face_model import FaceModel
from webeyetrack.geometry.frame import FrameGeometry
from webeyetrack.geometry.head_pose import euler_angles_deg, reconstruct_face, weighted_procrustes
from webeyetrack.geometry.screen import Screen, screen_transform

DEFAULT_OUT = paths.REPO_ROOT / "tests" / "golden"


def source_images() -> dict[str, np.ndarray]:
    """The package-shipped face photos, RGB uint8."""
    import matplotlib.cbook as cbook
    import skimage.data

    with cbook.get_sample_data("grace_hopper.jpg") as f:
        grace = cv2.cvtColor(cv2.imdecode(np.frombuffer(f.read(), np.uint8), cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)
    return {"astronaut": skimage.data.astronaut(), "grace_hopper": grace}


def _rotate(img: np.ndarray, deg: float, scale: float = 1.0) -> np.ndarray:
    h, w = img.shape[:2]
    M = cv2.getRotationMatrix2D(((w - 1) / 2, (h - 1) / 2), deg, scale)
    return cv2.warpAffine(img, M, (w, h), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)


def variants() -> list[tuple[str, np.ndarray, Intrinsics]]:
    src = source_images()
    a, g = src["astronaut"], src["grace_hopper"]
    out = [
        ("astronaut", a, Intrinsics.from_fov(a.shape[1], a.shape[0])),
        ("astronaut_rot20", _rotate(a, 20), Intrinsics.from_fov(a.shape[1], a.shape[0])),
        ("astronaut_small", _rotate(a, 0, 0.7), Intrinsics.from_focal(a.shape[1], a.shape[0], 700.0)),
        ("grace_hopper", g, Intrinsics.from_focal(g.shape[1], g.shape[0], 800.0)),
        ("grace_hopper_rotm15", _rotate(g, -15), Intrinsics.from_fov(g.shape[1], g.shape[0], 70.0)),
        ("grace_hopper_zoom", _rotate(g, 5, 1.3), Intrinsics.from_focal(g.shape[1], g.shape[0], 900.0, 250.0, 300.0)),
    ]
    return out


def _write_rgb(path: Path, img: np.ndarray) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    data = gzip.compress(np.ascontiguousarray(img, dtype=np.uint8).tobytes(), compresslevel=9, mtime=0)
    path.write_bytes(data)


def read_rgb(path: Path, width: int, height: int) -> np.ndarray:
    with gzip.open(path, "rb") as f:
        return np.frombuffer(f.read(), np.uint8).reshape(height, width, 3)


def _intr_dict(i: Intrinsics) -> dict:
    return {"fx": i.fx, "fy": i.fy, "cx": i.cx, "cy": i.cy, "width": i.width, "height": i.height}


def _perspective_dict(r) -> dict:
    return {
        "frame_face_width_cm": r.frame_face_width_cm,
        "R": r.R.tolist(),
        "t_cm": r.t_cm.tolist(),
        "scale": r.scale,
        "face_origin_cm": r.face_origin_cm.tolist(),
        "depth_iterations": r.depth_iterations,
    }


def build(out: Path = DEFAULT_OUT) -> Path:
    from webeyetrack.landmarks import FaceLandmarker

    fm = FaceModel.load()
    cases = []
    with FaceLandmarker(static_image_mode=True) as lmk:
        for name, img, intr in variants():
            res = lmk.detect(img)
            if not res.face_present:
                raise RuntimeError(f"MediaPipe found no face in {name}")
            feats = FrameGeometry(intr, fm).process(res.landmarks_px, img, res.num_faces)
            if feats.status != "ok":
                raise RuntimeError(f"{name}: {feats.message}")
            r = feats.recon
            _write_rgb(out / "images" / f"{name}.rgb.gz", img)
            _write_rgb(out / "images" / f"{name}.patch.rgb.gz", feats.eye_patch)
            cases.append(
                {
                    "name": name,
                    "image": {"file": f"images/{name}.rgb.gz", "width": img.shape[1], "height": img.shape[0]},
                    "intrinsics": _intr_dict(intr),
                    "landmarks_px": res.landmarks_px.tolist(),
                    "num_faces": res.num_faces,
                    "expected": {
                        "ear": list(feats.ear),
                        "eye_state": feats.eye_state,
                        "iris_diameter_px": r.iris_diameter_px,
                        "frame_face_width_cm": r.frame_face_width_cm,
                        "face_width_cm": r.face_width_cm,
                        "R": r.R.tolist(),
                        "t_cm": r.t_cm.tolist(),
                        "scale": r.scale,
                        "face_origin_cm": r.face_origin_cm.tolist(),
                        "eye_centers_cm": {k: v.tolist() for k, v in r.eye_centers_cm.items()},
                        "depth_iterations": r.depth_iterations,
                        "euler_deg": list(euler_angles_deg(r.R)),
                        "patch_homography": feats.patch_homography.tolist(),
                        "patch_file": f"images/{name}.patch.rgb.gz",
                        "eye_features": feats.eye_features.tolist(),
                    },
                    # The selectable "perspective" head pose (constants.HEAD_POSE_METHODS), this
                    # frame alone (its own iris-based face width).
                    "expected_perspective": _perspective_dict(
                        reconstruct_face(res.landmarks_px, intr, fm, method="perspective")
                    ),
                }
            )
        # A sequence of one person (astronaut at several zooms and rotations, one camera).
        a = source_images()["astronaut"]
        intr = Intrinsics.from_focal(a.shape[1], a.shape[0], 650.0)
        geo = FrameGeometry(intr, fm)
        frames, widths = [], []
        for deg, sc in ((0, 1.0), (5, 0.9), (-8, 1.1), (12, 0.8), (0, 0.7), (-3, 1.2)):
            res = lmk.detect(_rotate(a, deg, sc))
            f = geo.process(res.landmarks_px)
            frames.append(res.landmarks_px.tolist())
            widths.append(f.recon.face_width_cm)
    rng = np.random.default_rng(7)
    pro = []
    for _ in range(4):
        src = rng.normal(size=(33, 3)) * 5
        w = rng.uniform(0.01, 0.1, size=33)
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        a_, b, c, d = q
        Rt = np.array(
            [
                [a_ * a_ + b * b - c * c - d * d, 2 * (b * c - a_ * d), 2 * (b * d + a_ * c)],
                [2 * (b * c + a_ * d), a_ * a_ - b * b + c * c - d * d, 2 * (c * d - a_ * b)],
                [2 * (b * d - a_ * c), 2 * (c * d + a_ * b), a_ * a_ - b * b - c * c + d * d],
            ]
        )
        dst = 0.9 * src @ Rt.T + rng.normal(size=3) * 10 + rng.normal(size=(33, 3)) * 0.05
        R, s, t = weighted_procrustes(src, dst, w)
        pro.append({"src": src.tolist(), "dst": dst.tolist(), "w": w.tolist(), "R": R.tolist(), "s": s, "t": t.tolist()})
    scr = []
    screens = (Screen(), Screen(52.7, 29.6, 2560, 1440, 2.5))

    def _screen_dict(sc: Screen) -> dict:
        return {"width_cm": sc.width_cm, "height_cm": sc.height_cm, "width_px": sc.width_px,
                "height_px": sc.height_px, "camera_offset_cm": sc.camera_offset_cm}

    for i, screen in enumerate(screens):
        other = screens[1 - i]
        for norm in ((0.0, 0.0), (-0.5, -0.5), (0.5, 0.5), (0.23, -0.41)):
            scr.append(
                {
                    "screen": _screen_dict(screen),
                    "norm": list(norm),
                    "cm": screen.norm_to_cm(norm).tolist(),
                    "px": screen.norm_to_px(norm).tolist(),
                    "camera": screen.norm_to_camera(norm).tolist(),
                    # the same physical point on the other screen (screen_transform)
                    "other_screen": _screen_dict(other),
                    "other_norm": screen_transform(screen, other).apply(norm).tolist(),
                }
            )
    doc = {
        "generator": "python -m webeyetrack.geometry.golden",
        "tolerances": {"rel": 1e-4, "abs_floor": 1e-6, "patch_mean_abs": 1.0},
        "cases": cases,
        "procrustes_cases": pro,
        "screen_cases": scr,
        "sequence": {"intrinsics": _intr_dict(intr), "frames": frames, "face_width_cm": widths},
    }
    out.mkdir(parents=True, exist_ok=True)
    path = out / "geometry_vectors.json"
    path.write_text(json.dumps(doc))
    return path


TRACKED_FRAMES = 3


def build_landmark_tracking(out: Path = DEFAULT_OUT) -> Path:
    """Write ``landmark_vectors.json``: FaceMesh's landmarks after tracking on each golden image."""
    from webeyetrack.landmarks import FaceLandmarker

    cases = []
    for name, img, _intr in variants():
        with FaceLandmarker(static_image_mode=False, max_num_faces=1) as lmk:
            for _ in range(TRACKED_FRAMES):
                res = lmk.detect(img)
        if not res.face_present:
            raise RuntimeError(f"{name}: no face in video mode")
        cases.append({"name": name, "tracked_px": res.landmarks_px.tolist()})
    out.mkdir(parents=True, exist_ok=True)
    path = out / "landmark_vectors.json"
    path.write_text(json.dumps({"generator": "webeyetrack.geometry.golden", "tracked_frames": TRACKED_FRAMES, "cases": cases}))
    return path


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT)
    ap.add_argument("--landmarks-only", action="store_true", help="write only landmark_vectors.json")
    args = ap.parse_args(argv)
    if not args.landmarks_only:
        print(f"wrote {build(args.out)}")
    print(f"wrote {build_landmark_tracking(args.out)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
