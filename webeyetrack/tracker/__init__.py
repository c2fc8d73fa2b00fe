"""The tracker in Python: ``Tracker.process(frame, t_ms) -> GazeSample``, the same pipeline as the
browser library (``web/src/tracker/``): geometry, BlazeGaze with the model card's personalisation,
calibration sample collection, One Euro smoothing, I-VT fixations and validation metrics.
``webeyetrack track`` runs it on recorded videos."""

from .calibration import CalibrationCollector, CalibrationOptions, FrameRecord
from .fixation import FixationDetector, FixationEvent, FixationOptions
from .gaze_model import GazeModel, ModelError
from .metrics import validation_metrics
from .one_euro import OneEuroFilter, OneEuroOptions
from .pipeline import FrameSummary, GazePipeline
from .sample import GAZE_STATES, GazeSample, HeadPose
from .tracker import Measurement, Tracker

__all__ = [
    "GAZE_STATES", "CalibrationCollector", "CalibrationOptions", "FixationDetector", "FixationEvent",
    "FixationOptions", "FrameRecord", "FrameSummary", "GazeModel", "GazePipeline", "GazeSample", "HeadPose",
    "Measurement", "ModelError", "OneEuroFilter", "OneEuroOptions", "Tracker", "validation_metrics",
]
