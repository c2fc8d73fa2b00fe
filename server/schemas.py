"""Wire schemas (Pydantic). Inputs are strict: unknown fields are rejected, types are not coerced
(``"1"`` is not a number, ``true`` is not 1.0; an integer is accepted where a float is expected),
floats must be finite, strings and lists have size limits. Database models live in ``models.py``.

Units: gaze ``x``/``y`` normalised screen coordinates (screen centre (0, 0), +x right, +y down,
on-screen range [-0.5, 0.5]; up to +-2 is accepted for gaze just off the screen); ``t_ms``
milliseconds on the participant's clock since the session started; screen sizes px and cm.
"""

from __future__ import annotations

import datetime as dt
import re
from typing import Annotated, Literal
from urllib.parse import quote

from pydantic import AnyHttpUrl, BaseModel, ConfigDict, Field, field_validator, model_validator

MAX_SAMPLES_PER_BATCH = 1000
MAX_MARKERS_PER_BATCH = 200
MAX_FIXATIONS_PER_BATCH = 200
MAX_VALIDATION_POINTS = 25
MAX_SAMPLES_PER_POINT = 600

Norm = Annotated[float, Field(ge=-2.0, le=2.0, description="normalised screen coordinate")]
TimeMs = Annotated[float, Field(ge=0.0, le=1e9, description="ms since the session started")]
ShortText = Annotated[str, Field(max_length=200)]

#: The one sample-state vocabulary, from the tracker (``GazeSample.state``, JS and Python) through
#: the wire and the database to every export: ``ok`` (gaze valid), ``blink`` (eyes closed),
#: ``noFace`` (no measurable face: the geometry's ``no_face`` or ``too_small``), ``uncalibrated``
#: (a face, but no personalised gaze yet). Equal to ``webeyetrack.tracker.GAZE_STATES`` (tested).
SampleState = Literal["ok", "blink", "noFace", "uncalibrated"]
#: Names the wire used before (still accepted on input, stored under the new name).
LEGACY_STATES = {"open": "ok", "closed": "blink", "lost": "noFace"}


def _state_in(v):
    return LEGACY_STATES.get(v, v) if isinstance(v, str) else v


class StrictModel(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False, str_strip_whitespace=True)


# ---------------------------------------------------------------- study configuration


class ScreenSettings(StrictModel):
    """What the study expects of the participant's screen and seating."""

    min_width_px: int = Field(default=1024, ge=320, le=16384)
    min_height_px: int = Field(default=600, ge=240, le=16384)
    viewing_distance_cm: float = Field(default=60.0, gt=10, le=300, description="assumed if not measured")
    require_fullscreen: bool = True
    measure_screen_size: bool = Field(
        default=True, description="ask the participant to match a bank card on screen (gives the size in cm)")


class CalibrationSettings(StrictModel):
    """Calibration and validation targets, in normalised screen coordinates."""

    n_calibration_points: Literal[5, 9, 13] = 9
    n_validation_points: Literal[4, 5, 9] = 5
    point_duration_ms: int = Field(default=1500, ge=300, le=10000)
    max_accuracy_deg: float = Field(default=5.0, gt=0, le=30, description="re-calibrate above this")


class ExclusionSettings(StrictModel):
    """Quality thresholds of the study dashboard: a session breaking any of them is flagged
    excluded (and left out of the pooled heatmaps). ``null`` turns a threshold off."""

    max_accuracy_deg: float | None = Field(default=4.0, gt=0, le=30, description="validation accuracy, deg")
    max_precision_deg: float | None = Field(default=None, gt=0, le=30, description="validation RMS-S2S, deg")
    max_data_loss_pct: float | None = Field(default=30.0, ge=0, le=100, description="% of samples without gaze")
    min_sampling_rate_hz: float | None = Field(default=5.0, ge=0, le=1000, description="valid samples per second")
    require_validation: bool = Field(default=True, description="exclude sessions without a validation result")
    require_completed: bool = Field(default=False, description="exclude sessions not finished as completed")


#: URL query parameters that recruitment panels append to a study link: Prolific, MTurk, SONA
#: (SONA's name is whatever the researcher writes in the study URL, ``survey_code=%SURVEY_CODE%``
#: by convention; ``id`` is also common).
PANEL_URL_PARAMS = {
    "prolific": ["PROLIFIC_PID", "STUDY_ID", "SESSION_ID"],
    "mturk": ["workerId", "assignmentId", "hitId"],
    "sona": ["survey_code", "id"],
}
ParamName = Annotated[str, Field(pattern=r"^[A-Za-z][A-Za-z0-9_.\-]{0,63}$")]
ParamValue = Annotated[str, Field(max_length=200)]
RedirectTemplate = Annotated[str, Field(
    max_length=2000, pattern=r"^https?://[^\s]+$",
    description="http(s) URL; {NAME} is replaced by the URL parameter NAME captured for the session (URL-encoded)")]
_PLACEHOLDER = re.compile(r"\{([A-Za-z][A-Za-z0-9_.\-]{0,63})\}")


def fill_redirect(template: str | None, params: dict[str, str]) -> str | None:
    """``template`` with each ``{NAME}`` replaced by the URL-encoded captured parameter (empty if absent)."""
    if not template:
        return None
    return _PLACEHOLDER.sub(lambda m: quote(params.get(m.group(1), ""), safe=""), template)


class RecruitmentSettings(StrictModel):
    """Recruitment panels: which URL parameters of the participant link to record with the session
    (nothing else in the URL is kept), and where to send the participant at the end."""

    url_params: list[ParamName] = Field(
        default_factory=lambda: [p for ps in PANEL_URL_PARAMS.values() for p in ps], max_length=20,
        description="query parameter names to record (default: Prolific, MTurk and SONA's)")
    completion_url: RedirectTemplate | None = Field(
        default=None, description="where a completed session goes, e.g. https://app.prolific.com/submissions/complete?cc=CODE")
    abort_url: RedirectTemplate | None = Field(default=None, description="where a participant who leaves early goes")

    @model_validator(mode="after")
    def _placeholders_are_params(self):
        for url in (self.completion_url, self.abort_url):
            unknown = set(_PLACEHOLDER.findall(url or "")) - set(self.url_params)
            if unknown:
                raise ValueError(f"redirect URL names parameters that are not recorded: {sorted(unknown)}")
        return self


#: The dot tasks of the recording mode (issue #16): a calibration-style grid, smooth pursuit, and
#: dots after asked head movements (lean in, lean back, move left/right).
RecordingTask = Literal["grid", "pursuit", "head"]
#: A recording's client-chosen id (a uuid or similar): also a directory name on the server.
RecordingUid = Annotated[str, Field(pattern=r"^[A-Za-z0-9_-]{8,64}$")]
Sha256Hex = Annotated[str, Field(pattern=r"^[0-9a-fA-F]{64}$", description="SHA-256, hex")]


class RecordingSettings(StrictModel):
    """The consented webcam-recording mode (docs/study/recording.md). Off by default; when on, the
    participant page shows ``consent_text`` before the camera starts, and video leaves the device
    only after the participant accepts exactly that text."""

    enabled: bool = False
    consent_text: str = Field(default="", max_length=50_000, description="shown before recording; required when enabled")
    retention_days: int = Field(default=30, ge=1, le=3650, description="recordings older than this are deleted")
    max_bytes_per_study: int = Field(default=2_000_000_000, ge=1, le=10**13,
                                     description="all of the study's recordings together, bytes")
    tasks: list[RecordingTask] = Field(default_factory=lambda: ["grid", "pursuit", "head"], min_length=1,
                                       max_length=3)

    @model_validator(mode="after")
    def _consent_when_enabled(self):
        if self.enabled and not self.consent_text:
            raise ValueError("recording.enabled needs a recording.consent_text (shown before the camera starts)")
        if len(set(self.tasks)) != len(self.tasks):
            raise ValueError("recording.tasks lists a task twice")
        return self


class StudyCreate(StrictModel):
    name: str = Field(min_length=1, max_length=200)
    description: str = Field(default="", max_length=10_000)
    consent_text: str = Field(default="", max_length=50_000)
    screen: ScreenSettings = Field(default_factory=ScreenSettings)
    calibration: CalibrationSettings = Field(default_factory=CalibrationSettings)
    recruitment: RecruitmentSettings = Field(default_factory=RecruitmentSettings)
    exclusion: ExclusionSettings = Field(default_factory=ExclusionSettings)
    recording: RecordingSettings = Field(default_factory=RecordingSettings)


class StudyUpdate(StrictModel):
    name: str | None = Field(default=None, min_length=1, max_length=200)
    description: str | None = Field(default=None, max_length=10_000)
    consent_text: str | None = Field(default=None, max_length=50_000)
    screen: ScreenSettings | None = None
    calibration: CalibrationSettings | None = None
    recruitment: RecruitmentSettings | None = None
    exclusion: ExclusionSettings | None = None
    recording: RecordingSettings | None = None


class StimulusOut(BaseModel):
    id: int
    position: int
    name: str
    kind: Literal["url", "image"]
    url: str | None
    width_px: int | None
    height_px: int | None
    duration_ms: int
    content_type: str | None = None


class StudyOut(BaseModel):
    id: int
    name: str
    description: str
    consent_text: str
    screen: ScreenSettings
    calibration: CalibrationSettings
    recruitment: RecruitmentSettings
    exclusion: ExclusionSettings
    recording: RecordingSettings = Field(default_factory=RecordingSettings)
    created_at: dt.datetime
    stimuli: list[StimulusOut]
    n_sessions: int = 0


class StimulusUrlCreate(StrictModel):
    name: str = Field(min_length=1, max_length=200)
    url: AnyHttpUrl
    duration_ms: int = Field(default=5000, ge=100, le=600_000)


class LinkCreate(StrictModel):
    count: int = Field(default=1, ge=1, le=1000, description="how many links to create")
    max_sessions: int = Field(default=1, ge=1, le=100_000, description="sessions one link may start")
    label: str = Field(default="", max_length=200)


class LinkCreated(BaseModel):
    id: int
    token: str = Field(description="shown once; only its hash is stored")
    url: str = Field(description="participant URL; the token is in the #fragment, never sent in requests")
    max_sessions: int
    label: str


class LinkOut(BaseModel):
    id: int
    label: str
    max_sessions: int
    sessions_started: int
    revoked: bool
    created_at: dt.datetime


class ResearcherOut(BaseModel):
    id: int
    name: str
    created_at: dt.datetime


# ---------------------------------------------------------------- participant side


class LinkToken(StrictModel):
    link_token: str = Field(min_length=16, max_length=100)


class PublicRecording(BaseModel):
    """The recording mode as the participant page sees it (no limits)."""

    enabled: bool = False
    consent_text: str = ""
    tasks: list[RecordingTask] = Field(default_factory=list)


class PublicStudy(BaseModel):
    """What a participant link reveals before consent: nothing but the study's own texts."""

    name: str
    description: str
    consent_text: str
    screen: ScreenSettings
    calibration: CalibrationSettings
    url_params: list[str] = Field(default_factory=list, description="URL parameters the page sends at session start")
    recording: PublicRecording = Field(default_factory=PublicRecording)
    isolated_page: bool = Field(
        default=False,
        description="the participant page may reload itself cross-origin isolated (/study/?isolate=1, so "
                    "that the tracker runs wasm threads): the server isolates pages (cross_origin_isolation "
                    "'auto' or 'on') and every stimulus of the study is served by this server",
    )


class DeviceInfo(StrictModel):
    user_agent: str = Field(default="", max_length=500)
    platform: str = Field(default="", max_length=100)
    language: str = Field(default="", max_length=50)
    hardware_concurrency: int | None = Field(default=None, ge=0, le=1024)
    device_pixel_ratio: float | None = Field(default=None, gt=0, le=16)
    camera_label: str = Field(default="", max_length=200, description="camera name only, never an image")
    camera_width_px: int | None = Field(default=None, ge=0, le=16384)
    camera_height_px: int | None = Field(default=None, ge=0, le=16384)
    cross_origin_isolated: bool | None = Field(
        default=None, description="the page was cross-origin isolated (the tracker could run wasm threads)")


class ScreenInfo(StrictModel):
    width_px: int = Field(ge=1, le=16384, description="CSS px of the stimulus area (window)")
    height_px: int = Field(ge=1, le=16384)
    width_cm: float | None = Field(default=None, gt=0, le=500, description="physical size if known")
    height_cm: float | None = Field(default=None, gt=0, le=500)
    viewing_distance_cm: float | None = Field(default=None, gt=10, le=300)


class SessionCreate(StrictModel):
    link_token: str = Field(min_length=16, max_length=100)
    consent: Literal[True] = Field(description="the participant agreed to the consent text")
    device: DeviceInfo = Field(default_factory=DeviceInfo)
    screen: ScreenInfo
    gaze_source: str = Field(default="", max_length=100, description="name/version of the gaze source")
    url_params: dict[ParamName, ParamValue] = Field(
        default_factory=dict, max_length=30,
        description="query parameters of the page's URL; only those the study records are kept")


class SessionCreated(BaseModel):
    session_token: str = Field(description="bearer token for this session's uploads; shown once")
    study: PublicStudy
    stimuli: list[StimulusOut]
    completion_url: str | None = Field(default=None, description="go here after a completed session")
    abort_url: str | None = Field(default=None, description="go here when the participant leaves early")


class CalibrationPoint(StrictModel):
    target_x: Norm
    target_y: Norm
    n_samples: int = Field(ge=0, le=100_000)


class CalibrationResult(StrictModel):
    points: list[CalibrationPoint] = Field(max_length=50)
    duration_ms: float | None = Field(default=None, ge=0, le=3_600_000)


class ValidationSample(StrictModel):
    """A sample recorded while a validation target was shown; only ``ok`` samples with x and y
    count for accuracy and precision, the others count as data loss."""

    t_ms: TimeMs
    x: Norm | None = None
    y: Norm | None = None
    state: SampleState = "ok"
    distance_cm: float | None = Field(default=None, gt=0, le=300, description="eye to screen, cm")

    _legacy_state = field_validator("state", mode="before")(_state_in)


class ValidationPoint(StrictModel):
    target_x: Norm
    target_y: Norm
    samples: list[ValidationSample] = Field(max_length=MAX_SAMPLES_PER_POINT)


class ValidationResult(StrictModel):
    """Raw gaze while the participant looked at each validation target; the server computes the
    accuracy and precision from it (it does not trust a client's summary)."""

    points: list[ValidationPoint] = Field(min_length=1, max_length=MAX_VALIDATION_POINTS)
    viewing_distance_cm: float | None = Field(default=None, gt=10, le=300)


Deg = Annotated[float, Field(ge=-180.0, le=180.0, description="degrees")]
CamCm = Annotated[float, Field(ge=-1000.0, le=1000.0, description="cm, camera frame")]


class GazeSampleIn(StrictModel):
    """One gaze sample. ``state`` is the tracker's (``ok``, ``blink``, ``noFace``, ``uncalibrated``;
    the old names ``open``, ``closed``, ``lost`` are accepted and stored as ``ok``, ``blink``,
    ``noFace``). Head pose: the tracker's Euler angles (R = Ry(yaw) Rx(pitch) Rz(roll), degrees) and
    face origin (midpoint of the eyes, camera frame: x right, y down, z forward, cm)."""

    t_ms: TimeMs
    x: Norm | None = None
    y: Norm | None = None
    state: SampleState = "ok"
    fixation_id: int | None = Field(default=None, ge=0, le=2**31 - 1)
    confidence: float | None = Field(default=None, ge=0, le=1)
    distance_cm: float | None = Field(default=None, gt=0, le=300, description="eye to screen, cm")
    head_yaw_deg: Deg | None = None
    head_pitch_deg: Deg | None = None
    head_roll_deg: Deg | None = None
    head_x_cm: CamCm | None = None
    head_y_cm: CamCm | None = None
    head_z_cm: CamCm | None = None

    _legacy_state = field_validator("state", mode="before")(_state_in)


class FixationIn(StrictModel):
    """A fixation the gaze source detected (the tracker's I-VT 'end' event)."""

    fixation_id: int = Field(ge=0, le=2**31 - 1)
    onset_ms: TimeMs
    duration_ms: float = Field(ge=0, le=3_600_000)
    x: Norm = Field(description="centroid, normalised")
    y: Norm
    n_samples: int = Field(default=0, ge=0, le=1_000_000)


class MarkerIn(StrictModel):
    t_ms: TimeMs
    kind: Literal[
        "stimulus_onset", "stimulus_offset", "calibration_start", "calibration_end",
        "validation_start", "validation_end", "custom",
    ]
    stimulus_id: int | None = Field(default=None, ge=0, le=2**31 - 1)
    label: str = Field(default="", max_length=200)


class BatchIn(StrictModel):
    seq: int = Field(ge=0, le=10_000_000, description="per-session sequence number, from 0")
    samples: list[GazeSampleIn] = Field(default_factory=list, max_length=MAX_SAMPLES_PER_BATCH)
    markers: list[MarkerIn] = Field(default_factory=list, max_length=MAX_MARKERS_PER_BATCH)
    fixations: list[FixationIn] = Field(default_factory=list, max_length=MAX_FIXATIONS_PER_BATCH)


class BatchAck(BaseModel):
    seq: int
    duplicate: bool = Field(description="true when this batch had been stored before (a retry)")
    stored_samples: int
    stored_markers: int


class SessionFinish(StrictModel):
    status: Literal["completed", "aborted"] = "completed"


class PointError(BaseModel):
    target_x: float
    target_y: float
    mean_x: float | None
    mean_y: float | None
    n_samples: int
    n_valid: int = Field(description="samples with state ok and a gaze point")
    data_loss_pct: float
    accuracy_cm: float | None
    accuracy_deg: float | None
    precision_rms_s2s_deg: float | None
    precision_sd_deg: float | None


class ValidationSummary(BaseModel):
    accuracy_deg: float | None
    accuracy_cm: float | None
    precision_rms_s2s_deg: float | None
    precision_rms_s2s_cm: float | None
    precision_sd_deg: float | None
    precision_sd_cm: float | None
    data_loss_pct: float = Field(description="% of validation samples without a valid gaze point")
    viewing_distance_cm: float
    screen_width_cm: float
    screen_height_cm: float
    screen_size_assumed: bool
    points: list[PointError]


# ---------------------------------------------------------------- recordings (participant side)

MAX_TIMELINE_FRAMES = 200_000  # ~1.9 h at 30 frames/s
MAX_TIMELINE_EVENTS = 10_000


class RecordingConsentIn(StrictModel):
    """The participant's answer to the study's recording consent text."""

    text_sha256: Sha256Hex = Field(description="SHA-256 (hex) of the UTF-8 recording consent text shown")
    accepted: bool
    accepted_at_ms: float = Field(ge=0, le=1e14, description="when it was accepted, ms (the page's clock)")


class RecordingScreen(StrictModel):
    """The screen as measured by the participant page: size in cm and CSS px, and where the camera
    is: relative to the screen's top-centre, cm, +x right, +y down (a webcam above the screen has
    y < 0)."""

    width_cm: float = Field(gt=0, le=500)
    height_cm: float = Field(gt=0, le=500)
    width_px: int = Field(ge=1, le=16384)
    height_px: int = Field(ge=1, le=16384)
    camera_offset_cm: list[Annotated[float, Field(ge=-500, le=500)]] = Field(
        min_length=2, max_length=2, description="[x, y] of the camera from the screen's top-centre, cm")


class RecordingDevice(StrictModel):
    user_agent: str = Field(default="", max_length=500)
    hardware_concurrency: int | None = Field(default=None, ge=0, le=1024)
    video_width: int | None = Field(default=None, ge=1, le=16384, description="recorded video, px")
    video_height: int | None = Field(default=None, ge=1, le=16384)
    frame_rate: float | None = Field(default=None, gt=0, le=1000, description="the camera track's, frames/s")


class RecordingCreate(StrictModel):
    uid: RecordingUid = Field(description="chosen by the client (a uuid): the same uid again resumes")
    consent: RecordingConsentIn
    mime_type: str = Field(max_length=100, pattern=r'^video/(webm|x-matroska|mp4)(;[ ]*codecs="?[A-Za-z0-9.,_-]+"?)?$',
                           description="MediaRecorder's mimeType, e.g. video/webm;codecs=vp8")
    screen: RecordingScreen
    device: RecordingDevice = Field(default_factory=RecordingDevice)


class RecordingState(BaseModel):
    """What the server holds of one recording: the chunk indices stored, their bytes, whether complete."""

    uid: str
    chunks: list[int]
    bytes: int
    complete: bool


class ChunkAck(BaseModel):
    uid: str
    index: int
    bytes: int
    duplicate: bool = Field(description="true when this chunk had been stored before (a retry)")


class GazePrediction(StrictModel):
    """The tracker's own GazeSample for a video frame (normalised screen coordinates)."""

    state: SampleState
    #: wider than ``Norm``: a model's answer far off the screen is still what it answered
    x: Annotated[float, Field(ge=-100.0, le=100.0)] | None = None
    y: Annotated[float, Field(ge=-100.0, le=100.0)] | None = None

    _legacy_state = field_validator("state", mode="before")(_state_in)


class TimelineFrame(StrictModel):
    """One displayed video frame: its index in the recording and its media time, and what the
    participant was shown while it was captured."""

    i: int = Field(ge=0, le=100_000_000, description="0-based index of the frame in the recording")
    media_time_ms: float = Field(ge=0, le=1e9, description="ms from the recording's first frame")
    task: RecordingTask | None = None
    target: list[Norm] | None = Field(default=None, min_length=2, max_length=2,
                                      description="[x, y] of the dot, normalised (+x right, +y down)")
    instruction: str | None = Field(default=None, max_length=50, description="e.g. lean_in")
    prediction: GazePrediction | None = None


class TimelineEvent(StrictModel):
    t_ms: float = Field(ge=0, le=1e9, description="ms from the recording's first frame")
    kind: str = Field(min_length=1, max_length=50)
    label: str = Field(default="", max_length=200)


class RecordingTimeline(StrictModel):
    frames: list[TimelineFrame] = Field(max_length=MAX_TIMELINE_FRAMES)
    events: list[TimelineEvent] = Field(default_factory=list, max_length=MAX_TIMELINE_EVENTS)

    @model_validator(mode="after")
    def _ordered(self):
        for a, b in zip(self.frames, self.frames[1:], strict=False):
            if b.i <= a.i:
                raise ValueError(f"timeline.frames: frame index {b.i} after {a.i} (indices must increase)")
            if b.media_time_ms < a.media_time_ms:
                raise ValueError(f"timeline.frames: frame {b.i} has media_time_ms before frame {a.i}'s")
        return self


class RecordingComplete(StrictModel):
    chunk_count: int = Field(ge=1, le=1_000_000, description="chunks 0..chunk_count-1 make the recording")
    sha256: Sha256Hex = Field(description="SHA-256 (hex) of the chunks concatenated in order")
    timeline: RecordingTimeline


class RecordingCompleted(BaseModel):
    uid: str
    complete: bool
    bytes: int
    frames: int


# ---------------------------------------------------------------- researcher views


class SessionOut(BaseModel):
    id: int
    study_id: int
    status: str
    device: dict
    screen: dict
    gaze_source: str
    started_at: dt.datetime
    finished_at: dt.datetime | None
    url_params: dict = Field(default_factory=dict, description="recruitment-panel URL parameters recorded")
    n_samples: int
    n_markers: int
    n_batches: int


class QualityReport(BaseModel):
    session_id: int
    n_samples: int
    n_valid_samples: int
    data_loss_pct: float | None = Field(description="% of samples without a gaze estimate")
    duration_s: float | None
    effective_sampling_rate_hz: float | None = Field(description="valid samples / recording time")
    median_interval_ms: float | None
    n_markers: int
    validation: ValidationSummary | None
    plots: dict[str, str] = Field(description="PNG plot URLs (need the same researcher token)")


class SessionQuality(BaseModel):
    """One row of the study dashboard."""

    id: int
    status: str
    started_at: dt.datetime
    finished_at: dt.datetime | None
    gaze_source: str
    url_params: dict
    n_samples: int
    n_valid_samples: int
    duration_s: float | None
    data_loss_pct: float | None
    effective_sampling_rate_hz: float | None
    accuracy_deg: float | None = Field(description="validation accuracy (mean per-sample offset), deg")
    precision_rms_s2s_deg: float | None
    precision_sd_deg: float | None
    screen_size_assumed: bool | None = Field(description="null without a validation")
    excluded: bool
    exclusion_reasons: list[str]


class WithdrawalOut(BaseModel):
    """Audit record of a deleted session (its data are gone; this says who deleted what, when, why)."""

    id: int
    study_id: int
    session_id: int
    researcher_name: str
    deleted_at: dt.datetime
    reason: str
    session_started_at: dt.datetime | None
    n_samples: int
    n_markers: int
    n_fixations: int


class RecordingOut(BaseModel):
    """One recording in the researcher's list (its data come with ``GET /api/studies/{id}/export/dataset``)."""

    session_id: int
    participant: str = Field(description="the participant's directory name in the dataset export")
    uid: str
    bytes: int
    chunks: int
    complete: bool
    frames: int | None
    mime_type: str
    created_at: dt.datetime
    completed_at: dt.datetime | None


class RecordingDeletionOut(BaseModel):
    """Audit record of deleted recordings (withdrawal, deletion on request, or retention)."""

    id: int
    study_id: int
    session_id: int
    cause: Literal["withdrawal", "request", "retention"]
    researcher_name: str
    deleted_at: dt.datetime
    reason: str
    n_recordings: int
    bytes: int


class StudyDashboard(BaseModel):
    study_id: int
    exclusion: ExclusionSettings
    sessions: list[SessionQuality]
    n_included: int
    heatmaps: dict[str, str] = Field(description="stimulus id -> pooled heatmap URL (included sessions)")
    withdrawals: list[WithdrawalOut]
