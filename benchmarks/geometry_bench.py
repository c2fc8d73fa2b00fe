"""Per-frame cost of the Python geometry core (and of MediaPipe, for scale).

    .venv/bin/python benchmarks/geometry_bench.py [--repeats 300]

Runs each stage on the golden-vector frames (real MediaPipe landmarks of the package-shipped
photos) and prints the median time per frame. Not a test: these machines are shared and noisy,
so compare stages against each other within one run.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import numpy as np

from webeyetrack.geometry.camera import Intrinsics
from webeyetrack.geometry.eye_patch import eye_patch_homography, warp_eye_patch
from webeyetrack.geometry.eye_state import eye_aspect_ratio
from webeyetrack.geometry.face_model import FaceModel
from webeyetrack.geometry.frame import FrameGeometry
from webeyetrack.geometry.golden import DEFAULT_OUT, read_rgb
from webeyetrack.geometry.head_pose import reconstruct_face


def _median_ms(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append((time.perf_counter() - t0) * 1000)
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=300)
    args = ap.parse_args()
    doc = json.loads((DEFAULT_OUT / "geometry_vectors.json").read_text())
    fm = FaceModel.load()
    rows: dict[str, list[float]] = {}
    for case in doc["cases"]:
        intr = Intrinsics(**case["intrinsics"])
        lm = np.array(case["landmarks_px"])
        img = read_rgb(DEFAULT_OUT / case["image"]["file"], case["image"]["width"], case["image"]["height"])
        rec = reconstruct_face(lm, intr, fm)
        H = eye_patch_homography(rec, intr)
        geo = FrameGeometry(intr, fm)
        stages = {
            "eye state (EAR)": lambda lm=lm: eye_aspect_ratio(lm),
            "metric face + head pose": lambda lm=lm, intr=intr: reconstruct_face(lm, intr, fm),
            "eye-patch homography": lambda rec=rec, intr=intr: eye_patch_homography(rec, intr),
            "eye-patch warp 128x512": lambda img=img, H=H: warp_eye_patch(img, H),
            "FrameGeometry.process (all)": lambda lm=lm, img=img, geo=geo: geo.process(lm, img),
        }
        for name, fn in stages.items():
            rows.setdefault(name, []).append(_median_ms(fn, args.repeats))
    try:
        from webeyetrack.landmarks import FaceLandmarker

        img = read_rgb(DEFAULT_OUT / doc["cases"][0]["image"]["file"], 512, 512)
        with FaceLandmarker(static_image_mode=False) as lmk:
            lmk.detect(img)
            rows["(MediaPipe FaceMesh 512x512, tracking)"] = [_median_ms(lambda: lmk.detect(img), 30)]
    except Exception as exc:  # MediaPipe is context only; the table stands without it
        print(f"MediaPipe timing skipped: {exc}")
    print(f"{'stage':40s} {'median ms/frame':>16s}")
    for name, vals in rows.items():
        print(f"{name:40s} {statistics.median(vals):16.3f}")


if __name__ == "__main__":
    main()
