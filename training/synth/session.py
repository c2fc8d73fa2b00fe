"""``webeyetrack synth session``: a scripted recording session with exact ground truth.

A YAML script lists phases; every frame is rendered from the script's subject, camera and screen,
and written to a WebM (VP8, for ``<video>``), a Y4M (I420, for Chromium's
``--use-file-for-fake-video-capture``) and ``truth.csv`` (one row per frame). Script keys and
defaults (all optional)::

    seed: 0
    subject: astronaut-v003          # <identity>-v<index>
    fps: 30
    width: 640
    height: 480
    hfov_deg: 60                      # or focal_px: 554.3
    screen: {width_cm: 34, height_cm: 19, camera_offset_cm: 1}
    head: {x_cm: 0, y_cm: 4, distance_cm: 60, yaw_deg: 0, pitch_deg: 0, sway_cm: 0.4, sway_deg: 1.5}
    degradation: 0.6                  # webcam degradation strength (0 = clean)
    blink_rate_hz: 0.25               # spontaneous blinks (Poisson), 150 ms each
    phases:
      - {type: calibration, grid: 3, dot_ms: 1800, margin: 0.1}
      - {type: free, duration_ms: 25000, fixation_ms: [250, 900], drift_cm: 3, lean_cm: 10,
         yaw_deg: 15, pitch_deg: 8}
      - {type: validation, points: 9, dot_ms: 1800, margin: 0.1}

A dot phase may list its dots instead: ``targets: [[x, y], ...]`` (normalised), e.g. the same
validation dots before and after the head moved.

Any phase may carry ``head_offset: {x_cm, y_cm, distance_cm, yaw_deg, pitch_deg}`` (all optional,
default 0): the head's rest pose moves by that much for the whole phase, gliding there over the
phase's first ``head_offset_ms`` (default 1500) from the previous phase's offset. A validation
phase with an offset is how a session asks "does the calibration survive the head moving?".

Dot phases show each dot for ``dot_ms``; the eyes react after ``latency_ms`` (200) and fly for
``saccade_ms`` (50), then fixate with small jitter. ``free`` looks at random screen points with
saccades between them while the head drifts sideways, leans in and out and turns. The CSV's
``saccade`` flag is 1 while the eyes are not yet on the current target (latency + flight).
"""

from __future__ import annotations

import csv
import json
import math
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml
from tqdm import tqdm

from webeyetrack.geometry.camera import Intrinsics
from webeyetrack.geometry.head_pose import euler_angles_deg
from webeyetrack.geometry.screen import Screen

from .identity import IdentityError, parse_subject
from .render import RENDER_VERSION, Lighting, render
from .scene import head_pose_for
from .webcam import Degradation, background, degrade, sample_lighting

DEFAULT_SCRIPT = {
    "seed": 0,
    "subject": "astronaut-v003",
    "fps": 30,
    "width": 640,
    "height": 480,
    "hfov_deg": 60.0,
    "screen": {"width_cm": 34.0, "height_cm": 19.0, "camera_offset_cm": 1.0},
    "head": {"x_cm": 0.0, "y_cm": 4.0, "distance_cm": 60.0, "yaw_deg": 0.0, "pitch_deg": 0.0,
             "sway_cm": 0.4, "sway_deg": 1.5},
    "degradation": 0.6,
    "blink_rate_hz": 0.25,
    "phases": [
        {"type": "calibration", "grid": 3, "dot_ms": 1800, "margin": 0.1},
        {"type": "free", "duration_ms": 25000, "fixation_ms": [250, 900], "drift_cm": 3.0, "lean_cm": 10.0,
         "yaw_deg": 15.0, "pitch_deg": 8.0},
        {"type": "validation", "points": 9, "dot_ms": 1800, "margin": 0.1},
    ],
}
PHASE_TYPES = ("calibration", "validation", "free")
HEAD_OFFSET_KEYS = ("x_cm", "y_cm", "distance_cm", "yaw_deg", "pitch_deg")
CSV_FIELDS = ("frame", "t_ms", "phase", "phase_index", "dot_index", "dot_x", "dot_y", "target_x", "target_y",
              "target_cm_x", "target_cm_y", "saccade", "blink", "head_yaw_deg", "head_pitch_deg", "head_roll_deg",
              "head_tx_cm", "head_ty_cm", "head_tz_cm", "face_origin_x_cm", "face_origin_y_cm", "face_origin_z_cm",
              "eye_to_target_cm", "iris_right_u", "iris_right_v", "iris_left_u", "iris_left_v")


class SessionScriptError(ValueError):
    """The session script is malformed."""


def load_script(path: Path | None) -> dict:
    """The script at ``path`` merged over :data:`DEFAULT_SCRIPT` (None = the default)."""
    script = {k: (dict(v) if isinstance(v, dict) else v) for k, v in DEFAULT_SCRIPT.items()}
    if path is None:
        return script
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"session script {path} does not exist")
    doc = yaml.safe_load(path.read_text()) or {}
    if not isinstance(doc, dict):
        raise SessionScriptError(f"{path}: expected a mapping at the top level")
    unknown = set(doc) - set(DEFAULT_SCRIPT)
    if unknown:
        raise SessionScriptError(f"{path}: unknown keys {sorted(unknown)}; known: {sorted(DEFAULT_SCRIPT)}")
    for k, v in doc.items():
        script[k] = {**script[k], **v} if isinstance(script.get(k), dict) and isinstance(v, dict) else v
    if not isinstance(script["phases"], list) or not script["phases"]:
        raise SessionScriptError(f"{path}: 'phases' must be a non-empty list")
    for i, ph in enumerate(script["phases"]):
        if not isinstance(ph, dict) or ph.get("type") not in PHASE_TYPES:
            raise SessionScriptError(f"{path}: phase {i} needs a 'type' out of {PHASE_TYPES}")
        off = ph.get("head_offset", {})
        if not isinstance(off, dict) or set(off) - set(HEAD_OFFSET_KEYS):
            raise SessionScriptError(f"{path}: phase {i}: head_offset takes only {HEAD_OFFSET_KEYS}")
    if script["fps"] <= 0 or script["width"] <= 0 or script["height"] <= 0:
        raise SessionScriptError(f"{path}: fps, width and height must be positive")
    return script


@dataclass
class Fixation:
    """One target shown/looked at from ``t0`` (ms) until the next one."""

    t0: float
    target: np.ndarray  # normalised
    phase: str
    phase_index: int
    dot_index: int  # -1 in free looking
    shown: bool  # a dot is displayed


def plan_fixations(script: dict, rng: np.random.Generator) -> tuple[list[Fixation], float, list[tuple]]:
    """Fixation list, total duration (ms) and phase spans ``(name, index, t0, t1, params)``."""
    fix: list[Fixation] = []
    spans = []
    t = 0.0
    for pi, ph in enumerate(script["phases"]):
        t_start = t
        kind = ph["type"]
        if kind in ("calibration", "validation"):
            m = float(ph.get("margin", 0.1))
            if "targets" in ph:
                pts = np.asarray(ph["targets"], float).reshape(-1, 2)
                if not len(pts) or np.abs(pts).max() > 0.5:
                    raise SessionScriptError(f"phase {pi}: targets must be [[x, y], ...] within [-0.5, 0.5]")
            elif "points" in ph and kind == "validation":
                pts = rng.uniform(-0.5 + m, 0.5 - m, (int(ph["points"]), 2))
            else:
                g = int(ph.get("grid", 3))
                if g < 1:
                    raise SessionScriptError(f"phase {pi}: grid must be >= 1")
                ax = np.linspace(-0.5 + m, 0.5 - m, g) if g > 1 else np.zeros(1)
                pts = np.array([(x, y) for y in ax for x in ax])
                if kind == "calibration" and ph.get("shuffle", True):
                    pts = pts[rng.permutation(len(pts))]
            dot_ms = float(ph.get("dot_ms", 1800))
            for di, p in enumerate(pts):
                fix.append(Fixation(t, np.asarray(p, float), kind, pi, di, True))
                t += dot_ms
        else:
            dur = float(ph.get("duration_ms", 25000))
            lo, hi = ph.get("fixation_ms", [250, 900])
            end = t + dur
            while t < end:
                fix.append(Fixation(t, rng.uniform(-0.48, 0.48, 2), kind, pi, -1, False))
                t += float(rng.uniform(lo, hi))
            t = end
        spans.append((kind, pi, t_start, t, ph))
    return fix, t, spans


def _smooth_noise(rng: np.random.Generator, n_terms: int = 4, period_s: tuple[float, float] = (4.0, 14.0)):
    """A smooth random function of time (s) in [-1, 1] (sum of sines)."""
    f = 1.0 / rng.uniform(*period_s, n_terms)
    ph = rng.uniform(0, 2 * np.pi, n_terms)
    a = rng.uniform(0.5, 1.0, n_terms)
    a /= a.sum()
    return lambda ts: float(np.sum(a * np.sin(2 * np.pi * f * ts + ph)))


def head_offset_at(spans: list[tuple], t_ms: float) -> np.ndarray:
    """Offset of the head's rest pose at ``t_ms`` (x, y, distance cm; yaw, pitch deg), gliding
    linearly from the previous phase's ``head_offset`` to the current one's."""
    prev = np.zeros(len(HEAD_OFFSET_KEYS))
    for _kind, _pi, t0, t1, ph in spans:
        off = ph.get("head_offset", {})
        cur = np.array([float(off.get(k, 0.0)) for k in HEAD_OFFSET_KEYS])
        last = t1 >= spans[-1][3]
        if t0 <= t_ms < t1 or (last and t_ms >= t1):
            glide = float(ph.get("head_offset_ms", 1500.0))
            a = 1.0 if glide <= 0 else min(1.0, max(0.0, (t_ms - t0) / glide))
            return prev + a * (cur - prev)
        prev = cur
    return prev


def cached_session(out: Path, script: dict, webm: bool = True) -> dict | None:
    """The summary of a session already rendered in ``out`` from the same resolved ``script`` by
    this renderer version (:data:`.render.RENDER_VERSION`), with all its files; None otherwise."""
    try:
        summary = json.loads((Path(out) / "session.json").read_text())
    except (OSError, ValueError):
        return None
    files = ["session.y4m", "truth.csv"] + (["session.webm"] if webm else [])
    same = (summary.get("render_version") == RENDER_VERSION
            and json.dumps(summary.get("script"), sort_keys=True, default=float) == json.dumps(script, sort_keys=True, default=float))
    return summary if same and all((Path(out) / f).is_file() for f in files) else None


def render_session(script_path: Path | None, out: Path, seed: int | None = None, webm: bool = True,
                   progress: bool = True, reuse: bool = False) -> dict:
    """Render the session; writes ``session.webm``, ``session.y4m``, ``truth.csv`` and
    ``session.json`` (the resolved script, timings and renderer version) into ``out``. Returns the
    summary. ``reuse``: keep a session already in ``out`` (:func:`cached_session`) instead."""
    script = load_script(script_path)
    if seed is not None:
        script["seed"] = int(seed)
    if reuse and (cached := cached_session(out, script, webm)) is not None:
        if progress:
            print(f"cached: {out} (same script, renderer version {cached['render_version']})")
        return cached
    rng = np.random.default_rng(script["seed"])
    try:
        subject = parse_subject(script["subject"])
    except IdentityError as exc:
        raise SessionScriptError(str(exc)) from exc
    W, H, fps = int(script["width"]), int(script["height"]), float(script["fps"])
    intr = (Intrinsics.from_focal(W, H, float(script["focal_px"])) if script.get("focal_px")
            else Intrinsics.from_fov(W, H, float(script["hfov_deg"])))
    sc = script["screen"]
    screen = Screen(width_cm=float(sc["width_cm"]), height_cm=float(sc["height_cm"]),
                    camera_offset_cm=float(sc["camera_offset_cm"]))
    hd = script["head"]
    fixations, total_ms, spans = plan_fixations(script, rng)
    n_frames = int(math.floor(total_ms * fps / 1000.0))
    bg = background(rng, W, H)
    light = sample_lighting(rng) if script["degradation"] > 0 else Lighting()
    deg = Degradation.sample(rng, float(script["degradation"]))
    # Blinks: Poisson process, 150 ms closure profile.
    blinks = []
    tb = float(rng.exponential(1000.0 / script["blink_rate_hz"])) if script["blink_rate_hz"] > 0 else math.inf
    while tb < total_ms:
        blinks.append(tb)
        tb += 300.0 + float(rng.exponential(1000.0 / script["blink_rate_hz"]))
    sway = [_smooth_noise(rng) for _ in range(5)]
    free_motion = [_smooth_noise(rng, period_s=(5.0, 16.0)) for _ in range(5)]
    latency, flight = 200.0, 50.0

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    import imageio_ffmpeg

    ffmpeg = imageio_ffmpeg.get_ffmpeg_exe()
    cmd = [ffmpeg, "-hide_banner", "-loglevel", "error", "-y", "-f", "rawvideo", "-pix_fmt", "rgb24",
           "-s", f"{W}x{H}", "-r", f"{fps:g}", "-i", "-"]
    if webm:
        # "good" deadline on one thread: the same frames decode from every render of a script
        # ("realtime" trades quality for the encoder's own speed, so renders differed run to run)
        cmd += ["-c:v", "libvpx", "-b:v", "1500k", "-deadline", "good", "-cpu-used", "5", "-threads", "1",
                "-pix_fmt", "yuv420p", str(out / "session.webm")]
    cmd += ["-pix_fmt", "yuv420p", "-f", "yuv4mpegpipe", str(out / "session.y4m")]
    proc = subprocess.Popen(cmd, stdin=subprocess.PIPE)
    t_wall = time.perf_counter()
    fi = 0
    prev_target = fixations[0].target.copy()
    try:
        with (out / "truth.csv").open("w", newline="") as fcsv:
            wr = csv.writer(fcsv)
            wr.writerow(CSV_FIELDS)
            for k in tqdm(range(n_frames), desc="synth session", unit="frame", disable=not progress):
                t_ms = k * 1000.0 / fps
                while fi + 1 < len(fixations) and fixations[fi + 1].t0 <= t_ms:
                    prev_target = _gaze_at(fixations[fi], fixations[fi].t0 + 1e9, prev_target, latency, flight)[0]
                    fi += 1
                fx = fixations[fi]
                gaze, saccade = _gaze_at(fx, t_ms, prev_target, latency, flight)
                if not saccade:
                    gaze = gaze + rng.normal(0.0, 0.002, 2)  # fixational jitter (~0.1 deg)
                span = next(s for s in spans if s[1] == fx.phase_index)
                ts = t_ms / 1000.0
                off = head_offset_at(spans, t_ms)
                x = hd["x_cm"] + off[0] + hd["sway_cm"] * sway[0](ts)
                y = hd["y_cm"] + off[1] + hd["sway_cm"] * sway[1](ts)
                z = hd["distance_cm"] + off[2] + hd["sway_cm"] * sway[2](ts)
                yaw = hd["yaw_deg"] + off[3] + hd["sway_deg"] * sway[3](ts)
                pitch = hd["pitch_deg"] + off[4] + hd["sway_deg"] * sway[4](ts)
                if fx.phase == "free":
                    ph = span[4]
                    # Ramp the motion in and out over 1 s so phases join smoothly.
                    ramp = min(1.0, (t_ms - span[2]) / 1000.0, (span[3] - t_ms) / 1000.0)
                    ramp = max(ramp, 0.0)
                    x += ramp * float(ph.get("drift_cm", 3.0)) * free_motion[0](ts)
                    y += ramp * 0.5 * float(ph.get("drift_cm", 3.0)) * free_motion[1](ts)
                    z += ramp * float(ph.get("lean_cm", 10.0)) * free_motion[2](ts)
                    yaw += ramp * float(ph.get("yaw_deg", 15.0)) * free_motion[3](ts)
                    pitch += ramp * float(ph.get("pitch_deg", 8.0)) * free_motion[4](ts)
                b = max([_blink_profile(t_ms - tb0) for tb0 in blinks] + [0.0])
                R, t = head_pose_for(subject, yaw, pitch, 0.0, np.array([x, y, z]))
                tcam = screen.norm_to_camera(gaze)
                res = render(subject, intr, R, t, tcam, blink=b, lighting=light, background=bg)
                img = degrade(res.image, deg, rng)
                proc.stdin.write(img.tobytes())
                m = res.mesh_cm
                origin = ((m[33] + m[133]) / 2 + (m[362] + m[263]) / 2) / 2
                e = euler_angles_deg(R)
                tcm = screen.norm_to_cm(gaze)
                e2t = np.mean([np.linalg.norm(tcam - res.eye_centers_cm[s]) for s in ("right", "left")])
                wr.writerow([k, f"{t_ms:.3f}", fx.phase, fx.phase_index, fx.dot_index,
                             *(f"{v:.5f}" for v in (fx.target if fx.shown else (math.nan, math.nan))),
                             *(f"{v:.5f}" for v in gaze), *(f"{v:.4f}" for v in tcm), int(saccade), f"{b:.3f}",
                             *(f"{v:.4f}" for v in e), *(f"{v:.4f}" for v in t), *(f"{v:.4f}" for v in origin),
                             f"{e2t:.4f}", *(f"{v:.3f}" for v in (*res.iris_px["right"], *res.iris_px["left"]))])
    finally:
        proc.stdin.close()
        rc = proc.wait()
    if rc != 0:
        raise RuntimeError(f"ffmpeg failed with exit code {rc}")
    wall = time.perf_counter() - t_wall
    summary = {"frames": n_frames, "duration_ms": total_ms, "fps": fps, "render_seconds": wall, "render_version": RENDER_VERSION,
               "subject": subject.name, "focal_px": intr.fx, "width": W, "height": H,
               "files": {"webm": "session.webm" if webm else None, "y4m": "session.y4m", "truth": "truth.csv"},
               "phases": [{"type": s[0], "index": s[1], "t0_ms": s[2], "t1_ms": s[3]} for s in spans],
               "script": script}
    (out / "session.json").write_text(json.dumps(summary, indent=2, default=float))
    if progress:
        print(f"rendered {n_frames} frames ({total_ms / 1000:.1f} s of video) in {wall:.1f} s -> {out}")
    return summary


def _gaze_at(fx: Fixation, t_ms: float, prev: np.ndarray, latency: float, flight: float) -> tuple[np.ndarray, bool]:
    """Where the eyes look at ``t_ms`` during fixation ``fx`` (normalised) and whether they are
    still on their way (latency or saccade). Free looking has no latency (self-paced)."""
    dt = t_ms - fx.t0
    lat = latency if fx.shown else 0.0
    if dt < lat:
        return prev.copy(), True
    if dt < lat + flight:
        s = (dt - lat) / flight
        s = 0.5 - 0.5 * math.cos(math.pi * s)  # smooth acceleration / deceleration
        return prev + s * (fx.target - prev), True
    return fx.target.copy(), False


def _blink_profile(dt_ms: float, dur_ms: float = 150.0) -> float:
    """Lid closure of a blink ``dt_ms`` after its start (0..1, peak in the middle)."""
    if dt_ms < 0 or dt_ms > dur_ms:
        return 0.0
    return math.sin(math.pi * dt_ms / dur_ms)
