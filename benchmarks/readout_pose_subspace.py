"""The embedding readout's head-movement subspace of a model, from synthetic shards.

The readout that ends personalisation (``webeyetrack/tracker/correction.py``) is fitted on frames
of one head position; its head-movement penalty needs to know in which directions moving the head
moves the embedding. This script runs the model's encoder on shards (``webeyetrack synth dataset``,
faces of the training range v000-v119, never the session faces v2xx) and measures it with
``training/blazegaze/maml.py``'s ``embedding_pose_subspace``. ``webeyetrack export`` does the same
from a training run's own stage-2 embeddings; this is for a model whose run is not on this machine.

    .venv/bin/python benchmarks/readout_pose_subspace.py --data data/synth/pose_subspace \\
        [--model models_tfjs/blazegaze] [--rank 32] [--out build/bench/pose_subspace.json]

``--out`` holds the basis and variances as the card's ``embedding_pose_subspace`` wants them, plus
the counts; ``--write-card WEIGHT`` also writes them into the model's card with that weight (mu).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
from tqdm import tqdm

ROOT = Path(__file__).resolve().parents[1]


def model_embeddings(model_dir: Path, data_dirs: list[str], batch: int = 64) -> tuple[np.ndarray, dict]:
    """(embeddings (N, D), frame columns) of every frame of the shards, through the model's encoder."""
    from webeyetrack.training.blazegaze.data import ShardDataset

    from webeyetrack.tracker.gaze_model import GazeModel

    model = GazeModel(model_dir)
    ds = ShardDataset(data_dirs)
    idx = np.arange(len(ds))
    out = None
    with tqdm(total=len(idx), desc="embeddings", unit="frame") as bar:
        for chunk in ds.iter_shard_chunks(idx, None):
            patches = ds.patches(chunk)
            for s in range(0, len(chunk), batch):
                x = np.asarray(patches[s : s + batch], np.float32) / np.float32(255.0)
                e = model._encode(x).numpy()
                if out is None:
                    out = np.zeros((len(ds), e.shape[1]), np.float32)
                out[chunk[s : s + batch]] = e
                bar.update(len(e))
    return out, ds.frames


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data", nargs="+", required=True, help="shard directories (webeyetrack synth dataset)")
    ap.add_argument("--model", default=str(ROOT / "models_tfjs" / "blazegaze"))
    ap.add_argument("--rank", type=int, default=32)
    ap.add_argument("--out", default=str(ROOT / "build" / "bench" / "pose_subspace.json"))
    ap.add_argument("--write-card", type=float, metavar="WEIGHT",
                    help="write the subspace into the model card's output_correction with this embedding_pose_weight")
    a = ap.parse_args()
    from webeyetrack.training.blazegaze.maml import embedding_pose_subspace, embedding_variance_floor

    model_dir = Path(a.model)
    emb, f = model_embeddings(model_dir, a.data)
    subj = np.asarray([str(s) for s in f["subject"]])
    res = embedding_pose_subspace(emb, subj, np.asarray(f["pose_group"]), np.asarray(f["target_norm"]), a.rank)
    groups = np.asarray(f["pose_group"])
    by_subject = {s: (np.flatnonzero(subj == s), groups[subj == s]) for s in np.unique(subj)}
    within = embedding_variance_floor(emb, by_subject, 4, 1.0)["median_pose_group_variance"]
    summary = {"frames": int(len(emb)), "subjects": res["subjects"], "pose_groups": res["pose_groups"], "rank": len(res["variances"]),
               "variance_share": res["variance_share"], "total_variance": res["total_variance"],
               "mean_variance_per_dim": res["total_variance"] / emb.shape[1],
               "median_within_group_variance_per_dim": within,
               "top_variances": [float(v) for v in res["variances"][:8]]}
    print(json.dumps(summary, indent=1))
    sub = {"basis": [[round(float(x), 7) for x in row] for row in res["basis"]],
           "variances": [float(f"{v:.6g}") for v in res["variances"]]}
    out = Path(a.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"model": str(model_dir), "data": a.data, **summary, "subspace": sub}))
    print(f"wrote {out}")
    if a.write_card is not None:
        card_path = model_dir / "model_card.json"
        card = json.loads(card_path.read_text())
        oc = card["adaptation"]["output_correction"]
        oc["embedding_pose_weight"] = a.write_card
        oc["embedding_pose_subspace"] = sub
        oc["embedding_pose_subspace_source"] = {
            "what": "training/blazegaze/maml.py embedding_pose_subspace: top principal directions of the per-pose-cluster "
                    "embedding offsets (each subject's gaze regressed out), rank x D orthonormal rows and their variances",
            "command": "benchmarks/readout_pose_subspace.py --data " + " ".join(a.data) + f" --rank {a.rank} --write-card {a.write_card}",
            **{k: summary[k] for k in ("frames", "subjects", "pose_groups", "variance_share")},
        }
        card_path.write_text(json.dumps(card, indent=2) + "\n")
        print(f"wrote the subspace into {card_path} (embedding_pose_weight {a.write_card})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
