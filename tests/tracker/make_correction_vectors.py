"""Shared vectors for the output correction (webeyetrack/tracker/correction.py and its JS twin
web/src/tracker/correction.js): fits on fixed answers/targets and the corrected query points.
The last case uses the parity fixture's adapted-head answers (tests/blazegaze/fixtures/parity), so
the JS test can check that GazeModel.adapt() ends at this correction.

    .venv/bin/python tests/tracker/make_correction_vectors.py    # rewrites tests/golden/correction_vectors.json
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from webeyetrack.tracker.correction import PoseSubspace, ResponseMap, fit_output_correction

ROOT = Path(__file__).resolve().parents[2]
OUT = ROOT / "tests" / "golden" / "correction_vectors.json"
PARITY = ROOT / "tests" / "blazegaze" / "fixtures" / "parity" / "fixture.json"
PARITY_RIDGES = (0.01, 0.5)


def build() -> dict:
    rng = np.random.default_rng(7)
    cases = []
    for n, gain_ridge, offset_ridge in [(9, 0.0, 0.0), (9, 0.01, 0.0), (45, 0.1, 0.5), (1, 0.01, 0.0), (3, 1.0, 2.0)]:
        t = rng.uniform(-0.45, 0.45, (n, 2))
        p = 0.6 * t + np.array([0.15, -0.05]) + rng.normal(0, 0.03, (n, 2))  # compressed and offset
        cases.append((p, t, gain_ridge, offset_ridge))
    # dots of several frames each (answers vary by noise within a dot), and a single dot
    for dots, frames, gain_ridge, offset_ridge in [(9, 10, 0.1, 0.0), (3, 8, 0.01, 0.25), (1, 10, 0.0, 0.0)]:
        tj = rng.uniform(-0.45, 0.45, (dots, 2))
        t = np.repeat(tj, frames, axis=0)
        p = 0.7 * t + np.array([-0.1, 0.08]) + rng.normal(0, 0.04, t.shape)
        cases.append((p, t, gain_ridge, offset_ridge))
    fx = json.loads(PARITY.read_text())["adaptation"]
    cases.append((np.array(fx["final_pred"]), np.array(fx["target"]), *PARITY_RIDGES))
    out = []
    query = rng.uniform(-0.5, 0.5, (6, 2))
    for p, t, g, o in cases:
        c = fit_output_correction(p, t, g, o)
        out.append({"pred": p.tolist(), "target": t.tolist(), "gain_ridge": g, "offset_ridge": o,
                    "correction": c.to_dict(), "query": query.tolist(), "corrected": c.apply(query).tolist()})
    # the embedding readout: dots of frames whose embeddings carry a person-specific linear map of
    # the target (what the head missed) plus frame noise
    emb_cases = []
    # the last case has more samples than READOUT_MAX_SAMPLES (fitted on an evenly spaced subset);
    # "still" cases: embeddings that carry no gaze, only frame noise, where a variance floor binds
    for dots, frames, dim, ridge, floor, still in [(9, 10, 24, 8.0, 0.0, False), (9, 6, 40, 1.0, 0.0, False),
                                                   (5, 4, 8, 0.5, 0.0, False), (1, 5, 6, 8.0, 0.0, False),
                                                   (25, 17, 4, 8.0, 0.0, False), (9, 10, 24, 8.0, 0.5, False),
                                                   (9, 10, 24, 8.0, 0.5, True)]:
        tj = rng.uniform(-0.45, 0.45, (dots, 2))
        t = np.repeat(tj, frames, axis=0)
        mix = rng.normal(0, 0 if still else 1, (2, dim))
        e = t @ mix + rng.normal(0, 0.03 if still else 0.3, (len(t), dim)) + rng.normal(0, 1, dim)
        p = 0.8 * t + 0.1 * np.tanh(t[:, ::-1]) + rng.normal(0, 0.02, t.shape)
        c = fit_output_correction(p, t, 0.003, 0.0, ridge, e, floor)
        qt = rng.uniform(-0.45, 0.45, (4, 2))
        qe = qt @ mix + rng.normal(0, 0.03 if still else 0.3, (4, dim)) + (e.mean(axis=0) - t.mean(axis=0) @ mix)
        qp = 0.8 * qt + 0.1 * np.tanh(qt[:, ::-1])
        emb_cases.append({"pred": p.tolist(), "target": t.tolist(), "embeddings": e.tolist(), "gain_ridge": 0.003,
                          "offset_ridge": 0.0, "embedding_ridge": ridge, "embedding_variance_floor": floor,
                          "correction": c.to_dict(), "query": qp.tolist(),
                          "query_embeddings": qe.tolist(), "corrected": c.apply(qp, qe).tolist()})
    # the readout's head-movement penalty: a subspace of rank m, the head's sway in it per dot
    pose_cases = []
    for dots, frames, dim, rank, ridge, weight in [(9, 10, 24, 4, 8.0, 1.0), (9, 6, 40, 8, 2.0, 16.0), (5, 80, 12, 3, 4.0, 4.0)]:
        q, _ = np.linalg.qr(rng.normal(size=(dim, rank)))
        sub = PoseSubspace(tuple(q.T.reshape(-1).tolist()), tuple(rng.uniform(0.01, 0.2, rank).tolist()))
        tj = rng.uniform(-0.45, 0.45, (dots, 2))
        t = np.repeat(tj, frames, axis=0)
        mix = rng.normal(0, 1, (2, dim))
        sway = np.repeat(rng.normal(0, 0.3, (dots, rank)), frames, axis=0) @ q.T
        e = t @ mix + sway + rng.normal(0, 0.3, (len(t), dim)) + rng.normal(0, 1, dim)
        p = 0.8 * t + 0.1 * np.tanh(t[:, ::-1]) + rng.normal(0, 0.02, t.shape)
        c = fit_output_correction(p, t, 0.003, 0.0, ridge, e, 0.0, sub, weight)
        qt = rng.uniform(-0.45, 0.45, (4, 2))
        qe = qt @ mix + rng.normal(0, 0.3, (4, dim)) + (e.mean(axis=0) - t.mean(axis=0) @ mix) + q[:, 0]
        qp = 0.8 * qt + 0.1 * np.tanh(qt[:, ::-1])
        pose_cases.append({"pred": p.tolist(), "target": t.tolist(), "embeddings": e.tolist(), "gain_ridge": 0.003,
                           "offset_ridge": 0.0, "embedding_ridge": ridge, "embedding_pose_weight": weight,
                           "embedding_pose_subspace": sub.to_dict(), "correction": c.to_dict(), "query": qp.tolist(),
                           "query_embeddings": qe.tolist(), "corrected": c.apply(qp, qe).tolist()})
    # the response map: answers compressed toward the edges (a bend no gain can undo), the map
    # measured from that bend; queries inside, between and beyond the knots; with and without a readout
    response_cases = []
    knots = np.array([-0.4, -0.3, -0.2, -0.1, 0.0, 0.1, 0.2, 0.3, 0.4])
    bend = lambda v: 0.42 * np.tanh(v / 0.42)  # noqa: E731
    for dots, frames, dim, ridge in [(9, 10, 0, None), (9, 6, 16, 8.0), (3, 5, 0, None)]:
        rmap = ResponseMap((tuple(bend(knots)), tuple(bend(knots) * 0.8 + 0.02)), (tuple(knots), tuple(knots)))
        tj = rng.uniform(-0.45, 0.45, (dots, 2))
        t = np.repeat(tj, frames, axis=0)
        p = np.stack([bend(t[:, 0]) + 0.03, 0.8 * bend(t[:, 1]) - 0.05], axis=1) + rng.normal(0, 0.02, t.shape)
        e = (t @ rng.normal(0, 1, (2, dim)) + rng.normal(0, 0.3, (len(t), dim))) if dim else None
        c = fit_output_correction(p, t, 0.003, 0.0, ridge, e, 0.0, response_map=rmap)
        qp = np.array([[-0.6, 0.55], [-0.41, -0.3], [0.0, 0.0], [0.05, 0.12], [0.33, 0.3], [0.39, 0.31], [0.7, -0.5]])
        qe = (rng.normal(0, 1, (len(qp), dim)) + e.mean(axis=0)) if dim else None
        response_cases.append({"pred": p.tolist(), "target": t.tolist(), "embeddings": None if e is None else e.tolist(),
                               "gain_ridge": 0.003, "offset_ridge": 0.0, "embedding_ridge": ridge,
                               "response_map": rmap.to_dict(), "correction": c.to_dict(), "query": qp.tolist(),
                               "mapped": rmap.apply(qp).tolist(), "query_embeddings": None if qe is None else qe.tolist(),
                               "corrected": c.apply(qp, qe).tolist()})
    # the readout fade: calibration frames with a head that sways a little around one pose; queries
    # at that pose, near it and far from it (the readout's share falls to nothing)
    fade_cases = []
    for dots, frames, dim, fade in [(9, 10, 24, (3.0, 5.0)), (5, 6, 8, (1.0, 2.0))]:
        tj = rng.uniform(-0.45, 0.45, (dots, 2))
        t = np.repeat(tj, frames, axis=0)
        mix = rng.normal(0, 1, (2, dim))
        e = t @ mix + rng.normal(0, 0.3, (len(t), dim)) + rng.normal(0, 1, dim)
        p = 0.8 * t + 0.1 * np.tanh(t[:, ::-1]) + rng.normal(0, 0.02, t.shape)
        home = np.array([1.0, 4.0, 60.0, 5.0, -3.0, 1.0])
        heads = home + rng.normal(0, 0.5, (len(t), 6))
        c = fit_output_correction(p, t, 0.003, 0.0, 8.0, e, 0.0, readout_fade=fade, head_poses=heads)
        qt = rng.uniform(-0.45, 0.45, (4, 2))
        qe = qt @ mix + rng.normal(0, 0.3, (4, dim)) + (e.mean(axis=0) - t.mean(axis=0) @ mix)
        qp = 0.8 * qt + 0.1 * np.tanh(qt[:, ::-1])
        qh = home + np.array([[0, 0, 0, 0, 0, 0], [1, -1, 0.5, 2, 0, -1], [4, 0, -6, 8, 3, 0], [0, 0, 20, 0, 0, 30]], float)
        fade_cases.append({"pred": p.tolist(), "target": t.tolist(), "embeddings": e.tolist(), "head_poses": heads.tolist(),
                           "gain_ridge": 0.003, "offset_ridge": 0.0, "embedding_ridge": 8.0,
                           "embedding_readout_fade": {"translation_cm": fade[0], "rotation_deg": fade[1]},
                           "correction": c.to_dict(), "query": qp.tolist(), "query_embeddings": qe.tolist(),
                           "query_heads": qh.tolist(), "weights": c.fade.weight(qh).tolist(),
                           "corrected": c.apply(qp, qe, qh).tolist()})
    return {"about": "generated by tests/tracker/make_correction_vectors.py; do not edit",
            "parity_case": len(out) - 1, "cases": out, "embedding_cases": emb_cases, "pose_cases": pose_cases,
            "response_cases": response_cases, "fade_cases": fade_cases}


if __name__ == "__main__":
    OUT.write_text(json.dumps(build(), indent=1) + "\n")
    print(OUT)
