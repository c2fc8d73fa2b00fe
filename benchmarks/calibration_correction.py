"""Choose (and measure) the output correction that ends personalisation, on synthetic sessions.

The model card's ``adaptation.output_correction`` (webeyetrack/tracker/correction.py) is a
per-axis gain + offset fitted on the calibration samples after the head's SGD steps, shrunk
toward "no change" by two ridges, optionally followed by the embedding readout (a ridge regression
of what is left on the calibration frames' embeddings, its own ridge). Which ridges is an empirical question: too little shrinkage
and noise in 9 dots is fitted, too much and a person's offset stays. This script renders sessions
of faces that no training set and no other benchmark uses (ids 2xx), each one

    calibration (3x3 dots) -> validation (5 dots, head still) -> 4 s free viewing while the head
    moves (3-7 cm, 5-10 deg) -> validation again (same 5 dots, head moved)

on a mix of laptop and monitor screens, runs the Python tracker (the browser's pipeline) once per
session, and scores every (gain ridge, offset ridge) of a grid on both validation phases: accuracy
in cm of each dot's mean answer, averaged over dots and sessions. "none" is the head steps alone
(what the tracker did before); "offset only" has an infinite gain ridge. Then, with no correction
and with the best one, the same for k = 0, 1, 3, 5, 9 calibration dots (error vs k).

    .venv/bin/python benchmarks/calibration_correction.py [--model models_tfjs/blazegaze] [--sessions 6]
        [--start 0] [--identity astronaut|grace_hopper] [--painted] [--out build/bench/calibration_correction.json]

--painted: the faces are painted identities (painted100, painted101, ...: built from neither photo and
used by no training set), the closest thing here to a participant's new face; the rest of each
session (screen, head path, dots) is as without it.

Sessions are rendered once into build/bench/correction/ (``--renders``; about a minute each).
"""

from __future__ import annotations

import argparse
import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
from tqdm import tqdm

from webeyetrack.tracker.correction import PoseSubspace

ROOT = Path(__file__).resolve().parents[1]
# (label, width cm, height cm, camera above the top edge cm)
SCREENS = [("15.6 in laptop", 34.0, 19.0, 1.0), ("24 in monitor", 53.1, 29.9, 2.0), ("13.3 in laptop", 28.6, 17.9, 0.7),
           ("27 in monitor", 59.8, 33.6, 2.5), ("14 in laptop", 31.0, 17.4, 0.8), ("21.5 in monitor", 47.6, 26.8, 2.0)]
OFFSETS = [{"x_cm": 4, "y_cm": -1, "distance_cm": -6, "yaw_deg": 8}, {"x_cm": -5, "y_cm": 2, "distance_cm": 7, "yaw_deg": -10},
           {"x_cm": 3, "y_cm": -2, "distance_cm": -5, "yaw_deg": -6, "pitch_deg": 6}]
VALIDATION = [[0, 0], [-0.25, -0.25], [0.25, -0.25], [-0.25, 0.25], [0.25, 0.25]]
KS = (0, 1, 3, 5, 9)
GRID = [("none", None), ("offset only", (1e12, 0.0)), ("gain 1", (1.0, 0.0)), ("gain 0.1", (0.1, 0.0)),
        ("gain 0.03", (0.03, 0.0)), ("gain 0.01", (0.01, 0.0)), ("gain 0.003", (0.003, 0.0)), ("gain 0", (0.0, 0.0)),
        ("gain 0.01, offset 0.25", (0.01, 0.25)), ("gain 0.01, offset 1", (0.01, 1.0)),
        # then the embedding readout (correction.py) at three ridges
        ("gain 0.003, embedding 4", (0.003, 0.0, 4.0)), ("gain 0.003, embedding 8", (0.003, 0.0, 8.0)),
        ("gain 0.003, embedding 16", (0.003, 0.0, 16.0))]
#: with --pose-subspace: the readout's head-movement penalty (correction.py): (gain ridge, offset
#: ridge, embedding ridge, weight mu, rank: the subspace's first rank directions, None: all)
POSE_GRID = [(f"gain 0.003, embedding {e:g}, pose {mu:g} rank {k or 'all'}", (0.003, 0.0, e, mu, k))
             for k in (32, None) for e in (2.0, 4.0, 8.0) for mu in (4.0, 16.0, 64.0)]
#: the readout fade (correction.py, "Readout fade"): the readout at ridge 8, its weight falling with the
#: head's distance from the calibration pose (translation cm, rotation deg)
FADE_SCALES = {f"gain 0.003, embedding 8, fade {cm:g} cm {deg:g} deg": (cm, deg) for cm, deg in
               ((2.0, 3.0), (3.0, 5.0), (4.0, 6.0), (6.0, 10.0))}
FADE_GRID = [(name, (0.003, 0.0, 8.0)) for name in FADE_SCALES]
#: --grid card: the entries kept (the printed tables need "gain 0.01" as well)
CARD_GRID = ("none", "gain 0.01", "gain 0.003, embedding 8")
RIDGE_KEYS = ("gain_ridge", "offset_ridge", "embedding_ridge")
#: with --response-map: these GRID entries again, each answer first through the response map
#: (correction.py, "Response map")
RESPONSE_OF = ("gain 0.003", "gain 0.003, embedding 4", "gain 0.003, embedding 8", "gain 0.003, embedding 16")
RESPONSE_SUFFIX = ", response map"


def correction_options(ridges, floor: float = 0.0, pose_subspace=None) -> dict | None:
    """A GRID entry as GazeModel.correction_options (None: no correction); ``floor`` is the
    readout's variance floor (the model card's ``embedding_variance_floor``); a 4th value is the
    head-movement penalty's weight, with ``pose_subspace`` (a PoseSubspace)."""
    if ridges is None:
        return None
    o = {**dict(zip(RIDGE_KEYS, (*ridges, None)[:3], strict=True)), "embedding_variance_floor": floor}
    if len(ridges) > 3:
        if pose_subspace is None:
            raise ValueError("a head-movement penalty needs --pose-subspace")
        rank = ridges[4] if len(ridges) > 4 and ridges[4] is not None else len(pose_subspace.variances)
        if rank > len(pose_subspace.variances):
            raise ValueError(f"the pose subspace has {len(pose_subspace.variances)} directions, not {rank}")
        sub = PoseSubspace(pose_subspace.basis[: rank * pose_subspace.dim], pose_subspace.variances[:rank])
        o |= {"embedding_pose_weight": ridges[3], "embedding_pose_subspace": sub}
    return o


def card_floor(model_dir) -> float:
    """The readout's variance floor in a model's card (0 when its card has no readout)."""
    oc = (json.loads((Path(model_dir) / "model_card.json").read_text()).get("adaptation") or {}).get("output_correction") or {}
    return float(oc.get("embedding_variance_floor") or 0.0)


IDENTITIES = ("astronaut", "grace_hopper")


def session_indices(start: int, n: int, identity: str | None) -> list[int]:
    """Session indices: ``start .. start+n-1``, or with ``identity`` the first ``n`` of that identity's
    (sessions alternate the identities) from ``start`` on."""
    if identity is None:
        return list(range(start, start + n))
    first = start + (IDENTITIES.index(identity) - start) % 2
    return [first + 2 * j for j in range(n)]


def session_screen(i: int, screens: str = "cycle") -> tuple:
    """Session ``i``'s screen. ``cycle`` (the figures before December 21): screen i mod 6, so with the
    identities alternating one identity always gets the laptops and the other the monitors;
    ``paired``: screen (i // 2) mod 6, both sessions of a pair on one screen, so every six sessions of
    one identity see all six screens (identity and screen no longer confounded)."""
    if screens not in ("cycle", "paired"):
        raise ValueError(f"screens must be 'cycle' or 'paired', got {screens!r}")
    return SCREENS[(i if screens == "cycle" else i // 2) % len(SCREENS)]


#: --painted: session i's face is painted identity PAINTED_FIRST + i (training/synth/painted.py), a face
#: built from neither photo; training sets use painted0-89 (training/configs/synth_cpu_painted_ft.yaml) and
#: painted1000-1239 (synth_cpu_more_painted.yaml), so sessions 0-899 are faces no training set has seen
PAINTED_FIRST = 100


def session_script(i: int, screens: str = "cycle", painted: bool = False) -> tuple[str, dict]:
    identity = f"painted{PAINTED_FIRST + i}" if painted else IDENTITIES[i % 2]
    subject = f"{identity}-v{201 + i:03d}"
    label, w, h, off = session_screen(i, screens)
    dots = {"dot_ms": 1500, "margin": 0.1}
    moved = OFFSETS[i % len(OFFSETS)]
    return label, {
        "seed": 301 + i, "subject": subject, "fps": 15, "width": 640, "height": 480, "hfov_deg": 60,
        "screen": {"width_cm": w, "height_cm": h, "camera_offset_cm": off},
        "head": {"x_cm": 0, "y_cm": 4, "distance_cm": 60},
        "phases": [{"type": "calibration", "grid": 3, **dots}, {"type": "validation", "targets": VALIDATION, **dots},
                   {"type": "free", "duration_ms": 4000, "fixation_ms": [250, 900], "drift_cm": 1, "head_offset": moved},
                   {"type": "validation", "targets": VALIDATION, "head_offset": moved, **dots}],
    }


def render(script: dict, out: Path) -> Path:
    """Render (or keep, if rendered from the same script by the same renderer version) one session."""
    out.parent.mkdir(parents=True, exist_ok=True)
    spec = out.parent / f"{out.name}.json"
    spec.write_text(json.dumps(script))
    subprocess.run([str(ROOT / ".venv" / "bin" / "webeyetrack"), "synth", "session", "--script", str(spec), "--out", str(out),
                    "--reuse"], check=True, stdout=subprocess.DEVNULL)
    return out


def windows(truth: list[dict], phase: str) -> list[dict]:
    """One window per settled dot of ``phase`` (phase_index kept apart), as the JS benchmarks do."""
    by: dict[str, dict] = {}
    for r in truth:
        if r["phase"] != phase or r["saccade"] != "0":
            continue
        k = f"{r['phase_index']}/{r['dot_index']}"
        t = float(r["t_ms"])
        w = by.setdefault(k, {"target": (float(r["dot_x"]), float(r["dot_y"])), "from": t, "to": t,
                              "phase_index": int(r["phase_index"])})
        w["to"] = t
    return list(by.values())


def dot_accuracy(t, xy, wins, size) -> float:
    """Accuracy in cm of each window's mean answer vs its target, averaged over the windows."""
    errs = []
    for w in wins:
        m = (t >= w["from"] - 1e-6) & (t <= w["to"] + 1e-6) & np.isfinite(xy[:, 0])
        if m.any():
            errs.append(float(np.linalg.norm((xy[m].mean(axis=0) - np.asarray(w["target"])) * size)))
    return float(np.mean(errs)) if errs else float("nan")


def measure_session(model: str, d: Path, script: dict, desc: str = "measure", configure=None) -> dict:
    """Run the Python tracker (the browser's pipeline) once over session ``d`` rendered from
    ``script`` and add its calibration dots (not yet adapted). ``configure(tracker)``, if given, runs
    before the first frame. Returns {tracker, ms (measurements), cal, val (dot windows), phases
    (validation phase indices), size (screen cm)}."""
    from webeyetrack.geometry.screen import Screen
    from webeyetrack.tracker import Tracker
    from webeyetrack.tracker.io import read_video

    truth = list(csv.DictReader(open(d / "truth.csv")))
    cal = windows(truth, "calibration")
    val = windows(truth, "validation")
    sc = script["screen"]
    screen = Screen(width_cm=sc["width_cm"], height_cm=sc["height_cm"], camera_offset_cm=sc["camera_offset_cm"])
    focal = 320 / np.tan(np.radians(30))  # the sessions' 60 deg field of view at 640 px
    tracker = Tracker(model_dir=model, screen=screen, focal_px=focal)
    tracker.collector.keep_all = True
    if configure is not None:
        configure(tracker)
    _, frames = read_video(d / "session.webm")
    try:
        ms = [tracker.measure(rgb, t) for _, t, rgb in tqdm(frames, desc=desc, unit="frame", leave=False)]
    finally:
        tracker.close()
    for w in cal:
        tracker.add_calibration_point(w["target"], w["from"], w["to"], adapt=False)
    return {"tracker": tracker, "ms": ms, "cal": cal, "val": val, "phases": sorted({w["phase_index"] for w in val}),
            "size": np.array([sc["width_cm"], sc["height_cm"]])}


def score(tracker, ms, val, phases, size, cal):
    """(head still, head moved, calibration) accuracy in cm: each validation dot's mean answer vs its
    target, and the calibration dots' own (what personalisation has just seen)."""
    samples = [tracker.emit(m)[0] for m in ms]
    t = np.array([s.t for s in samples])
    xy = np.array([[np.nan, np.nan] if s.x is None else [s.x, s.y] for s in samples], dtype=float)
    still, moved = (dot_accuracy(t, xy, [w for w in val if w["phase_index"] == ph], size) for ph in (phases[0], phases[-1]))
    return still, moved, dot_accuracy(t, xy, cal, size)


def pose_shift(d: Path, ms, phases, scale_cm: float) -> dict:
    """How far the head moved between the two validation phases, estimated by the tracker (face
    origin and yaw / pitch of the model's head input, ``scale_cm`` its card's face-origin scale;
    frames with an open-eye measurement) and true (the render's): {"estimated", "true"}, each
    the moved phase's mean minus the still phase's over their settled frames: x, y, z cm, yaw, pitch deg.
    The gaze head and the correction see the estimate, so an error here is one they cannot undo."""
    from webeyetrack.tracker.gaze_model import head_pose_of_input

    truth = list(csv.DictReader(open(d / "truth.csv")))
    out = {}
    for kind in ("estimated", "true"):
        means = []
        for ph in (phases[0], phases[-1]):
            rows = []
            for r in truth:
                if r["phase"] != "validation" or int(r["phase_index"]) != ph or r["saccade"] != "0":
                    continue
                if kind == "true":
                    rows.append([float(r[k]) for k in ("face_origin_x_cm", "face_origin_y_cm", "face_origin_z_cm",
                                                        "head_yaw_deg", "head_pitch_deg")])
                    continue
                f = int(r["frame"])
                pose = ms[f].pose if f < len(ms) else None
                if pose is None:
                    continue
                rows.append(head_pose_of_input(pose, scale_cm)[:5])  # x, y, z cm, yaw, pitch deg
            means.append(np.mean(rows, axis=0) if rows else np.full(5, np.nan))
        out[kind] = [float(v) for v in means[1] - means[0]]
    return out


def wears_glasses(subject: str) -> bool:
    """Whether the session's face wears the renderer's glasses (procedural rims; grace_hopper's own,
    painted on her photo, do not count): the faces where the gaze after a head move fails most
    (docs/training/painted480v/README.md)."""
    from webeyetrack.training.synth.identity import parse_subject

    return parse_subject(subject).variation.glasses is not None


def glasses_split(results: list[dict], name: str, phase: str = "moved") -> tuple[float, float, int]:
    """(mean over the sessions with glasses, mean over those without, how many with) of ``phase``'s
    error under correction ``name``; NaN for an empty group."""
    g = np.array([bool(r.get("glasses")) for r in results])
    v = np.array([r[phase][name] for r in results], dtype=float)
    return (float(np.nanmean(v[g])) if g.any() else float("nan"),
            float(np.nanmean(v[~g])) if (~g).any() else float("nan"), int(g.sum()))


def shown(opts: dict) -> dict:
    """correction options for printing (the subspace as its size)"""
    ps, rm = opts.get("embedding_pose_subspace"), opts.get("response_map")
    opts = {**opts, "embedding_pose_subspace": f"{len(ps.variances)} x {ps.dim}"} if ps is not None else opts
    return {**opts, "response_map": f"{len(rm.pred[0])} + {len(rm.pred[1])} knots"} if rm is not None else opts


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--model", default=str(ROOT / "models_tfjs" / "blazegaze"))
    ap.add_argument("--sessions", type=int, default=6)
    ap.add_argument("--start", type=int, default=0,
                    help="first session index (e.g. --start 6: six further faces, to check a choice made on 0-5)")
    ap.add_argument("--identity", choices=IDENTITIES,
                    help="only sessions of this source identity (e.g. the one a model was trained without, "
                         "data.holdout_identities): --sessions of them, from the --start-th on")
    ap.add_argument("--painted", action="store_true",
                    help=f"faces built from neither photo: painted identity {PAINTED_FIRST} + i (no training set uses them)")
    ap.add_argument("--screens", choices=["cycle", "paired"], default="cycle",
                    help="screen per session: 'cycle' (i mod 6; with --identity one identity only ever gets the laptops, "
                         "the other the monitors) or 'paired' ((i // 2) mod 6: each identity sees every screen)")
    ap.add_argument("--pose-subspace", help="JSON from benchmarks/readout_pose_subspace.py, or a model card with "
                    "embedding_pose_subspace: adds the readout's head-movement penalty to the grid")
    ap.add_argument("--response-map", help="response_map.json from webeyetrack response-map, or a model card with "
                    "output_correction.response_map: adds the grid's main entries with the response map first")
    ap.add_argument("--renders", default=str(ROOT / "build" / "bench" / "correction"),
                    help="folder the sessions are rendered into and reused from (a session is rendered again when "
                         "its script or the renderer's version differs)")
    ap.add_argument("--face-scale-window", type=int,
                    help="frames in the tracker's running median of the person's face width (FaceScaleEstimator; "
                         "default: constants.FACE_SCALE_WINDOW)")
    ap.add_argument("--grid", choices=["full", "card"], default="full",
                    help="'card': only no correction and the shipped card's (gain 0.003, embedding 8), to compare "
                         "trackers or models quickly")
    ap.add_argument("--out", default=str(ROOT / "build" / "bench" / "calibration_correction.json"))
    a = ap.parse_args()
    if a.painted and a.identity:
        ap.error("--painted and --identity are exclusive")

    from webeyetrack.geometry.head_pose import FaceScaleEstimator
    from webeyetrack.tracker.correction import ResponseMap

    response_map = None
    if a.response_map:
        doc = json.loads(Path(a.response_map).read_text())
        knots = doc["knots"] if "knots" in doc else doc["adaptation"]["output_correction"]["response_map"]
        response_map = ResponseMap.from_dict(knots)

    pose_subspace = None
    if a.pose_subspace:  # readout_pose_subspace.py's JSON, or a model card that carries one
        doc = json.loads(Path(a.pose_subspace).read_text())
        sub = doc["subspace"] if "subspace" in doc else doc["adaptation"]["output_correction"]["embedding_pose_subspace"]
        pose_subspace = PoseSubspace.from_dict(sub)
    grid = GRID + FADE_GRID + (POSE_GRID if pose_subspace is not None else [])
    if response_map is not None:
        grid += [(name + RESPONSE_SUFFIX, r) for name, r in GRID if name in RESPONSE_OF]
    if a.grid == "card":
        grid = [(n, r) for n, r in grid if n in CARD_GRID]

    def options(name, ridges):
        o = correction_options(ridges, floor, pose_subspace)
        if name in FADE_SCALES:
            o["readout_fade"] = FADE_SCALES[name]
        if o is not None and name.endswith(RESPONSE_SUFFIX):
            o["response_map"] = response_map
        return o

    from webeyetrack.training.blazegaze.evaluate import GRID_ORDER

    floor = card_floor(a.model)
    results = []
    for i in session_indices(a.start, a.sessions, a.identity):
        label, script = session_script(i, a.screens, a.painted)
        tag = "" if a.screens == "cycle" else f"-{a.screens}"
        d = render(script, Path(a.renders) / f"{i}-{script['subject']}{tag}")
        def configure(tracker, w=script["width"], h=script["height"]):
            if a.face_scale_window:  # the geometry for the session's frame size, with its own face-scale window
                tracker._configure(w, h).scale = FaceScaleEstimator(window=a.face_scale_window)

        run = measure_session(a.model, d, script, desc=f"session {i} measure", configure=configure)
        tracker, ms, cal, val, phases, size = (run[k] for k in ("tracker", "ms", "cal", "val", "phases", "size"))
        row = {"subject": script["subject"], "screen": label, "glasses": wears_glasses(script["subject"]),
               "still": {}, "moved": {}, "pose_shift": pose_shift(d, ms, phases, tracker.model.pose_scale_cm)}
        for name, ridges in grid:
            tracker.model.correction_options = options(name, ridges)
            tracker.personalise(ms[-1].t)
            row["still"][name], row["moved"][name], row.setdefault("calibration", {})[name] = score(
                tracker, ms, val, phases, size, cal)
        # error vs the number of calibration dots k (first k of the 9-dot order: centre, corners,
        # edge midpoints), without and with the correction the grid will pick; k = 0 is the
        # meta-learned head unadapted
        order = sorted(cal, key=lambda w: GRID_ORDER.index((int(np.sign(round(w["target"][0], 3))),
                                                            int(np.sign(round(w["target"][1], 3))))))
        row["k"] = {}
        for k in KS:
            tracker.collector.clear_points()
            for w in order[:k]:
                tracker.add_calibration_point(w["target"], w["from"], w["to"], adapt=False)
            for name, ridges in grid:
                tracker.model.correction_options = options(name, ridges)
                if k:
                    tracker.personalise(ms[-1].t)
                else:
                    tracker.model.reset_head()
                    tracker.model.personalised = True  # answer with the unadapted head
                    tracker.pipeline.reset()
                row["k"].setdefault(name, {})[str(k)] = score(tracker, ms, val, phases, size, cal)[:2]
        results.append(row)
        print(f"{i} {script['subject']:18s} {label:16s} still: none {row['still']['none']:.2f} -> gain 0.01 "
              f"{row['still']['gain 0.01']:.2f} cm | moved: none {row['moved']['none']:.2f} -> {row['moved']['gain 0.01']:.2f} cm",
              flush=True)

    print(f"\nmodel {a.model}; {len(results)} sessions; accuracy (cm) of each dot's mean answer, mean over dots and sessions")
    print(f"{'correction (ridges x N)':40s} {'head still':>11s} {'head moved':>11s}   per session (still / moved)")
    for name, _ in grid:
        s = [r["still"][name] for r in results]
        m = [r["moved"][name] for r in results]
        per = "  ".join(f"{x:.1f}/{y:.1f}" for x, y in zip(s, m, strict=True))
        print(f"{name:40s} {np.nanmean(s):11.2f} {np.nanmean(m):11.2f}   {per}")
    # the session measures of issue #13: calibration dots (seen by personalisation) vs the final dots
    # (head moved), and their ratio, per session and pooled
    print(f"\n{'correction':40s} {'calibration':>11s} {'final (moved)':>13s} {'ratio pooled':>12s}   per-session ratio")
    for name, _ in grid:
        c = np.array([r["calibration"][name] for r in results])
        m = np.array([r["moved"][name] for r in results])
        print(f"{name:40s} {np.nanmean(c):11.2f} {np.nanmean(m):13.2f} {np.nanmean(m) / np.nanmean(c):12.2f}   "
              + " ".join(f"{x:.2f}" for x in m / c))
    mean_score = {n: np.nanmean([r["still"][n] for r in results] + [r["moved"][n] for r in results]) for n, _ in grid}
    best = min(mean_score, key=mean_score.get)
    print(f"lowest mean over both phases: {best} ({mean_score[best]:.2f} cm; none {mean_score['none']:.2f} cm); card: "
          f"adaptation.output_correction = {shown(options(best, dict(grid)[best]))}"
          if dict(grid)[best] else f"lowest mean over both phases: no correction ({mean_score[best]:.2f} cm)")
    # faces with glasses apart: they hold most of the error after a head move
    print("\nhead moved, faces with glasses (renderer's rims) / without, cm")
    for name in ("none", "gain 0.003, embedding 8", best):
        with_g, without_g, n_g = glasses_split(results, name)
        print(f"{name:40s} with glasses ({n_g}) {with_g:5.2f}   without ({len(results) - n_g}) {without_g:5.2f}")
    print("\nhead shift between the validation phases (moved - still), estimated / true: x, y, z cm; yaw, pitch deg")
    for i, r in enumerate(results):
        e, t = r["pose_shift"]["estimated"], r["pose_shift"]["true"]
        cells = "  ".join(f"{a:+5.1f}/{b:+5.1f}" for a, b in zip(e, t, strict=True))
        print(f"{i:2d} {r['subject']:18s} {cells}   moved (card) {r['moved'].get('gain 0.003, embedding 8', np.nan):.2f} cm")
    print("\nerror vs calibration dots k (first k of centre, corners, edges), cm, head still / head moved")
    print(f"{'correction':40s} " + " ".join(f"{'k=' + str(k):>11s}" for k in KS))
    for name in ("none", best):
        cells = []
        for k in KS:
            st = np.nanmean([r["k"][name][str(k)][0] for r in results])
            mv = np.nanmean([r["k"][name][str(k)][1] for r in results])
            cells.append(f"{st:5.2f}/{mv:5.2f}")
        print(f"{name:40s} " + " ".join(f"{c:>11s}" for c in cells))
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.out).write_text(json.dumps({"model": a.model, "identity": a.identity, "painted": a.painted, "screens": a.screens, "grid": [[n, r] for n, r in grid], "pose_subspace": a.pose_subspace, "response_map": a.response_map, "face_scale_window": a.face_scale_window, "best": best, "sessions": results}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
