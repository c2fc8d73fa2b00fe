"""A lab's own consented recordings, as the study server exports them (layout version 1,
``docs/study/recording.md``): a zip or its unpacked folder.

    ROOT/dataset.json                 {"layout": "webeyetrack-recordings", "version": 1, "participants": [...]}
    ROOT/sub-<id>/video.webm          the webcam video (MediaRecorder WebM)
    ROOT/sub-<id>/frames.csv          i, media_time_ms, task, target_x, target_y, target_x_cm, target_y_cm,
                                      instruction, pred_state, pred_x, pred_y (one row per displayed frame)
    ROOT/sub-<id>/screen.json         width_cm, height_cm, width_px, height_px, camera_offset_cm [x, y]
    ROOT/sub-<id>/device.json         ..., frame_rate

Each video is decoded with OpenCV. A row whose ``i`` names a decoded frame whose time is the row's
``media_time_ms`` (within 1.5 ms: the participant page writes ``i`` as the frame's index in the file
it read back) is that frame, exactly, even when a busy camera gave two frames the same millisecond;
any other decoded frame is matched to the row with the nearest ``media_time_ms`` (the decoded
frame's time from the video's first frame), within half a frame interval (``device.json``'s
``frame_rate``, else the median interval of the decoded frames).
Decoded frames without a row, rows matched by a closer frame already, and rows without a target are
skipped and counted (:class:`MatchStats`). ``target_norm`` is the frame's dot (normalised, +x right,
+y down), ``screen_cm`` the measured screen, ``target_camera_cm`` the dot in the camera frame
(OpenCV axes, the subject's right = -x, down = +y; the screen plane is the camera's plane, offset by
``camera_offset_cm``), ``pose_group`` the task (grid 0, pursuit 1, head 2, none 3).
"""

from __future__ import annotations

import bisect
import csv
import json
import shutil
import tempfile
import zipfile
from collections.abc import Iterator
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from .common import RawSample

DATASET = "webeyetrack-recordings"
LAYOUT_VERSION = 1
TASK_GROUPS = {"grid": 0, "pursuit": 1, "head": 2, "": 3}
REQUIRED_COLUMNS = ("i", "media_time_ms", "task", "target_x", "target_y")
INDEX_TOLERANCE_MS = 1.5  #: a row's ``i`` is trusted when that frame's time is this close to the row's


@dataclass
class MatchStats:
    """How the decoded frames met the timeline rows, per dataset (and per participant)."""

    decoded: int = 0
    matched: int = 0
    by_index: int = 0  # rows matched through their ``i`` (the rest by nearest time)
    no_row: int = 0  # decoded frames with no row within half a frame
    row_taken: int = 0  # decoded frames whose nearest row a closer frame had matched
    no_target: int = 0  # matched, but no dot was shown (skipped: no label)
    rows_unmatched: int = 0  # rows no decoded frame met
    participants: dict = field(default_factory=dict)

    def as_dict(self) -> dict:
        return asdict(self)


def decoded_times_ms(video: Path) -> list[float]:
    """The presentation time (ms from the first frame) of every frame OpenCV decodes from ``video``."""
    import cv2

    cap = cv2.VideoCapture(str(video))
    if not cap.isOpened():
        raise ValueError(f"{video}: OpenCV cannot open this video")
    times = []
    try:
        while cap.grab():
            times.append(float(cap.get(cv2.CAP_PROP_POS_MSEC)))
    finally:
        cap.release()
    if not times:
        raise ValueError(f"{video}: no decodable frame")
    return [t - times[0] for t in times]


def read_rows(path: Path) -> list[dict]:
    with open(path, newline="") as fh:
        reader = csv.DictReader(fh)
        missing = [c for c in REQUIRED_COLUMNS if c not in (reader.fieldnames or [])]
        if missing:
            raise ValueError(f"{path}: missing columns {missing}")
        rows = list(reader)
    for r in rows:
        r["_t"] = float(r["media_time_ms"])
    rows.sort(key=lambda r: r["_t"])
    return rows


def match_frames(times: list[float], rows: list[dict], tolerance_ms: float, stats: MatchStats) -> list[tuple[int, dict]]:
    """(decoded frame index, row) pairs: a row whose ``i`` names a decoded frame of its time (within
    INDEX_TOLERANCE_MS) is that frame; every other decoded frame goes to the nearest row not matched
    yet within ``tolerance_ms``, one frame per row (the closer one wins)."""
    best: dict[int, tuple[float, int]] = {}  # row index -> (|dt|, frame)
    taken: set[int] = set()
    for c, r in enumerate(rows):
        try:
            i = int(r["i"])
        except (TypeError, ValueError):
            continue
        if 0 <= i < len(times) and i not in taken and abs(times[i] - r["_t"]) <= INDEX_TOLERANCE_MS:
            best[c] = (0.0, i)
            taken.add(i)
    stats.by_index += len(best)
    rest = [c for c in range(len(rows)) if c not in best]
    keys = [rows[c]["_t"] for c in rest]
    for k, t in enumerate(times):
        if k in taken:
            continue
        j = bisect.bisect_left(keys, t)
        cands = [c for c in (j - 1, j) if 0 <= c < len(keys)]
        if not cands:
            stats.no_row += 1
            continue
        c = min(cands, key=lambda c: abs(keys[c] - t))
        d = abs(keys[c] - t)
        c = rest[c]
        if d > tolerance_ms:
            stats.no_row += 1
            continue
        if c in best:
            stats.row_taken += 1
            if d >= best[c][0]:
                continue
        best[c] = (d, k)
    stats.rows_unmatched += len(rows) - len(best)
    return sorted(((k, rows[c]) for c, (_, k) in best.items()), key=lambda x: x[0])


def load_participant(pdir: Path, stats: MatchStats | None = None) -> Iterator[RawSample]:
    pdir = Path(pdir)
    stats = stats if stats is not None else MatchStats()
    for name in ("video.webm", "frames.csv", "screen.json"):
        if not (pdir / name).is_file():
            raise FileNotFoundError(f"{pdir}: missing {name}")
    screen = json.loads((pdir / "screen.json").read_text())
    device = json.loads((pdir / "device.json").read_text()) if (pdir / "device.json").is_file() else {}
    screen_cm = np.array([float(screen["width_cm"]), float(screen["height_cm"])])
    cam = np.asarray(screen.get("camera_offset_cm", [0.0, 0.0]), float)
    rows = read_rows(pdir / "frames.csv")
    times = decoded_times_ms(pdir / "video.webm")
    if device.get("frame_rate"):
        interval = 1000.0 / float(device["frame_rate"])
    else:
        interval = float(np.median(np.diff(times))) if len(times) > 1 else 1000.0 / 30
    local = MatchStats()
    pairs = match_frames(times, rows, interval / 2, local)
    local.decoded = len(times)
    try:
        for k, row in pairs:
            if row["target_x"] == "" or row["target_y"] == "":
                local.no_target += 1
                continue
            local.matched += 1
            target = np.array([float(row["target_x"]), float(row["target_y"])])
            on_screen = np.array([target[0] * screen_cm[0], (target[1] + 0.5) * screen_cm[1]])  # from top-centre
            rel = on_screen - cam
            yield RawSample(
                dataset=DATASET, subject=pdir.name, frame_id=int(row["i"]), target_norm=target, screen_cm=screen_cm,
                video_path=pdir / "video.webm", video_frame=k, target_camera_cm=np.array([-rel[0], rel[1], 0.0]),
                pose_group=TASK_GROUPS.get(row.get("task", ""), 3),
                extras={"media_time_ms": row["_t"], "decoded_ms": times[k], "task": row.get("task", ""),
                        "instruction": row.get("instruction", "")})
    finally:
        counts = {k: v for k, v in local.as_dict().items() if k != "participants"}
        for k, v in counts.items():
            setattr(stats, k, getattr(stats, k) + v)
        stats.participants[pdir.name] = counts


def load(root: str | Path, stats: MatchStats | None = None) -> Iterator[RawSample]:
    """Every matched frame of every participant of the dataset at ``root`` (folder or .zip)."""
    root = Path(root)
    tmp = None
    try:
        if root.is_file() and zipfile.is_zipfile(root):
            tmp = Path(tempfile.mkdtemp(prefix="wet-recordings-"))
            with zipfile.ZipFile(root) as zf:
                for name in zf.namelist():
                    if name.startswith("/") or ".." in Path(name).parts:
                        raise ValueError(f"{root}: unsafe path {name!r} in the zip")
                zf.extractall(tmp)
            root = tmp
        meta_path = root / "dataset.json"
        if not meta_path.is_file():
            raise FileNotFoundError(f"webeyetrack-recordings: no dataset.json in {root}")
        meta = json.loads(meta_path.read_text())
        if meta.get("layout") != DATASET or meta.get("version") != LAYOUT_VERSION:
            raise ValueError(f"{meta_path}: layout {meta.get('layout')!r} version {meta.get('version')!r}, "
                             f"this reader knows {DATASET!r} version {LAYOUT_VERSION}")
        names = [p["participant"] for p in meta.get("participants", [])]
        if not names:
            raise ValueError(f"{meta_path}: the dataset has no participants")
        for name in names:
            if "/" in name or name.startswith("."):
                raise ValueError(f"{meta_path}: bad participant name {name!r}")
            yield from load_participant(root / name, stats)
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)


class SequentialFrames:
    """Reads video frames by decoded index, decoding forward (seeking a WebM from MediaRecorder,
    which has no cues, is not frame-exact in OpenCV); going backwards reopens the video."""

    def __init__(self):
        self.path: Path | None = None
        self.cap = None
        self.next = 0

    def __call__(self, sample: RawSample) -> np.ndarray:
        import cv2

        if sample.video_path is None or sample.video_frame is None:
            raise ValueError(f"{sample.subject}/{sample.frame_id}: no video frame")
        if self.cap is None or self.path != sample.video_path or sample.video_frame < self.next:
            self.close()
            self.cap, self.path, self.next = cv2.VideoCapture(str(sample.video_path)), sample.video_path, 0
        while self.next < sample.video_frame:
            if not self.cap.grab():
                raise ValueError(f"{sample.video_path}: frame {sample.video_frame} is past the end")
            self.next += 1
        ok, img = self.cap.read()
        self.next += 1
        if not ok:
            raise ValueError(f"cannot read frame {sample.video_frame} of {sample.video_path}")
        return cv2.cvtColor(img, cv2.COLOR_BGR2RGB)

    def close(self) -> None:
        if self.cap is not None:
            self.cap.release()
        self.cap = None
