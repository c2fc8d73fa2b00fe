"""Consented webcam recordings on disk: chunk files, deletion, retention, and the dataset export.

Layout (``docs/study/recording.md``)::

    <data_dir>/recordings/<study_id>/<session_id>/<uid>/
        000000-<sha256>.chunk   one file per stored chunk, named by index and content hash
        timeline.json           the timeline sent with ``complete`` (schemas.RecordingTimeline)

The database (``models.Recording``, ``models.RecordingChunk``) says which chunks are stored; a file
without its row is an orphan (a write cut off by a crash, or a losing concurrent retry) and is
never read. Every file is written atomically (temporary file, fsync, rename, fsync of the
directory), so a ``kill -9`` never leaves a partial chunk under a chunk's name, and a row is only
committed after its file is durable.
"""

from __future__ import annotations

import csv
import datetime as dt
import hashlib
import io
import json
import logging
import os
import re
import secrets
import shutil
import zipfile
from collections.abc import Iterable, Iterator
from pathlib import Path

from sqlalchemy import delete, select
from webeyetrack.server import models, schemas

log = logging.getLogger("webeyetrack.server.recordings")

#: Version of the dataset layout written by :func:`write_dataset` (``dataset.json`` ``version``).
DATASET_LAYOUT = "webeyetrack-recordings"
DATASET_VERSION = 1
FRAME_COLUMNS = ("i", "media_time_ms", "task", "target_x", "target_y", "target_x_cm", "target_y_cm",
                 "instruction", "pred_state", "pred_x", "pred_y")
TIMELINE_FILE = "timeline.json"
_CHUNK = re.compile(r"^(\d{6})-([0-9a-f]{64})\.chunk$")
_COPY = 1 << 20


def recordings_root(data_dir: str | Path) -> Path:
    return Path(data_dir) / "recordings"


def recording_dir(root: Path, study_id: int, session_id: int, uid: str) -> Path:
    return root / str(int(study_id)) / str(int(session_id)) / uid


def chunk_file(index: int, sha256: str) -> str:
    return f"{index:06d}-{sha256}.chunk"


def settings_of(study: models.Study) -> schemas.RecordingSettings:
    """The study's recording settings (studies stored before they existed: the defaults, off)."""
    return schemas.RecordingSettings(**(study.recording or {}))


def consent_sha256(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def participant_name(session_id: int, k: int = 0) -> str:
    """The participant's directory in the dataset: ``sub-<session id>``; a session's second and
    later complete recordings get ``-r2``, ``-r3``, ... (creation order)."""
    return f"sub-{session_id}" if k == 0 else f"sub-{session_id}-r{k + 1}"


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def write_atomic(path: Path, parts: bytes | Iterable[bytes]) -> None:
    """Write ``parts`` to ``path`` so that the name holds either nothing or the whole content:
    a temporary file in the same directory, fsync, rename over the name, fsync the directory."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.parent / f".{path.name}.{secrets.token_hex(6)}.tmp"
    try:
        with open(tmp, "wb") as fh:
            for part in ([parts] if isinstance(parts, bytes | bytearray) else parts):
                fh.write(part)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    _fsync_dir(path.parent)


def stored_chunks(s, recording_id: int) -> list[models.RecordingChunk]:
    return list(s.execute(select(models.RecordingChunk).where(models.RecordingChunk.recording_id == recording_id)
                          .order_by(models.RecordingChunk.index)).scalars())


def read_video(directory: Path, chunks: list[models.RecordingChunk]) -> Iterator[bytes]:
    """The recording's bytes: its chunks in index order, in pieces of at most 1 MiB."""
    for c in chunks:
        with open(directory / chunk_file(c.index, c.sha256), "rb") as fh:
            while piece := fh.read(_COPY):
                yield piece


def remove_orphans(directory: Path, keep: set[str]) -> int:
    """Delete files in ``directory`` that are not in ``keep`` (temporary files of cut-off writes,
    chunk files of losing retries). Returns how many."""
    n = 0
    if directory.is_dir():
        for p in directory.iterdir():
            if p.is_file() and p.name not in keep:
                p.unlink(missing_ok=True)
                n += 1
    return n


def remove_dirs(root: Path, rows: Iterable[tuple[int, int, str]]) -> None:
    """Delete the directories of recordings (study id, session id, uid) and the session/study
    directories they leave empty."""
    for study_id, session_id, uid in rows:
        d = recording_dir(root, study_id, session_id, uid)
        shutil.rmtree(d, ignore_errors=True)
        for parent in (d.parent, d.parent.parent):
            try:
                parent.rmdir()  # only when empty
            except OSError:
                pass


def delete_session_recordings(s, session_id: int, cause: str, researcher=None,
                              reason: str = "") -> tuple[models.RecordingDeletion | None, list[tuple[int, int, str]]]:
    """Delete a session's recording rows (in the caller's transaction) and add the audit record.
    Returns (audit or None if there was nothing, the directories to remove after the commit)."""
    recs = list(s.execute(select(models.Recording).where(models.Recording.session_id == session_id)).scalars())
    if not recs:
        return None, []
    audit = models.RecordingDeletion(
        study_id=recs[0].study_id, session_id=session_id, cause=cause,
        researcher_id=researcher.id if researcher else None, researcher_name=researcher.name if researcher else "",
        reason=reason.strip(), n_recordings=len(recs), bytes=sum(r.bytes for r in recs), deleted_at=models.utcnow())
    s.add(audit)
    ids = [r.id for r in recs]
    s.execute(delete(models.RecordingChunk).where(models.RecordingChunk.recording_id.in_(ids)))
    s.execute(delete(models.Recording).where(models.Recording.id.in_(ids)))
    return audit, [(r.study_id, r.session_id, r.uid) for r in recs]


def _aware(t: dt.datetime) -> dt.datetime:
    return t if t.tzinfo else t.replace(tzinfo=dt.UTC)  # SQLite returns naive UTC


def purge_expired(db, data_dir: str | Path, now: dt.datetime | None = None, dry_run: bool = False) -> dict:
    """Delete every recording older than its study's ``retention_days`` (audited, cause
    ``retention``), and recording directories that have no row any more (left by a crash between
    a deletion's commit and its file removal). Returns what was (or would be) deleted."""
    now = now or models.utcnow()
    root = recordings_root(data_dir)
    with db.read() as s:
        days = {sid: settings_of(st).retention_days for sid, st in
                ((st.id, st) for st in s.execute(select(models.Study)).scalars())}
        rows = s.execute(select(models.Recording.id, models.Recording.study_id, models.Recording.session_id,
                                models.Recording.created_at)).all()
    expired = {}
    for rid, study_id, session_id, created in rows:
        if _aware(created) < now - dt.timedelta(days=days.get(study_id, 30)):
            expired.setdefault(session_id, []).append(rid)
    out = {"sessions": len(expired), "recordings": sum(len(v) for v in expired.values()), "bytes": 0,
           "orphan_dirs": 0}
    dirs: list[tuple[int, int, str]] = []
    if not dry_run:
        for session_id, ids in expired.items():
            with db.write() as s:
                recs = list(s.execute(select(models.Recording).where(models.Recording.id.in_(ids))).scalars())
                if not recs:
                    continue
                out["bytes"] += sum(r.bytes for r in recs)
                s.add(models.RecordingDeletion(
                    study_id=recs[0].study_id, session_id=session_id, cause="retention",
                    reason=f"older than {days.get(recs[0].study_id, 30)} days", n_recordings=len(recs),
                    bytes=sum(r.bytes for r in recs), deleted_at=models.utcnow()))
                s.execute(delete(models.RecordingChunk).where(models.RecordingChunk.recording_id.in_(ids)))
                s.execute(delete(models.Recording).where(models.Recording.id.in_(ids)))
                dirs += [(r.study_id, r.session_id, r.uid) for r in recs]
        remove_dirs(root, dirs)
    # orphan directories: no row holds them (checked after the deletions, against a fresh read)
    if root.is_dir():
        with db.read() as s:
            live = {(str(a), str(b), c) for a, b, c in s.execute(
                select(models.Recording.study_id, models.Recording.session_id, models.Recording.uid)).all()}
        orphans = [(d.parent.parent.name, d.parent.name, d.name) for d in root.glob("*/*/*")
                   if d.is_dir() and (d.parent.parent.name, d.parent.name, d.name) not in live
                   and d.parent.parent.name.isdigit() and d.parent.name.isdigit()]
        out["orphan_dirs"] = len(orphans)
        if not dry_run:
            remove_dirs(root, [(int(a), int(b), c) for a, b, c in orphans])
    if out["recordings"] or out["orphan_dirs"]:
        log.info("recording retention: %s", out)
    return out


# ---------------------------------------------------------------- dataset export


def frames_csv(timeline: dict, screen: dict) -> str:
    """``frames.csv`` of one recording: one row per timeline frame. Targets normalised ([-0.5,
    0.5]^2, +x right, +y down) and in cm from the screen centre (+x right, +y down)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(FRAME_COLUMNS)
    wcm, hcm = float(screen["width_cm"]), float(screen["height_cm"])
    for f in timeline.get("frames", []):
        t, p = f.get("target"), f.get("prediction")
        w.writerow([
            f["i"], repr(float(f["media_time_ms"])), f.get("task") or "",
            *(("", "", "", "") if t is None else (repr(float(t[0])), repr(float(t[1])), repr(float(t[0]) * wcm),
                                                  repr(float(t[1]) * hcm))),
            f.get("instruction") or "",
            *(("", "", "") if p is None else (p["state"], "" if p.get("x") is None else repr(float(p["x"])),
                                              "" if p.get("y") is None else repr(float(p["y"])))),
        ])
    return buf.getvalue()


def events_csv(timeline: dict) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(("t_ms", "kind", "label"))
    for e in timeline.get("events", []):
        w.writerow([repr(float(e["t_ms"])), e["kind"], e.get("label", "")])
    return buf.getvalue()


def dataset_entries(s, study_id: int) -> list[tuple[str, models.Recording]]:
    """The complete recordings of the study's sessions (withdrawn sessions are deleted, so they are
    not here), each with its participant directory name."""
    recs = list(s.execute(select(models.Recording).where(models.Recording.study_id == study_id,
                                                          models.Recording.state == "complete")
                          .order_by(models.Recording.session_id, models.Recording.id)).scalars())
    out, seen = [], {}
    for r in recs:
        k = seen.get(r.session_id, 0)
        seen[r.session_id] = k + 1
        out.append((participant_name(r.session_id, k), r))
    return out


def write_dataset(zf: zipfile.ZipFile, root: Path, study: models.Study, entries: list[tuple[str, models.Recording]],
                  chunks: dict[int, list[models.RecordingChunk]]) -> dict:
    """Write the dataset (layout version 1, ``docs/study/recording.md``) into ``zf``; returns
    ``dataset.json``'s content."""
    participants = []
    for name, r in entries:
        d = recording_dir(root, r.study_id, r.session_id, r.uid)
        timeline = json.loads((d / (r.timeline_file or TIMELINE_FILE)).read_text())
        with zf.open(zipfile.ZipInfo(f"{name}/video.webm", _zip_time()), "w", force_zip64=True) as fh:
            digest = hashlib.sha256()
            for piece in read_video(d, chunks[r.id]):
                digest.update(piece)
                fh.write(piece)
        if digest.hexdigest() != r.sha256:  # the files changed under us: never export a wrong video
            raise OSError(f"recording {r.uid}: stored chunks no longer match the completed sha256")
        _text(zf, f"{name}/frames.csv", frames_csv(timeline, r.screen))
        _text(zf, f"{name}/events.csv", events_csv(timeline))
        _text(zf, f"{name}/screen.json", json.dumps(r.screen, indent=2))
        _text(zf, f"{name}/device.json", json.dumps({**r.device, "mime_type": r.mime_type}, indent=2))
        _text(zf, f"{name}/consent.json", json.dumps({
            "text": r.consent["text"], "text_sha256": r.consent["text_sha256"], "accepted": r.consent["accepted"],
            "accepted_at_ms": r.consent["accepted_at_ms"],
            "recording_started_at": _aware(r.created_at).isoformat()}, indent=2))
        participants.append({"participant": name, "session_id": r.session_id, "uid": r.uid, "bytes": r.bytes,
                             "sha256": r.sha256, "frames": r.n_frames, "mime_type": r.mime_type,
                             "created_at": _aware(r.created_at).isoformat(),
                             "completed_at": _aware(r.completed_at).isoformat() if r.completed_at else None})
    meta = {"layout": DATASET_LAYOUT, "version": DATASET_VERSION, "study": {"id": study.id, "name": study.name},
            "exported_at": models.utcnow().isoformat(), "frame_columns": list(FRAME_COLUMNS),
            "participants": participants}
    _text(zf, "dataset.json", json.dumps(meta, indent=2))
    return meta


def _zip_time() -> tuple[int, int, int, int, int, int]:
    return dt.datetime.now(dt.UTC).timetuple()[:6]


def _text(zf: zipfile.ZipFile, name: str, text: str) -> None:
    info = zipfile.ZipInfo(name, _zip_time())
    info.compress_type = zipfile.ZIP_DEFLATED
    zf.writestr(info, text)
