"""Database models (SQLAlchemy 2 declarative). Wire formats live in ``schemas.py``, not here.

Units: times in ms on the participant's clock (``performance.now()`` from the session start), gaze
in normalised screen coordinates ([-0.5, 0.5]^2, (0, 0) = screen centre, +x right, +y down), screen
sizes in px and cm. Secrets (researcher and participant tokens) are stored only as SHA-256 hashes.
"""

from __future__ import annotations

import datetime as dt
from typing import Any

from sqlalchemy import (
    JSON,
    BigInteger,
    Boolean,
    DateTime,
    Float,
    ForeignKey,
    Index,
    Integer,
    String,
    Text,
    UniqueConstraint,
)
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column, relationship

#: 64-bit primary keys on PostgreSQL; SQLite only auto-increments an INTEGER PRIMARY KEY.
BigIntPK = BigInteger().with_variant(Integer(), "sqlite")


def utcnow() -> dt.datetime:
    return dt.datetime.now(dt.UTC)


class Base(DeclarativeBase):
    type_annotation_map = {dict[str, Any]: JSON, list[Any]: JSON}


class Researcher(Base):
    __tablename__ = "researchers"
    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    name: Mapped[str] = mapped_column(String(100), unique=True)
    token_hash: Mapped[str] = mapped_column(String(64), unique=True, index=True)
    active: Mapped[bool] = mapped_column(Boolean, default=True)
    created_at: Mapped[dt.datetime] = mapped_column(DateTime(timezone=True), default=utcnow)
    studies: Mapped[list[Study]] = relationship(back_populates="researcher")


class Study(Base):
    __tablename__ = "studies"
    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    researcher_id: Mapped[int] = mapped_column(ForeignKey("researchers.id", ondelete="CASCADE"), index=True)
    name: Mapped[str] = mapped_column(String(200))
    description: Mapped[str] = mapped_column(Text, default="")
    consent_text: Mapped[str] = mapped_column(Text, default="")
    #: screen settings: expected screen size, viewing distance (cm) ... see schemas.ScreenSettings
    screen: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)
    #: calibration settings: number of points, validation points ... see schemas.CalibrationSettings
    calibration: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)
    #: recruitment panels: URL parameters to record, completion/abort redirects (schemas.RecruitmentSettings)
    recruitment: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)
    #: dashboard exclusion thresholds (schemas.ExclusionSettings)
    exclusion: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)
    #: the consented webcam-recording mode (schemas.RecordingSettings); {} = the defaults (off)
    recording: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)
    created_at: Mapped[dt.datetime] = mapped_column(DateTime(timezone=True), default=utcnow)
    researcher: Mapped[Researcher] = relationship(back_populates="studies")
    stimuli: Mapped[list[Stimulus]] = relationship(
        back_populates="study", order_by="Stimulus.position", cascade="all, delete-orphan"
    )


class Stimulus(Base):
    __tablename__ = "stimuli"
    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    study_id: Mapped[int] = mapped_column(ForeignKey("studies.id", ondelete="CASCADE"), index=True)
    position: Mapped[int] = mapped_column(Integer, default=0)
    name: Mapped[str] = mapped_column(String(200))
    kind: Mapped[str] = mapped_column(String(10))  # "url" | "image"
    url: Mapped[str | None] = mapped_column(String(2000), nullable=True)
    #: file name under <data_dir>/stimuli for uploaded images (random, never the client's name)
    file_name: Mapped[str | None] = mapped_column(String(100), nullable=True)
    content_type: Mapped[str | None] = mapped_column(String(50), nullable=True)
    width_px: Mapped[int | None] = mapped_column(Integer, nullable=True)
    height_px: Mapped[int | None] = mapped_column(Integer, nullable=True)
    duration_ms: Mapped[int] = mapped_column(Integer, default=5000)
    study: Mapped[Study] = relationship(back_populates="stimuli")


class ParticipantLink(Base):
    __tablename__ = "participant_links"
    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    study_id: Mapped[int] = mapped_column(ForeignKey("studies.id", ondelete="CASCADE"), index=True)
    token_hash: Mapped[str] = mapped_column(String(64), unique=True, index=True)
    label: Mapped[str] = mapped_column(String(200), default="")
    max_sessions: Mapped[int] = mapped_column(Integer, default=1)
    sessions_started: Mapped[int] = mapped_column(Integer, default=0)
    revoked: Mapped[bool] = mapped_column(Boolean, default=False)
    created_at: Mapped[dt.datetime] = mapped_column(DateTime(timezone=True), default=utcnow)


class StudySession(Base):
    """One participant's run through a study (named so as not to clash with an ORM Session)."""

    __tablename__ = "sessions"
    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    study_id: Mapped[int] = mapped_column(ForeignKey("studies.id", ondelete="CASCADE"), index=True)
    link_id: Mapped[int | None] = mapped_column(ForeignKey("participant_links.id", ondelete="SET NULL"))
    token_hash: Mapped[str] = mapped_column(String(64), unique=True, index=True)
    status: Mapped[str] = mapped_column(String(20), default="started")  # started|completed|aborted
    device: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)
    screen: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)
    gaze_source: Mapped[str] = mapped_column(String(100), default="")
    calibration: Mapped[dict[str, Any] | None] = mapped_column(JSON, nullable=True)
    validation: Mapped[dict[str, Any] | None] = mapped_column(JSON, nullable=True)
    #: the recruitment-panel URL parameters the study records (e.g. PROLIFIC_PID), as sent
    url_params: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)
    started_at: Mapped[dt.datetime] = mapped_column(DateTime(timezone=True), default=utcnow)
    finished_at: Mapped[dt.datetime | None] = mapped_column(DateTime(timezone=True), nullable=True)


class Withdrawal(Base):
    """Audit of a deleted session (a participant withdrew): who deleted which session of which
    study, when and why, and how much was deleted. No foreign keys, so the record outlives the
    session; it holds none of the deleted data (no gaze, no panel ids)."""

    __tablename__ = "withdrawals"
    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    study_id: Mapped[int] = mapped_column(Integer, index=True)
    session_id: Mapped[int] = mapped_column(Integer)
    researcher_id: Mapped[int] = mapped_column(Integer)
    researcher_name: Mapped[str] = mapped_column(String(100))
    deleted_at: Mapped[dt.datetime] = mapped_column(DateTime(timezone=True), default=utcnow)
    reason: Mapped[str] = mapped_column(String(500), default="")
    session_started_at: Mapped[dt.datetime | None] = mapped_column(DateTime(timezone=True), nullable=True)
    n_samples: Mapped[int] = mapped_column(Integer, default=0)
    n_markers: Mapped[int] = mapped_column(Integer, default=0)
    n_fixations: Mapped[int] = mapped_column(Integer, default=0)


class IngestBatch(Base):
    """One acknowledged upload batch. The unique (session, seq) pair makes ingestion idempotent."""

    __tablename__ = "ingest_batches"
    __table_args__ = (UniqueConstraint("session_id", "seq", name="uq_batch_session_seq"),)
    id: Mapped[int] = mapped_column(BigIntPK, primary_key=True)
    session_id: Mapped[int] = mapped_column(ForeignKey("sessions.id", ondelete="CASCADE"))
    seq: Mapped[int] = mapped_column(Integer)
    payload_sha256: Mapped[str] = mapped_column(String(64))
    n_samples: Mapped[int] = mapped_column(Integer)
    n_markers: Mapped[int] = mapped_column(Integer)
    n_fixations: Mapped[int] = mapped_column(Integer, default=0, server_default="0")
    received_at: Mapped[dt.datetime] = mapped_column(DateTime(timezone=True), default=utcnow)


class GazeSample(Base):
    __tablename__ = "gaze_samples"
    __table_args__ = (
        UniqueConstraint("session_id", "seq", "idx", name="uq_sample_session_seq_idx"),
        Index("ix_gaze_samples_session_t", "session_id", "t_ms"),
    )
    id: Mapped[int] = mapped_column(BigIntPK, primary_key=True)
    session_id: Mapped[int] = mapped_column(ForeignKey("sessions.id", ondelete="CASCADE"))
    seq: Mapped[int] = mapped_column(Integer)  # batch sequence number
    idx: Mapped[int] = mapped_column(Integer)  # index within the batch
    t_ms: Mapped[float] = mapped_column(Float)
    x: Mapped[float | None] = mapped_column(Float, nullable=True)  # normalised, +x right
    y: Mapped[float | None] = mapped_column(Float, nullable=True)  # normalised, +y down
    state: Mapped[str] = mapped_column(String(16))  # ok|blink|noFace|uncalibrated (schemas.SampleState)
    fixation_id: Mapped[int | None] = mapped_column(Integer, nullable=True)
    confidence: Mapped[float | None] = mapped_column(Float, nullable=True)
    distance_cm: Mapped[float | None] = mapped_column(Float, nullable=True)  # eye-screen, cm
    #: head pose from the tracker: Euler angles (deg) and face origin (camera frame, cm)
    head_yaw_deg: Mapped[float | None] = mapped_column(Float, nullable=True)
    head_pitch_deg: Mapped[float | None] = mapped_column(Float, nullable=True)
    head_roll_deg: Mapped[float | None] = mapped_column(Float, nullable=True)
    head_x_cm: Mapped[float | None] = mapped_column(Float, nullable=True)
    head_y_cm: Mapped[float | None] = mapped_column(Float, nullable=True)
    head_z_cm: Mapped[float | None] = mapped_column(Float, nullable=True)


class Fixation(Base):
    """A fixation detected by the gaze source (uploaded in the batches with the samples)."""

    __tablename__ = "fixations"
    __table_args__ = (
        UniqueConstraint("session_id", "seq", "idx", name="uq_fixation_session_seq_idx"),
        Index("ix_fixations_session_t", "session_id", "onset_ms"),
    )
    id: Mapped[int] = mapped_column(BigIntPK, primary_key=True)
    session_id: Mapped[int] = mapped_column(ForeignKey("sessions.id", ondelete="CASCADE"))
    seq: Mapped[int] = mapped_column(Integer)
    idx: Mapped[int] = mapped_column(Integer)
    fixation_id: Mapped[int] = mapped_column(Integer)
    onset_ms: Mapped[float] = mapped_column(Float)
    duration_ms: Mapped[float] = mapped_column(Float)
    x: Mapped[float] = mapped_column(Float)  # centroid, normalised
    y: Mapped[float] = mapped_column(Float)
    n_samples: Mapped[int] = mapped_column(Integer, default=0)


class Marker(Base):
    __tablename__ = "markers"
    __table_args__ = (
        UniqueConstraint("session_id", "seq", "idx", name="uq_marker_session_seq_idx"),
        Index("ix_markers_session_t", "session_id", "t_ms"),
    )
    id: Mapped[int] = mapped_column(BigIntPK, primary_key=True)
    session_id: Mapped[int] = mapped_column(ForeignKey("sessions.id", ondelete="CASCADE"))
    seq: Mapped[int] = mapped_column(Integer)
    idx: Mapped[int] = mapped_column(Integer)
    t_ms: Mapped[float] = mapped_column(Float)
    kind: Mapped[str] = mapped_column(String(30))  # stimulus_onset|stimulus_offset|custom|...
    stimulus_id: Mapped[int | None] = mapped_column(Integer, nullable=True)
    label: Mapped[str] = mapped_column(String(200), default="")


class RateLimit(Base):
    """Rate-limit state shared by every server process (generic cell rate algorithm): a request of
    ``key`` is allowed while its theoretical arrival time ``tat`` is at most one burst ahead of now."""

    __tablename__ = "rate_limits"
    key: Mapped[str] = mapped_column(String(100), primary_key=True)  # "<limit>:<session hash or client IP>"
    tat: Mapped[float] = mapped_column(Float)  # Unix time, s


class Recording(Base):
    """One consented webcam recording of a session (issue #16). The video lives on disk under
    ``<data_dir>/recordings/<study_id>/<session_id>/<uid>/`` (one file per chunk, see
    ``server/recordings.py``), never in the database; this row says which chunks are stored."""

    __tablename__ = "recordings"
    __table_args__ = (UniqueConstraint("session_id", "uid", name="uq_recording_session_uid"),)
    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    study_id: Mapped[int] = mapped_column(ForeignKey("studies.id", ondelete="CASCADE"), index=True)
    session_id: Mapped[int] = mapped_column(ForeignKey("sessions.id", ondelete="CASCADE"), index=True)
    uid: Mapped[str] = mapped_column(String(64))  # the client's id (schemas.RecordingUid): a directory name
    state: Mapped[str] = mapped_column(String(16), default="uploading")  # uploading|complete
    bytes: Mapped[int] = mapped_column(BigInteger, default=0)  # of the stored chunks
    n_chunks: Mapped[int] = mapped_column(Integer, default=0)  # stored chunks
    mime_type: Mapped[str] = mapped_column(String(100))
    #: {text, text_sha256, accepted, accepted_at_ms}: the exact text the participant accepted
    consent: Mapped[dict[str, Any]] = mapped_column(JSON)
    screen: Mapped[dict[str, Any]] = mapped_column(JSON)  # schemas.RecordingScreen
    device: Mapped[dict[str, Any]] = mapped_column(JSON)  # schemas.RecordingDevice
    sha256: Mapped[str | None] = mapped_column(String(64), nullable=True)  # of the whole video, once complete
    n_frames: Mapped[int | None] = mapped_column(Integer, nullable=True)  # timeline frames, once complete
    #: the timeline (schemas.RecordingTimeline) is a JSON file in the recording's directory
    timeline_file: Mapped[str | None] = mapped_column(String(100), nullable=True)
    created_at: Mapped[dt.datetime] = mapped_column(DateTime(timezone=True), default=utcnow, index=True)
    completed_at: Mapped[dt.datetime | None] = mapped_column(DateTime(timezone=True), nullable=True)


class RecordingChunk(Base):
    """One stored chunk. The unique (recording, index) pair makes chunk upload exactly-once; the
    file is named by index and content hash, so concurrent retries never overwrite each other."""

    __tablename__ = "recording_chunks"
    __table_args__ = (UniqueConstraint("recording_id", "index", name="uq_chunk_recording_index"),)
    id: Mapped[int] = mapped_column(BigIntPK, primary_key=True)
    recording_id: Mapped[int] = mapped_column(ForeignKey("recordings.id", ondelete="CASCADE"))
    index: Mapped[int] = mapped_column(Integer)
    sha256: Mapped[str] = mapped_column(String(64))
    bytes: Mapped[int] = mapped_column(Integer)
    received_at: Mapped[dt.datetime] = mapped_column(DateTime(timezone=True), default=utcnow)


class RecordingDeletion(Base):
    """Audit of deleted recordings: a withdrawal (the session deleted), a deletion on request (only
    the recordings), or the retention period. No foreign keys, so the record outlives the data."""

    __tablename__ = "recording_deletions"
    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    study_id: Mapped[int] = mapped_column(Integer, index=True)
    session_id: Mapped[int] = mapped_column(Integer)
    cause: Mapped[str] = mapped_column(String(20))  # withdrawal|request|retention
    researcher_id: Mapped[int | None] = mapped_column(Integer, nullable=True)  # None: retention
    researcher_name: Mapped[str] = mapped_column(String(100), default="")
    deleted_at: Mapped[dt.datetime] = mapped_column(DateTime(timezone=True), default=utcnow)
    reason: Mapped[str] = mapped_column(String(500), default="")
    n_recordings: Mapped[int] = mapped_column(Integer, default=0)
    bytes: Mapped[int] = mapped_column(BigInteger, default=0)
