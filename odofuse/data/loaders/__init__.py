"""Dataset loaders: KITTI odometry, KITTI raw and the synthetic drive -> :class:`Sequence`.

All three end in the same readers (``odofuse.io.kitti``); images are read lazily through
``odofuse.vision.image_io.read_gray``. Every ``Sequence`` carries a ``fingerprint``: sha256
over the content of every file read (calibration, times, poses, OXTS, images) and the frame
selection, so that a pipeline cache keyed on it changes when the data change.

Modules: :mod:`~odofuse.data.loaders.contents` (what a folder provides, from its layout),
:mod:`~odofuse.data.loaders.common` (fingerprint, frame selection, the KITTI layout's
stereo images and OXTS sensors), :mod:`~odofuse.data.loaders.kitti_odometry`,
:mod:`~odofuse.data.loaders.kitti_raw` and :mod:`~odofuse.data.loaders.synthetic_drive`.
"""

from odofuse.data.loaders.common import check_selection
from odofuse.data.loaders.contents import (
    ODOMETRY_TO_RAW,
    DatasetContents,
    RawDriveRange,
    list_odometry_sequences,
    list_raw_drives,
    odometry_base,
    odometry_contents,
    raw_contents,
)
from odofuse.data.loaders.kitti_odometry import load_kitti_odometry
from odofuse.data.loaders.kitti_raw import load_kitti_raw
from odofuse.data.loaders.synthetic_drive import load_synthetic, synthetic_key

__all__ = [
    "ODOMETRY_TO_RAW",
    "DatasetContents",
    "check_selection",
    "list_odometry_sequences",
    "list_raw_drives",
    "odometry_base",
    "odometry_contents",
    "raw_contents",
    "RawDriveRange",
    "load_kitti_odometry",
    "load_kitti_raw",
    "load_synthetic",
    "synthetic_key",
]
