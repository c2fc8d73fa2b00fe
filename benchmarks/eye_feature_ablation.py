"""Ablation: does the gaze head gain from landmark eye features on top of the embedding + head pose?

The issue lets BlazeGaze take inputs the paper does not have (iris offsets in the eye frame, lid
aperture: ``webeyetrack.geometry.frame.EYE_FEATURE_NAMES``) if an ablation shows they help. A full
ablation retrains stage 1 per arm (hours on a CPU); this one freezes a trained run's encoder and
trains fresh gaze heads (the shipped 16-16-2 MLP) on its cached embeddings, each arm over several
seeds, so the difference between arms can be read against the seed-to-seed spread:

* ``embedding + pose``            : the shipped inputs
* ``embedding + pose + eye``      : plus the six landmark eye features
* ``pose + eye`` (MLP 64-64)      : no image at all (what landmarks alone give)

Errors are the mean point-of-gaze error in cm on the run's validation and test subjects (no
calibration), on the run's label screen. Heads train on the stage-2 subset of training frames
(whole pose groups, as ``OUT/stage2/embeddings.npy`` holds them).

    .venv/bin/python benchmarks/eye_feature_ablation.py --config training/configs/synth_cpu.yaml
        [--seeds 3] [--epochs 40] [--out docs/training/eye_feature_ablation.json]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
from tqdm import tqdm


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--config", required=True, help="the trained run's YAML config")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--epochs", type=int, default=40)
    ap.add_argument("--out", help="write the results as JSON here")
    a = ap.parse_args()

    from webeyetrack.training.blazegaze import keras_modules
    from webeyetrack.training.blazegaze.cli import _config
    from webeyetrack.training.blazegaze.data import screen_size_cm
    from webeyetrack.training.blazegaze.maml import compute_embeddings, stage2_train_indices
    from webeyetrack.training.blazegaze.stage1 import Prepared, load_stage1

    cfg = _config(a)
    prep = Prepared(cfg)
    f = prep.ds.frames
    train = stage2_train_indices(prep, cfg.maml.max_train_groups_per_subject, cfg.seed + 5)
    used = np.concatenate([train, prep.idx["val"], prep.idx["test"]])
    path = cfg.out_path / "stage2" / "embeddings.npy"
    emb = np.load(path) if path.exists() else None
    if emb is None or len(emb) != len(prep.ds) or not np.abs(emb[used]).sum(axis=1).all():
        emb = compute_embeddings(load_stage1(cfg), prep, indices=used)
    eye = f["eye_features"].astype(np.float32)
    if eye.shape[1] == 0:
        print("these shards carry no eye features", file=sys.stderr)
        return 2
    size = screen_size_cm(f).astype(np.float64)  # the label screen (all frames share it)
    arms = {
        "embedding + pose": (np.concatenate([emb, prep.pose], 1), tuple(cfg.model.head_units)),
        "embedding + pose + eye": (np.concatenate([emb, prep.pose, eye], 1), tuple(cfg.model.head_units)),
        "pose + eye (MLP 64-64)": (np.concatenate([prep.pose, eye], 1), (64, 64)),
    }
    _, keras = keras_modules()
    results: dict[str, dict[str, list[float]]] = {}
    with tqdm(total=len(arms) * a.seeds, desc="ablation heads", unit="head") as bar:
        for name, (X, hidden) in arms.items():
            mu, sd = X[train].mean(0), X[train].std(0) + 1e-6
            Z = ((X - mu) / sd).astype(np.float32)
            for seed in range(a.seeds):
                keras.utils.set_random_seed(seed)
                inp = keras.Input((X.shape[1],))
                h = inp
                for u in hidden:
                    h = keras.layers.Dense(u, activation="relu")(h)
                m = keras.Model(inp, keras.layers.Dense(2)(h))
                m.compile(keras.optimizers.Adam(1e-3), "mse")
                m.fit(Z[train], prep.target[train], batch_size=64, epochs=a.epochs, verbose=0,
                      sample_weight=prep.weight[train])
                for split in ("val", "test"):
                    ids = prep.idx[split]
                    err = np.linalg.norm((m.predict(Z[ids], verbose=0) - prep.target[ids]) * size, axis=1)
                    results.setdefault(name, {}).setdefault(split, []).append(float(err.mean()))
                bar.update(1)
    print(f"\nheads on the frozen encoder of {cfg.out_path} ({len(train)} training frames, {a.seeds} seeds, "
          f"{a.epochs} epochs); uncalibrated PoG error, cm, mean +- sd over seeds")
    print(f"{'inputs':26s} {'val':>14s} {'test':>14s}")
    for name, r in results.items():
        print(f"{name:26s} " + " ".join(f"{np.mean(r[s]):8.2f} +-{np.std(r[s]):4.2f}" for s in ("val", "test")))
    if a.out:
        Path(a.out).parent.mkdir(parents=True, exist_ok=True)
        Path(a.out).write_text(json.dumps({"run": str(cfg.out_path), "train_frames": int(len(train)),
                                           "seeds": a.seeds, "epochs": a.epochs, "label_screen_cm": list(map(float, size)),
                                           "error_cm": results}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
