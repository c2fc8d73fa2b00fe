"""The tracker in Python: ``Tracker.process(frame, t_ms) -> TrackerResult`` (the GazeSample, fixation events,
per-stage times and, on request, the frame's features), the same pipeline and result as the
browser library (``web/src/tracker/``): geometry, BlazeGaze with the model card's personalisation,
calibration sample collection, One Euro smoothing, I-VT fixations and validation metrics.
``webeyetrack track`` runs it on recorded videos."""

from .calibration import CalibrationCollector, CalibrationOptions, FrameRecord
from .fixation import FixationDetector, FixationEvent, FixationOptions
from .gaze_model import GazeModel, ModelError
from .metrics import validation_metrics
from .one_euro import OneEuroFilter, OneEuroOptions
from .pipeline import FrameSummary, GazePipeline
from .result import FrameTimings, ResultFeatures, TrackerResult
from .sample import GAZE_STATES, GazeSample, HeadPose
from .tracker import Measurement, Tracker

__all__ = [
    "GAZE_STATES", "CalibrationCollector", "CalibrationOptions", "FixationDetector", "FixationEvent",
    "FixationOptions", "FrameRecord", "FrameSummary", "FrameTimings", "GazeModel", "GazePipeline", "GazeSample", "HeadPose",
    "Measurement", "ModelError", "OneEuroFilter", "OneEuroOptions", "ResultFeatures", "Tracker", "TrackerResult",
    "validation_metrics",
]
