"""Head-pose and distance accuracy on renders with a known pose (issues #2, #13): the shipped
estimator, a naive solvePnP baseline and the selectable "perspective" estimator, side by side.

    .venv/bin/python benchmarks/headpose_accuracy.py [--n 300] [--seed 0] [--subjects 20] [--out docs/headpose]

Renders faces with the synthetic engine (webeyetrack.training.synth.sweep) of BOTH source photos
(subjects alternate astronaut / grace_hopper, ``--subjects`` identity x variation combinations:
face shape, iris size 1.12-1.28 cm, skin, glasses, ...) over yaw +-25 deg, pitch +-15 deg,
distance 45-75 cm at the true focal length, runs MediaPipe once per render and gives the same
landmarks to every estimator:

* ``paper``: ``reconstruct_face(method="paper")`` on the frame alone (the shipped default);
* ``paper, tracked``: ``FrameGeometry`` (method "paper") fed that subject's frames in order, so the
  person's face scale is the running median of the frames so far (what the tracker outputs);
* ``naive PnP``: ``cv2.solvePnP`` (iterative) of MediaPipe's canonical face (468 vertices, cm) on
  the 468 landmarks, and the face origin put on its ray at the per-frame iris depth
  ``f * 1.2 cm / iris_px`` (iris_px = mean of both ring diameters, MediaPipe's own convention);
* ``perspective`` and ``perspective, tracked``: the same two with ``method="perspective"``;
* ``oracle shape (468)`` and ``oracle shape (33, MediaPipe weights)``: an upper bound for any
  per-person face shape, not an estimator: the subject's TRUE head-frame mesh (the renderer's)
  fitted to MediaPipe's landmarks by the same perspective refinement, from the "perspective"
  pose, with the "perspective" face origin (rotation only differs).

Per estimator: rotation error (angle of R_est R_true^T) median / p90, face-origin depth error
|z_est - z_true| / z_true median / p90 and its signed median (bias; + = too far), the error of the
distance camera -> face origin (what ``faceDistanceCm`` reports) and the share of frames with the
distance within 5 %; the same per source identity. Also MediaPipe's iris ring against the rendered
iris: its horizontal (469-471, 474-476) and vertical (470-472, 475-477) diameters over the true
diameter ``f * iris_cm / z`` (the question which diameter to trust). Prints markdown tables, writes
``OUT/headpose_accuracy.json`` and ``OUT/headpose_accuracy.png``. The machine's load average is
recorded at the start and at the end.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import cv2
import numpy as np
from tqdm import tqdm

from webeyetrack import constants
from webeyetrack.geometry import landmark_ids as ids
from webeyetrack.geometry.camera import Intrinsics
from webeyetrack.geometry.face_model import FaceModel
from webeyetrack.geometry.frame import FrameGeometry
from webeyetrack.geometry.head_pose import MeasurementError, iris_diameter, reconstruct_face, refine_rotation
from webeyetrack.landmarks import FaceLandmarker

ESTIMATORS = ("paper", "paper, tracked", "naive PnP", "perspective", "perspective, tracked",
              "oracle shape (468)", "oracle shape (33, MediaPipe weights)")
_CORNERS = [ids.RIGHT_EYE_OUTER, ids.RIGHT_EYE_INNER, ids.LEFT_EYE_INNER, ids.LEFT_EYE_OUTER]


def rotation_error_deg(A: np.ndarray, B: np.ndarray) -> float:
    c = (np.trace(A @ B.T) - 1.0) / 2.0
    return float(np.degrees(np.arccos(np.clip(c, -1.0, 1.0))))


def naive_pnp(lm: np.ndarray, intr: Intrinsics, fm: FaceModel) -> tuple[np.ndarray, np.ndarray]:
    """(R, face origin cm): solvePnP of the canonical face, origin at the per-frame iris depth."""
    K = np.array([[intr.fx, 0.0, intr.cx], [0.0, intr.fy, intr.cy], [0.0, 0.0, 1.0]])
    ok, rvec, tvec = cv2.solvePnP(fm.vertices.astype(np.float64), lm[:468, :2].astype(np.float64), K, None,
                                  flags=cv2.SOLVEPNP_ITERATIVE)
    if not ok:
        raise MeasurementError("solvePnP failed")
    R = cv2.Rodrigues(rvec)[0]
    origin = R @ fm.vertices[_CORNERS].mean(axis=0) + tvec.ravel()
    z_iris = intr.fx * constants.IRIS_DIAMETER_CM / iris_diameter(lm[:, :2], "paper")
    return R, origin * (z_iris / origin[2])


def summarise(rows: list[dict]) -> dict:
    rot = np.array([r["rot"] for r in rows])
    dz = np.array([r["dz"] for r in rows])
    dd = np.array([r["dd"] for r in rows])
    return {
        "frames": len(rows),
        "rotation_deg": {"median": float(np.median(rot)), "p90": float(np.percentile(rot, 90))},
        "depth_error": {"median": float(np.median(np.abs(dz))), "p90": float(np.percentile(np.abs(dz), 90)),
                        "bias": float(np.median(dz))},
        "distance_error": {"median": float(np.median(np.abs(dd))), "bias": float(np.median(dd)),
                           "within_5pct": float(np.mean(np.abs(dd) <= 0.05))},
    }


def load_average() -> list[float]:
    try:
        return [round(v, 2) for v in os.getloadavg()]
    except OSError:
        return []


def main() -> None:
    from webeyetrack.training.synth.identity import parse_subject
    from webeyetrack.training.synth.sweep import render_pose_sweep

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=300)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--focal-px", type=float, default=600.0)
    ap.add_argument("--subjects", type=int, default=20)
    ap.add_argument("--out", type=Path, default=Path("docs/headpose"))
    args = ap.parse_args()

    load_start, t0 = load_average(), time.time()
    fm = FaceModel.load()
    geos: dict[tuple[str, str], FrameGeometry] = {}
    shapes: dict[str, np.ndarray] = {}
    per: dict[str, list[dict]] = {e: [] for e in ESTIMATORS}
    ring: list[dict] = []
    missed = 0
    with FaceLandmarker(static_image_mode=True) as lmk:
        sweep = render_pose_sweep(args.n, seed=args.seed, focal_px=args.focal_px, n_subjects=args.subjects)
        for img, lab in tqdm(sweep, total=args.n, unit="render"):
            intr = Intrinsics.from_focal(lab["width"], lab["height"], lab["focal_px"])
            res = lmk.detect(img)
            if not res.face_present:
                missed += 1
                continue
            lm = res.landmarks_px
            R_true = np.array(lab["head_R"])
            o_true = np.array(lab["face_origin_cm"])
            try:
                est = {"paper": reconstruct_face(lm, intr, fm, method="paper"),
                       "perspective": reconstruct_face(lm, intr, fm, method="perspective")}
            except MeasurementError:
                missed += 1
                continue
            out = {k: (r.R, r.face_origin_cm) for k, r in est.items()}
            for method in ("paper", "perspective"):
                geo = geos.setdefault((lab["subject"], method), FrameGeometry(intr, fm, head_pose_method=method))
                rec = geo.process(lm).recon
                out[f"{method}, tracked"] = (rec.R, rec.face_origin_cm)
            out["naive PnP"] = naive_pnp(lm, intr, fm)
            true_mesh = shapes.setdefault(lab["subject"], parse_subject(lab["subject"]).vertices[:468])
            rp = est["perspective"]
            for name, sel, w in (("oracle shape (468)", np.arange(468), np.full(468, 1 / 468)),
                                 ("oracle shape (33, MediaPipe weights)", fm.procrustes_ids, fm.procrustes_weights)):
                R_o, _ = refine_rotation(intr.rays(lm[sel, :2]), true_mesh[sel], w, rp.R, rp.t_cm, iterations=40)
                out[name] = (R_o, rp.face_origin_cm)
            true_px = intr.fx * lab["iris_diameter_cm"] / o_true[2]
            ring.append({"identity": lab["identity"], **{
                name: float(np.mean([np.linalg.norm(lm[ring_ids[i], :2] - lm[ring_ids[i + 2], :2])
                                     for ring_ids in (ids.RIGHT_IRIS_RING, ids.LEFT_IRIS_RING)]) / true_px)
                for name, i in (("horizontal", 0), ("vertical", 1))}})
            for name, (R, origin) in out.items():
                per[name].append({
                    "subject": lab["subject"], "identity": lab["identity"],
                    "rot": rotation_error_deg(R, R_true),
                    "dz": float((origin[2] - o_true[2]) / o_true[2]),
                    "dd": float((np.linalg.norm(origin) - np.linalg.norm(o_true)) / np.linalg.norm(o_true)),
                })
    if not per["paper"]:
        raise SystemExit("no face measured in any render")
    identities = sorted({r["identity"] for r in per["paper"]})
    summary = {
        "command": f"benchmarks/headpose_accuracy.py --n {args.n} --seed {args.seed} --subjects {args.subjects} "
                   f"--focal-px {args.focal_px:g}",
        "renders": args.n, "measured": len(per["paper"]), "missed": missed, "focal_px": args.focal_px,
        "subjects": len({r["subject"] for r in per["paper"]}), "identities": identities,
        "shipped_default_method": constants.HEAD_POSE_METHOD,
        "estimators": {e: summarise(rows) for e, rows in per.items()},
        "by_identity": {e: {i: summarise([r for r in rows if r["identity"] == i]) for i in identities}
                        for e, rows in per.items()},
        "iris_ring_over_true": {i: {k: float(np.median([r[k] for r in ring if r["identity"] == i]))
                                    for k in ("horizontal", "vertical")} for i in identities},
        "load_average": {"start": load_start, "end": load_average()},
        "seconds": round(time.time() - t0, 1),
    }
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "headpose_accuracy.json").write_text(json.dumps(summary, indent=2))
    plot(per, summary, args.out / "headpose_accuracy.png")
    print(format_table(summary))


def format_table(summary: dict) -> str:
    head = ("| estimator | rotation median / p90 (deg) | depth error median / p90 | depth bias | "
            "distance error median | distance within 5 % |")
    lines = [f"{summary['measured']} of {summary['renders']} renders measured, {summary['subjects']} subjects of "
             f"{', '.join(summary['identities'])}; load average {summary['load_average']['start']} -> "
             f"{summary['load_average']['end']}", "", head, "|---|---|---|---|---|---|"]
    for e, s in summary["estimators"].items():
        r, d, q = s["rotation_deg"], s["depth_error"], s["distance_error"]
        lines.append(f"| {e} | {r['median']:.2f} / {r['p90']:.2f} | {100 * d['median']:.1f} % / {100 * d['p90']:.1f} % | "
                     f"{100 * d['bias']:+.1f} % | {100 * q['median']:.1f} % | {100 * q['within_5pct']:.0f} % |")
    lines += ["", "| estimator | " + " | ".join(f"{i}: rotation median, depth median (bias)" for i in summary["identities"]) + " |",
              "|---|" + "---|" * len(summary["identities"])]
    for e, by in summary["by_identity"].items():
        cells = [f"{by[i]['rotation_deg']['median']:.2f} deg, {100 * by[i]['depth_error']['median']:.1f} % "
                 f"({100 * by[i]['depth_error']['bias']:+.1f} %)" for i in summary["identities"]]
        lines.append(f"| {e} | " + " | ".join(cells) + " |")
    lines += ["", "MediaPipe's iris ring over the rendered iris, median: " + "; ".join(
        f"{i} horizontal {v['horizontal']:.3f}, vertical {v['vertical']:.3f}" for i, v in summary["iris_ring_over_true"].items())]
    return "\n".join(lines)


def plot(per: dict[str, list[dict]], summary: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 3, figsize=(15, 4.5))
    for e, rows in per.items():
        rot = np.sort([r["rot"] for r in rows])
        ax[0].plot(rot, np.arange(1, len(rot) + 1) / len(rot), label=e)
        dz = 100 * np.array([r["dz"] for r in rows])
        ax[1].hist(dz, bins=np.linspace(-30, 30, 61), histtype="step", label=e)
    ax[0].axvline(2.0, color="k", lw=0.6, ls="--")
    ax[0].set(xlabel="rotation error (deg)", ylabel="share of frames", title="rotation error, CDF", xlim=(0, 12))
    ax[1].axvline(0, color="k", lw=0.6)
    ax[1].set(xlabel="signed depth error (%; + = too far)", ylabel="frames", title="face-origin depth error")
    names = list(per)
    ids_ = summary["identities"]
    x = np.arange(len(names))
    for j, i in enumerate(ids_):
        ax[2].bar(x + (j - 0.5) * 0.4, [100 * summary["by_identity"][e][i]["depth_error"]["median"] for e in names],
                  0.4, label=f"{i}: depth median (%)")
        ax[2].plot(x + (j - 0.5) * 0.4, [summary["by_identity"][e][i]["rotation_deg"]["median"] for e in names],
                   "k^" if j else "kv", label=f"{i}: rotation median (deg)")
    ax[2].axhline(4.0, color="k", lw=0.6, ls="--")
    ax[2].set_xticks(x, names, rotation=20, fontsize=8)
    ax[2].set(title="per source identity (aims: 2 deg, 4 %)")
    ax[0].legend(fontsize=8)
    ax[2].legend(fontsize=7)
    fig.suptitle(f"Head pose on {summary['measured']} renders ({summary['subjects']} subjects), true focal length")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main()
