"""The head's mean response on faces it was not trained on, and its inverse as the card's
``output_correction.response_map`` (see ``webeyetrack/tracker/correction.py``, "Response map").

A regressor trained on a bounded spread of targets answers, on average, short of the targets
where the training targets thin out (the model screen's edges; low on a tall monitor). The map
is measured, not fitted to a benchmark: the unadapted model (k = 0, the card's own head, no
correction) answers every frame of renders of unseen subjects; each subject's constant offset is
removed (personalisation takes it); per axis the targets are binned and each bin gives a knot
(mean target, mean answer); knots are made increasing by isotonic regression of the answers
(``scipy.optimize.isotonic_regression``) and bins with too few frames are dropped.

    webeyetrack response-map --model models_tfjs/blazegaze [--frames 6000] [--first-variation 120]
        [--subjects 40] [--identities astronaut,grace_hopper] [--seed 778]
        [--data build/bench/response_map/renders] [--out build/bench/response_map] [--write-card]

renders ``--frames`` frames (the synthetic dataset writer, 5 frames per still head pose, laptops and
monitors as in training) of ``--subjects`` subjects from variation ``--first-variation`` on (120..:
variations no training set of ours renders; the session benchmarks use 1xx above 140 and 2xx),
reuses them when ``--data`` already holds them, runs the unadapted model on every frame, prints the
knots and writes ``OUT/response_map.json`` and ``OUT/response_map.png``; ``--write-card`` puts the
map into the model card's ``adaptation.output_correction.response_map`` (where it came from in
``response_map_source``). For a model trained without an identity, pass only the identities it was
trained on (the map must not see the held-out faces either).
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

#: Bin edges of the targets per axis (model-screen normalised); the end bins are wider because
#: training targets are sparse there.
EDGES = (-0.5, -0.35, -0.25, -0.15, -0.05, 0.05, 0.15, 0.25, 0.35, 0.5)
#: A bin needs at least this many frames to give a knot.
MIN_FRAMES = 30
#: What the card's output_correction.method says about the map.
RESPONSE_METHOD = ("; first, every answer p goes through response_map, per axis piecewise linear from its pred "
                   "knots to its target knots (slope 1 beyond the end knots), and all of the above acts on the mapped "
                   "answers")


def model_answers(model_dir: str | Path, shard_paths, batch: int = 64) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(answers (N, 2), targets (N, 2), subjects (N,)) of the unadapted model on dataset shards."""
    from webeyetrack.tracker.gaze_model import GazeModel

    gm = GazeModel(model_dir)
    P, T, S = [], [], []
    for f in shard_paths:
        z = np.load(f)
        n = len(z["patch"])
        for a in range(0, n, batch):
            b = min(n, a + batch)
            x = z["patch"][a:b].astype(np.float32) / np.float32(255.0)
            e = gm.encoder(x, training=False).numpy()
            pose = np.stack([gm.head_input(z["head_R"][i], z["face_origin_cm"][i], z["eye_features"][i]) for i in range(a, b)])
            P.append(gm.head([e, pose.astype(np.float32)], training=False).numpy())
        T.append(z["target_norm"])
        S.append(z["subject"])
    return np.concatenate(P).astype(np.float64), np.concatenate(T).astype(np.float64), np.concatenate(S)


def response_knots(pred, target, subjects, edges=EDGES, min_frames: int = MIN_FRAMES) -> dict:
    """Knots of the mean response per axis: ``{"x": {"pred": [...], "target": [...], "frames": [...]}, "y": ...}``
    (``pred`` increasing; ``webeyetrack.tracker.correction.ResponseMap.from_dict`` reads it)."""
    from scipy.optimize import isotonic_regression

    pred, target, subjects = np.asarray(pred, float), np.asarray(target, float), np.asarray(subjects)
    if pred.shape != target.shape or pred.ndim != 2 or pred.shape[1] != 2 or len(subjects) != len(pred):
        raise ValueError("response_knots: need (N, 2) answers and targets and N subjects")
    out = {}
    for a, ax in enumerate("xy"):
        p = pred[:, a].copy()
        t = target[:, a]
        for s in np.unique(subjects):
            m = subjects == s
            p[m] -= (p[m] - t[m]).mean()
        tk, pk, nk = [], [], []
        for lo, hi in zip(edges[:-1], edges[1:], strict=True):
            m = (t >= lo) & (t < hi)
            if m.sum() >= min_frames:
                tk.append(float(t[m].mean()))
                pk.append(float(p[m].mean()))
                nk.append(int(m.sum()))
        if len(tk) < 2:
            raise ValueError(f"response_knots: fewer than 2 bins with >= {min_frames} frames on axis {ax}")
        iso = isotonic_regression(np.array(pk), weights=np.array(nk, float)).x
        # strictly increasing (ties from pooling are nudged apart by 1e-4 of the model screen)
        iso = iso + 1e-4 * np.arange(len(iso))
        out[ax] = {"pred": [round(float(v), 5) for v in iso], "target": [round(v, 5) for v in tk], "frames": nk}
    return out


def write_into_card(oc: dict, knots: dict, source: dict) -> None:
    """Put ``knots`` (``response_knots``) into a card's ``output_correction`` ``oc`` as
    ``response_map``, with ``response_map_source`` and the map's step in ``method``."""
    oc["response_map"] = {ax: {"pred": knots[ax]["pred"], "target": knots[ax]["target"]} for ax in "xy"}
    oc["response_map_source"] = source
    if RESPONSE_METHOD not in oc.get("method", ""):
        oc["method"] = oc.get("method", "") + RESPONSE_METHOD


def plot_response(pred, target, knots: dict, path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(10, 4.5))
    for a, name in enumerate("xy"):
        ax[a].scatter(target[:, a], pred[:, a], s=2, alpha=0.15, color="0.5", label="frames (raw answer)")
        k = knots[name]
        ax[a].plot(k["target"], k["pred"], "o-", color="C0", label="mean response (offset per subject removed)")
        ax[a].plot([-0.5, 0.5], [-0.5, 0.5], "k--", lw=0.7, label="identity")
        ax[a].set(xlabel=f"target {name} (model screen)", ylabel=f"answer {name}", xlim=(-0.5, 0.5), ylim=(-0.6, 0.6),
                  title=f"{name}: the map sends each answer back to its mean target")
        ax[a].legend(fontsize=7, loc="upper left")
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def add_arguments(p) -> None:
    """The options of ``webeyetrack response-map`` (module doc)."""
    p.add_argument("--model", default="models_tfjs/blazegaze", help="exported model directory (model_card.json)")
    p.add_argument("--frames", type=int, default=6000, help="frames to render (5 per still head pose)")
    p.add_argument("--subjects", type=int, default=40)
    p.add_argument("--first-variation", type=int, default=120, help="first variation index of the subjects")
    p.add_argument("--identities", default="astronaut,grace_hopper", help="identities the subjects cycle through")
    p.add_argument("--seed", type=int, default=778)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--data", type=Path, default=Path("build/bench/response_map/renders"),
                   help="the renders (made there when it holds no manifest.json)")
    p.add_argument("--out", type=Path, default=Path("build/bench/response_map"))
    p.add_argument("--write-card", action="store_true", help="write the map into the model card")


def run(a) -> int:
    """``webeyetrack response-map`` (module doc)."""
    from webeyetrack.training.synth.dataset import write_dataset

    if not (Path(a.model) / "model_card.json").is_file():
        raise FileNotFoundError(f"{a.model}: no model_card.json (an exported BlazeGaze model directory)")
    t0 = time.time()
    idents = tuple(a.identities.split(","))
    manifest_path = a.data / "manifest.json"
    if not manifest_path.is_file():
        write_dataset(a.data, a.frames, seed=a.seed, workers=a.workers, n_subjects=a.subjects, poses_per_group=5,
                      identities=idents, first_variation=a.first_variation)
    manifest = json.loads(manifest_path.read_text())
    P, T, S = model_answers(a.model, [a.data / s["file"] for s in manifest["shards"]])
    knots = response_knots(P, T, S)
    a.out.mkdir(parents=True, exist_ok=True)
    src = {"renders": str(a.data), "frames": len(P), "subjects": manifest["subjects"][:3] + ["..."] + manifest["subjects"][-1:],
           "first_variation": a.first_variation, "identities": list(idents), "seed": a.seed,
           "command": "webeyetrack response-map " + " ".join(f"--{k} {v}" for k, v in (
               ("model", a.model), ("frames", a.frames), ("subjects", a.subjects), ("first-variation", a.first_variation),
               ("identities", a.identities), ("seed", a.seed)))}
    (a.out / "response_map.json").write_text(json.dumps({"knots": knots, "source": src}, indent=2))
    plot_response(P, T, knots, a.out / "response_map.png",
                  f"{Path(a.model).name}: unadapted answers on {len(P)} frames of {len(set(S))} unseen subjects")
    for ax in "xy":
        k = knots[ax]
        print(f"{ax}: " + "  ".join(f"{t:+.3f} -> {p:+.3f} ({n})" for t, p, n in zip(k["target"], k["pred"], k["frames"], strict=True)))
    if a.write_card:
        card_path = Path(a.model) / "model_card.json"
        card = json.loads(card_path.read_text())
        oc = card.setdefault("adaptation", {}).get("output_correction")
        if oc is None:
            raise ValueError(f"{card_path}: no adaptation.output_correction to add the response map to")
        write_into_card(oc, knots, src)
        card_path.write_text(json.dumps(card, indent=2) + "\n")
        print(f"wrote the response map into {card_path}")
    print(f"{time.time() - t0:.0f} s")
    return 0


