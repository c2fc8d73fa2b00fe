"""Loaders for the public gaze datasets in their published on-disk layouts.

Each loader yields :class:`~webeyetrack.training.datasets.common.RawSample` records (an image
file, the true point of gaze on the screen, the screen and camera geometry) and
:func:`~webeyetrack.training.datasets.common.convert_to_shards` runs every record through the same
preprocessing as inference (MediaPipe landmarks -> geometry core -> eye patch, head pose) and writes
contract-(2) shards that BlazeGaze trains on.
"""
