"""Probes of personalisation on the calibration_correction sessions, on cached per-frame embeddings.

For each session (rendered by benchmarks/calibration_correction.py into build/bench/correction/),
the tracker measures every frame once (landmarks, head pose, embedding; cached in
build/bench/readout_probes/). Then, per frame and without the smoothing pipeline:

* ``card``: the card's head steps and output correction (as the tracker runs it);
* ``card, true pose``: the same with the renderer's exact head rotation and face position as the
  head's pose input, calibration included: how much of the error comes from head-pose estimation;
* ``readout ridge R``: the card's head steps, gain and offset, then the embedding readout
  (webeyetrack/tracker/correction.py) at each ridge of ``--ridges``, with the card's variance floor.

Printed per session and pooled: the accuracy (cm) of each dot's mean answer on the calibration
dots, the validation dots with the head still, and after the head moved.

    .venv/bin/python benchmarks/readout_probes.py [--model models_tfjs/blazegaze] [--sessions 0-11] [--ridges 4,8,16]
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

import numpy as np
from tqdm import tqdm

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(Path(__file__).resolve().parent))

import calibration_correction as cc  # noqa: E402


def parse_sessions(text: str) -> list[int]:
    out = []
    for part in text.split(","):
        a, _, b = part.partition("-")
        out += list(range(int(a), int(b) + 1)) if b else [int(a)]
    return out


def measure(i: int, model_dir: str, cache: Path):
    from webeyetrack.geometry.screen import Screen
    from webeyetrack.tracker import Tracker
    from webeyetrack.tracker.io import read_video

    label, script = cc.session_script(i)
    d = cc.render(script, ROOT / "build" / "bench" / "correction" / f"{i}-{script['subject']}")
    truth = list(csv.DictReader(open(d / "truth.csv")))
    sc = script["screen"]
    screen = Screen(width_cm=sc["width_cm"], height_cm=sc["height_cm"], camera_offset_cm=sc["camera_offset_cm"])
    tracker = Tracker(model_dir=model_dir, screen=screen, focal_px=320 / np.tan(np.radians(30)))
    f = cache / f"{i}-{script['subject']}.npz"
    if not f.exists():
        _, frames = read_video(d / "session.webm")
        try:
            ms = [tracker.measure(rgb, t) for _, t, rgb in tqdm(frames, desc=f"session {i}", unit="frame", leave=False)]
        finally:
            tracker.close()
        ok = np.array([m.embedding is not None for m in ms])
        first = ms[int(np.argmax(ok))]
        emb = np.zeros((len(ms), first.embedding.shape[0]), np.float32)
        pose = np.zeros((len(ms), first.pose.shape[0]), np.float32)
        for k, m in enumerate(ms):
            if m.embedding is not None:
                emb[k], pose[k] = m.embedding, m.pose
        f.parent.mkdir(parents=True, exist_ok=True)
        np.savez(f, t=np.array([m.t for m in ms]), ok=ok, emb=emb, pose=pose)
    return script, screen, truth, dict(np.load(f)), tracker


def probe(i: int, model_dir: str, cache: Path, ridges: list[float]) -> tuple[str, dict]:
    """One session: accuracy (calibration, still, moved) of each variant."""
    from webeyetrack.geometry.head_pose import rotation_from_euler_deg
    from webeyetrack.tracker.correction import fit_embedding_readout

    script, screen, truth, z, tracker = measure(i, model_dir, cache)
    model = tracker.model
    t, ok, emb, pose = z["t"], z["ok"], z["emb"], z["pose"]
    if len(truth) != len(t):
        raise SystemExit(f"session {i}: {len(truth)} truth rows for {len(t)} frames")
    cal = cc.windows(truth, "calibration")
    val = cc.windows(truth, "validation")
    phases = sorted({w["phase_index"] for w in val})
    size = np.array([screen.width_cm, screen.height_cm])
    calmask = np.zeros(len(t), bool)
    target = np.full((len(t), 2), np.nan)
    for w in cal:
        m = (t >= w["from"] - 1e-6) & (t <= w["to"] + 1e-6) & ok
        calmask |= m
        target[m] = w["target"]
    tgt = tracker.to_screen.invert(target[calmask]).astype(np.float32)

    def on_screen(out):
        xy = np.full((len(t), 2), np.nan)
        xy[ok] = tracker.to_screen.apply(out)
        return xy

    def card_answers(p_all):
        """Adapt on the calibration frames with pose input ``p_all``; corrected answers (gain and
        offset only) of all usable frames and of the calibration frames."""
        model.correction_options = {**(model.correction_options or {}), "embedding_ridge": None}
        model.adapt(emb[calmask], p_all[calmask], tgt)
        out, out_cal = (model._head(emb[m], p_all[m]).numpy() for m in (ok, calmask))
        if model.correction is not None:
            out, out_cal = model.correction.apply(out), model.correction.apply(out_cal)
        return out, out_cal

    preds = {}
    base, base_cal = card_answers(pose)
    preds["card (gain and offset)"] = on_screen(base)
    true_pose = np.stack([model.head_input(
        rotation_from_euler_deg(float(r["head_yaw_deg"]), float(r["head_pitch_deg"]), float(r["head_roll_deg"])),
        np.array([float(r[f"face_origin_{c}_cm"]) for c in "xyz"])) for r in truth]).astype(np.float32)
    preds["card, true pose"] = on_screen(card_answers(true_pose)[0])
    floor = cc.card_floor(model_dir)
    for ridge in ridges:
        r = fit_embedding_readout(emb[calmask], tgt - base_cal, ridge, floor)
        preds[f"readout ridge {ridge:g}"] = on_screen(base + r.apply(emb[ok]))
    row = {}
    for name, xy in preds.items():
        still, moved = (cc.dot_accuracy(t, xy, [w for w in val if w["phase_index"] == ph], size) for ph in (phases[0], phases[-1]))
        row[name] = (cc.dot_accuracy(t, xy, cal, size), still, moved)
    return script["subject"], row


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--model", default=str(ROOT / "models_tfjs" / "blazegaze"))
    ap.add_argument("--sessions", default="0-11")
    ap.add_argument("--ridges", default="4,8,16")
    a = ap.parse_args()
    cache = ROOT / "build" / "bench" / "readout_probes" / "-".join(Path(a.model).resolve().parts[-2:])
    ridges = [float(r) for r in a.ridges.split(",")]
    rows = []
    for i in parse_sessions(a.sessions):
        subject, row = probe(i, a.model, cache, ridges)
        rows.append(row)
        print(f"{i} {subject}: " + " | ".join(f"{n} {c:.2f}/{s:.2f}/{m:.2f}" for n, (c, s, m) in row.items()), flush=True)
    print(f"\nmodel {a.model}; {len(rows)} sessions; cm, calibration dots / head still / head moved (pooled)")
    for name in rows[0]:
        c, s, m = np.nanmean(np.array([r[name] for r in rows]), axis=0)
        print(f"{name:24s} {c:5.2f} / {s:5.2f} / {m:5.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
