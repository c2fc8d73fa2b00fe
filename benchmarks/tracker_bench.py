"""Per-frame cost of the Python tracker (``webeyetrack.tracker.Tracker``), stage by stage.

    .venv/bin/python benchmarks/tracker_bench.py [--video V] [--frames 200] [--model DIR]

Stages (ms/frame, median / p90): MediaPipe landmarks (video mode), geometry (pose, eye state,
homography), eye-patch warp, BlazeGaze encoder, gaze head + smoothing + fixations; and the 9-point
personalisation (the model card's SGD on the head). Default input: scikit-image's astronaut moving
slightly (tests/tracker/conftest.py); default model: models_tfjs/blazegaze/ when it has a model
card, else the TEST FIXTURE (tiny architecture, random weights; the script says so).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

ROOT = Path(__file__).resolve().parents[1]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--video", type=Path, default=None)
    ap.add_argument("--frames", type=int, default=200)
    ap.add_argument("--model", type=Path, default=None)
    args = ap.parse_args(argv)
    from webeyetrack.geometry.eye_patch import warp_eye_patch
    from webeyetrack.geometry.head_pose import euler_angles_deg
    from webeyetrack.tracker import Tracker
    from webeyetrack.tracker.calibration import FrameRecord
    from webeyetrack.tracker.pipeline import FrameSummary

    trained = ROOT / "models_tfjs" / "blazegaze"
    model = args.model or (trained if (trained / "model_card.json").exists() else ROOT / "tests" / "tracker" / "fixtures" / "test_model")
    tr = Tracker(model_dir=model)
    if tr.model.test_fixture:
        print(f"NOTE: {tr.model.card['name']}: test fixture (tiny architecture, random weights)")
    if args.video:
        from webeyetrack.tracker.io import read_video

        _, it = read_video(args.video)
        frames = [rgb for k, _, rgb in it if k < args.frames]
    else:
        sys.path.insert(0, str(ROOT))
        from tests.tracker.conftest import face_frames

        base = face_frames(48, 640, 480)
        frames = [base[k % len(base)] for k in range(args.frames)]
    stages = {k: [] for k in ("landmarks", "geometry", "eye_patch", "encoder", "head_pipeline")}
    tr.model.head.set_weights(tr.model.initial_head)
    tr.model.personalised = True  # time the head on the shipped weights (no calibration needed)
    for k, rgb in enumerate(tqdm(frames, desc="frames", unit="frame")):
        t = k * 1000 / 30
        t0 = time.perf_counter()
        geom = tr._configure(rgb.shape[1], rgb.shape[0])
        lm = tr.landmarker.detect(rgb)
        t1 = time.perf_counter()
        f = geom.process(lm.landmarks_px if lm.face_present else None, None, lm.num_faces)
        t2 = time.perf_counter()
        if f.status != "ok":
            continue
        patch = warp_eye_patch(rgb, f.patch_homography)
        t3 = time.perf_counter()
        emb = tr.model.embed(patch)
        pose = tr.model.head_input(f.recon.R, f.recon.face_origin_cm, f.eye_features)
        t4 = time.perf_counter()
        raw = tr.model.predict(emb, pose)
        tr.pipeline.step(t, FrameSummary.from_features(f), raw)
        t5 = time.perf_counter()
        tr.collector.add_frame(FrameRecord(t, True, tuple(f.recon.face_origin_cm), tuple(euler_angles_deg(f.recon.R)), (emb, pose)))
        for name, a, b in (("landmarks", t0, t1), ("geometry", t1, t2), ("eye_patch", t2, t3), ("encoder", t3, t4), ("head_pipeline", t4, t5)):
            stages[name].append(1000 * (b - a))
    print("stage (ms/frame)   median     p90")
    for name, v in stages.items():
        v = np.array(v[10:] or v)
        print(f"{name:16s} {np.median(v):8.2f} {np.percentile(v, 90):8.2f}")
    total = sum(np.median(np.array(v[10:] or v)) for v in stages.values())
    print(f"sum of medians {total:.1f} ms -> {1000 / total:.1f} frames/s on one core")
    # 9-point personalisation on 10 samples per point
    recs = [r for r in tr.collector.frames if r.payload is not None][:90]
    rng = np.random.default_rng(0)
    tg = rng.uniform(-0.4, 0.4, (9, 2)).astype(np.float32)
    res = tr.model.adapt(np.stack([r.payload[0] for r in recs]), np.stack([r.payload[1] for r in recs]),
                         np.repeat(tg, int(np.ceil(len(recs) / 9)), axis=0)[: len(recs)])
    res = tr.model.adapt(np.stack([r.payload[0] for r in recs]), np.stack([r.payload[1] for r in recs]),
                         np.repeat(tg, int(np.ceil(len(recs) / 9)), axis=0)[: len(recs)])  # warm
    print(f"personalisation: {res.samples} samples, {res.steps} SGD steps: {res.ms:.0f} ms (second run)")
    tr.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
