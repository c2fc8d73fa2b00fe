"""Held-out evaluation: PoG error (cm and degrees) after k calibration samples, BlazeGaze vs baselines.

For every held-out subject and repeat, nine calibration frames are picked as a 9-dot calibration
would give them: in ``pose_group`` mode all from ONE head-pose cluster (a still head), the frame
nearest each point of a 3x3 grid (+-0.35 normalised) in the order centre, four corners, four edge
midpoints, so that k = 1, 3, 5, 9 use the first k. The query frames are the subject's other
pose clusters (the head has moved since calibration); in ``random`` mode calibration frames come from
all poses and the query is the rest. Every method sees exactly the same calibration and query frames:

* ``blazegaze``: meta-learned head adapted with the model card's SGD steps (k = 0: no adaptation);
* ``blazegaze_corrected``: the same, then the output correction of the config's ridges
  (``maml.correction_*``, what the card ships; webeyetrack/tracker/correction.py) fitted on the k
  calibration frames, with the embedding readout and its variance floor when the config has one
  and the response map (measured on the validation subjects, as export does) when
  ``maml.correction_response_map`` is set (one frame per dot here, where the tracker has 10-20);
  equal to ``blazegaze`` when the config has no correction;
* ``blazegaze_stage1_head``: the same adaptation from the stage-1 head (shows what MAML adds);
* ``webgazer``: :class:`~.baselines.WebGazerRidge` (k = 0: screen centre);
* ``geometry_ridge``: :class:`~.baselines.GeometryRidge` (k = 0: population fit on training subjects).
* ``oracle_offset``: NOT a method but a ceiling: the meta-learned head with each query set's own
  mean error subtracted (the same for every k). The gap between ``blazegaze`` at k = 0 and this
  is all that a per-person constant correction could ever gain on these subjects.

``error_components`` splits the uncalibrated (k = 0) error of the meta-learned head into what a
calibration could and could not remove: RMS of each subject's mean error (a per-person constant,
what personalisation targets), of each head-pose cluster's mean error beyond that (tied to one
head position, so a still-head calibration cannot transfer it), and of what is left per frame
(averages out only over many samples). The three squares sum to the total's square.

Errors: cm = ||(pred - true) * screen size||, the screen size (cm) fitted per subject from
``target_cm`` and ``target_norm``; degrees = atan(error_cm / true_eye_to_target_cm).
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
from tqdm import tqdm

from webeyetrack.tracker.correction import PoseSubspace, ResponseMap, fit_output_correction

from .baselines import GeometryRidge, WebGazerRidge, webgazer_features
from .config import Config
from .data import screen_size_cm, subject_identity
from .maml import (
    HeadMAML,
    compute_embeddings,
    load_stage2,
    run_embedding_floor,
    run_embedding_pose_subspace,
    run_response_map,
)
from .stage1 import Prepared, load_stage1

GRID_ORDER = [(0, 0), (-1, -1), (1, 1), (1, -1), (-1, 1), (0, -1), (0, 1), (-1, 0), (1, 0)]
GRID_STEP = 0.35
METHODS = ["blazegaze", "blazegaze_corrected", "blazegaze_stage1_head", "webgazer", "geometry_ridge", "oracle_offset"]


def pick_calibration(
    ids: np.ndarray, groups: np.ndarray, targets: np.ndarray, n: int, mode: str, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """(calibration ids ordered as a 9-dot sequence, query ids) for one subject.

    ``ids`` are the subject's frame indices, ``groups`` their pose groups, ``targets`` the
    normalised targets of ALL frames (indexed by ``ids``)."""
    if mode == "pose_group":
        uniq, counts = np.unique(groups, return_counts=True)
        ok = uniq[counts >= n]
        if len(ok) == 0:
            raise ValueError(f"no pose group with {n} frames")
        g = rng.choice(ok)
        pool = ids[groups == g]
        query = ids[groups != g]
    else:
        pool = ids
        query = None
    chosen: list[int] = []
    pool_t = targets[pool]
    for gx, gy in GRID_ORDER[:n]:
        d = np.linalg.norm(pool_t - np.array([gx, gy]) * GRID_STEP, axis=1)
        d[np.isin(pool, chosen)] = np.inf
        chosen.append(int(pool[int(np.argmin(d))]))
    cal = np.array(chosen)
    if query is None or len(query) == 0:
        query = np.setdiff1d(ids, cal)
    return cal, query


def error_components(residual: np.ndarray, subject: np.ndarray, group: np.ndarray) -> dict[str, float]:
    """RMS (same unit as ``residual``, shape (N, 2)) of the nested parts of an error: per subject
    mean, per (subject, group) mean minus its subject mean, per-frame rest. Each subject and each
    group counts by its frames, so ``total**2 == subject**2 + pose_group**2 + frame**2``."""
    r = np.asarray(residual, dtype=np.float64)
    subj = np.asarray(subject).astype(str)
    key = np.char.add(np.char.add(subj, "\x00"), np.asarray(group).astype(str))
    by_subject = np.zeros_like(r)
    by_group = np.zeros_like(r)
    for s in np.unique(subj):
        by_subject[subj == s] = r[subj == s].mean(axis=0)
    for k in np.unique(key):
        by_group[key == k] = r[key == k].mean(axis=0)

    def rms(x):
        return float(np.sqrt(np.mean(np.sum(x**2, axis=1)))) if len(x) else 0.0

    return {"total": rms(r), "subject": rms(by_subject), "pose_group": rms(by_group - by_subject),
            "frame": rms(r - by_group), "frames": int(len(r))}


def run_eval(cfg: Config) -> dict:
    """Evaluate the trained run in ``cfg.out_dir``; writes ``OUT/eval/*`` and returns the results."""
    prep = Prepared(cfg)
    models = load_stage1(cfg)
    maml = HeadMAML(models, cfg)
    stage1_head = maml.get()
    s2 = load_stage2(cfg, models)
    meta_head = maml.get()
    lr, steps = float(s2["chosen"]["inner_lr"]), int(s2["chosen"]["inner_steps"])
    emb_path = cfg.out_path / "stage2" / "embeddings.npy"
    emb = np.load(emb_path) if emb_path.exists() else None
    eval_split = cfg.eval.split if prep.split[cfg.eval.split] else "val"
    if emb is None or len(emb) != len(prep.ds) or not np.abs(emb[prep.idx[eval_split]]).sum(axis=1).all():
        emb = compute_embeddings(models, prep, indices=prep.idx[eval_split])
    feats = np.concatenate([emb, prep.pose], axis=1).astype(np.float32)
    f = prep.ds.frames
    geo = np.concatenate([f["eye_features"], prep.pose], axis=1).astype(np.float64)
    target = prep.target
    e = cfg.eval
    pop = GeometryRidge.population(geo[prep.idx["train"]], target[prep.idx["train"]], e.geometry_lambda)
    subjects = prep.split[e.split] or prep.split["val"]
    if not subjects:
        raise ValueError(f"no subjects in split {e.split!r}")
    n_cal = max(e.ks)
    # WebGazer features of every evaluated frame, one pass over the shards (patches are big)
    eval_ids = prep.idx[e.split if prep.split[e.split] else "val"]
    wf: dict[int, np.ndarray] = {}
    for chunk in prep.ds.iter_shard_chunks(eval_ids, None):
        for i, v in zip(chunk, webgazer_features(prep.ds.patches(chunk)), strict=True):
            wf[int(i)] = v
    per: dict[str, dict[str, dict[int, list]]] = {}
    ridges = cfg.maml.correction_ridges()
    readout = ()
    if ridges is not None and cfg.maml.correction_embedding_ridge is not None:
        readout = (cfg.maml.correction_embedding_ridge, run_embedding_floor(cfg, prep)["floor"])
        if cfg.maml.correction_embedding_pose_weight is not None:
            sub = run_embedding_pose_subspace(cfg, prep)
            readout += (PoseSubspace(tuple(np.asarray(sub["basis"]).reshape(-1).tolist()), tuple(sub["variances"].tolist())),
                        cfg.maml.correction_embedding_pose_weight)
    rmap = None  # the response map, measured on the validation subjects as export does
    if ridges is not None and cfg.maml.correction_response_map:
        rmap = ResponseMap.from_dict(run_response_map(cfg, models, prep)["knots"])
    d_emb = emb.shape[1]
    comp_res, comp_subj, comp_group = [], [], []
    rng = np.random.default_rng(cfg.seed + 99)
    for s in tqdm(subjects, desc="eval subjects", unit="subject"):
        ids = prep.idx[e.split if prep.split[e.split] else "val"]
        ids = ids[f["subject"][ids] == s]
        if e.max_frames_per_subject and len(ids) > e.max_frames_per_subject:
            ids = np.sort(rng.choice(ids, e.max_frames_per_subject, replace=False))
        if len(ids) <= n_cal:
            continue
        sub_frames = prep.ds.frames
        size = screen_size_cm(type(sub_frames)(sub_frames.shard_file[ids], sub_frames.shard_row[ids],
                                               {k: v[ids] for k, v in sub_frames.arrays.items()}))
        rec = per.setdefault(s, {m: {k: [] for k in e.ks} for m in METHODS})
        comp_res.append((maml.predict(meta_head, feats[ids]) - target[ids]) * size)
        comp_subj.append(np.full(len(ids), s))
        comp_group.append(f["pose_group"][ids])
        for _ in range(e.repeats):
            try:
                cal, qry = pick_calibration(ids, f["pose_group"][ids], target, n_cal, e.calibration_mode, rng)
            except ValueError:
                cal, qry = pick_calibration(ids, f["pose_group"][ids], target, n_cal, "random", rng)
            wq = np.stack([wf[int(i)] for i in qry])
            p0 = maml.predict(meta_head, feats[qry])
            oracle = p0 + (target[qry] - p0).mean(axis=0)
            for k in e.ks:
                c = cal[:k]
                w_k = maml.adapt_weights(feats[c], target[c], lr, steps, meta_head)
                p_k = maml.predict(w_k, feats[qry])
                corrected = p_k
                if k and ridges is not None:
                    if readout:
                        corrected = fit_output_correction(
                            maml.predict(w_k, feats[c]), target[c], *ridges, readout[0], feats[c][:, :d_emb],
                            *readout[1:], response_map=rmap).apply(p_k, feats[qry][:, :d_emb])
                    else:
                        corrected = fit_output_correction(maml.predict(w_k, feats[c]), target[c], *ridges,
                                                          response_map=rmap).apply(p_k)
                preds = {
                    "blazegaze": p_k,
                    "blazegaze_corrected": corrected,
                    "blazegaze_stage1_head": maml.predict(
                        maml.adapt_weights(feats[c], target[c], lr, steps, stage1_head), feats[qry]),
                    "webgazer": WebGazerRidge(e.webgazer_lambda).fit(
                        np.stack([wf[int(i)] for i in c]) if k else np.zeros((0, wq.shape[1])), target[c]).predict(wq),
                    "geometry_ridge": (pop if k == 0 else GeometryRidge(e.geometry_lambda, pop.mean, pop.std).fit(
                        geo[c], target[c])).predict(geo[qry]),
                    "oracle_offset": oracle,
                }
                for m, p in preds.items():
                    err_cm = np.linalg.norm((p - target[qry]) * size, axis=1)
                    err_deg = np.degrees(np.arctan2(err_cm, f["true_eye_to_target_cm"][qry]))
                    rec[m][k].append((float(err_cm.mean()), float(err_deg.mean())))
    maml.set(meta_head)
    if not per:
        raise ValueError("no evaluable subject (each needs more frames than the largest k)")
    results = {"methods": METHODS, "ks": list(e.ks), "subjects": sorted(per), "per_subject": {}, "mean": {},
               "protocol": {"calibration_mode": e.calibration_mode, "repeats": e.repeats, "split": e.split,
                            "adaptation": {"inner_lr": lr, "inner_steps": steps},
                            "subject_split": describe_split(prep.split, cfg)},
               "error_components": error_components(np.concatenate(comp_res), np.concatenate(comp_subj),
                                                    np.concatenate(comp_group))}
    for m in METHODS:
        results["mean"][m] = {}
        for k in e.ks:
            cm = np.array([np.mean([x[0] for x in per[s][m][k]]) for s in per])
            deg = np.array([np.mean([x[1] for x in per[s][m][k]]) for s in per])
            results["mean"][m][str(k)] = {"cm": float(cm.mean()), "cm_std": float(cm.std()),
                                          "deg": float(deg.mean()), "deg_std": float(deg.std())}
            for s, c_, d_ in zip(per, cm, deg, strict=True):
                results["per_subject"].setdefault(s, {}).setdefault(m, {})[str(k)] = {"cm": float(c_), "deg": float(d_)}
    write_reports(results, eval_dir(cfg))
    return results


def describe_split(split: dict[str, list[str]], cfg: Config) -> dict:
    """How the run's subjects were split, and which source identities each part is made from:
    ``kind`` is ``"identity"`` (``data.holdout_identities``) or ``"subject"``; with ``"subject"``
    the test identities usually also train (variations of the same photos)."""
    ids = {name: sorted({subject_identity(s, cfg.data.identity_pattern) for s in subs}) for name, subs in split.items()}
    return {"kind": "identity" if cfg.data.holdout_identities else "subject",
            "holdout_identities": list(cfg.data.holdout_identities),
            "identities": ids,
            "test_identities_seen_in_training": sorted(set(ids.get("test", [])) & set(ids.get("train", []))),
            "subjects": {name: len(subs) for name, subs in split.items()}}


#: Methods shown side by side by :func:`compare_splits`.
COMPARE_METHODS = ("blazegaze", "blazegaze_corrected", "webgazer", "geometry_ridge")


def compare_splits(runs: dict[str, dict], methods: tuple[str, ...] = COMPARE_METHODS) -> str:
    """One markdown table of several evaluations (``name -> results.json`` contents), e.g. today's
    person-independent split beside the two identity-held-out directions: mean error over test
    subjects, cm (deg), for every k the runs share."""
    if not runs:
        raise ValueError("compare_splits: no runs")
    ks = [k for k in next(iter(runs.values()))["ks"] if all(k in r["ks"] for r in runs.values())]
    lines = ["| split | test identities (seen in training) | subjects | method | "
             + " | ".join(f"k={k} cm (deg)" for k in ks) + " |",
             "|" + "---|" * (len(ks) + 4)]
    for name, r in runs.items():
        sp = r.get("protocol", {}).get("subject_split", {})
        test_ids = ", ".join(sp.get("identities", {}).get("test", [])) or "?"
        seen = ", ".join(sp.get("test_identities_seen_in_training", [])) or "none"
        for m in methods:
            if m not in r["mean"]:
                continue
            cells = [f"{r['mean'][m][str(k)]['cm']:.2f} ({r['mean'][m][str(k)]['deg']:.2f})" for k in ks]
            lines.append(f"| {name} | {test_ids} ({seen}) | {len(r['subjects'])} | {m} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def eval_dir(cfg: Config, mode: str | None = None) -> Path:
    """``OUT/eval`` for the deployment protocol (pose_group), ``OUT/eval-random`` for the paper's."""
    mode = mode or cfg.eval.calibration_mode
    return cfg.out_path / ("eval" if mode == "pose_group" else f"eval-{mode}")


def format_table(results: dict) -> str:
    ks = results["ks"]
    head = "| method | " + " | ".join(f"k={k} cm (deg)" for k in ks) + " |"
    lines = [head, "|" + "---|" * (len(ks) + 1)]
    for m in results["methods"]:
        cells = [f"{results['mean'][m][str(k)]['cm']:.2f} ({results['mean'][m][str(k)]['deg']:.2f})" for k in ks]
        lines.append(f"| {m} | " + " | ".join(cells) + " |")
    c = results.get("error_components")
    if c:
        lines += ["", f"Uncalibrated error of the meta-learned head, RMS over {c['frames']} frames: "
                  f"{c['total']:.2f} cm = per subject {c['subject']:.2f} (+) per head-pose cluster "
                  f"{c['pose_group']:.2f} (+) per frame {c['frame']:.2f} (in quadrature)."]
    return "\n".join(lines)


def write_reports(results: dict, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(json.dumps(results, indent=2))
    table = format_table(results)
    (out / "table.md").write_text(table + "\n")
    with open(out / "per_subject.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["subject", "method", "k", "error_cm", "error_deg"])
        for s, by_m in results["per_subject"].items():
            for m, by_k in by_m.items():
                for k, v in by_k.items():
                    w.writerow([s, m, k, f"{v['cm']:.4f}", f"{v['deg']:.4f}"])
    ks = results["ks"]
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for ax, unit in zip(axes, ("cm", "deg"), strict=True):
        for m in results["methods"]:
            mu = np.array([results["mean"][m][str(k)][unit] for k in ks])
            sd = np.array([results["mean"][m][str(k)][f"{unit}_std"] for k in ks])
            ax.errorbar(ks, mu, yerr=sd, marker="o", capsize=3, label=m)
        ax.set_xlabel("calibration samples k")
        ax.set_ylabel(f"PoG error ({'cm' if unit == 'cm' else 'degrees'})")
        ax.set_xticks(ks)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    p = results["protocol"]
    fig.suptitle(f"Held-out subjects ({len(results['subjects'])}, split {p['split']}), calibration "
                 f"{p['calibration_mode']}; mean ± std over subjects")
    fig.tight_layout()
    fig.savefig(out / "errors_vs_k.png", dpi=110)
    plt.close(fig)
