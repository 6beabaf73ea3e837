"""ROS bag loader: a ROS 1 ``.bag`` or ROS 2 bag (sqlite3, MCAP) -> :class:`Sequence`.

A :class:`Sequence` holds one timestamp per frame, the layout of KITTI raw's synced data
(one IMU/GPS record per camera frame). A bag's streams run at their own rates, so:

- the frame clock is the left camera's header stamps when the bag has images (left and
  right paired by :func:`odofuse.core.timing.associate`), else the IMU's, else the GNSS's;
- the IMU samples, GNSS fixes and speeds are put on the frame clock by
  :func:`~odofuse.core.timing.associate` (nearest header stamp within half the median
  frame interval, one-to-one), and a frame without an IMU sample (when the IMU is read) is
  left out; each frame's rates are then the mean of the messages since the previous
  frame's, its accelerations the mean of those around it, halfway to the next frame's, as
  for KITTI's OXTS records (:func:`odofuse.data.loaders.frame_imu.frame_records`): a 100 Hz
  IMU is averaged over each camera interval, and ``step`` > 1 keeps the messages between
  the frames;
- the truth (``PoseStamped``/``Odometry``, the pose of the IMU in an ENU world frame) is
  interpolated to the frame times; with cameras it becomes ``T_cam0first_cam0`` through
  ``T_cam0_imu``, without it is ``T_level_imu`` with its origin at the first frame. Where
  every frame has a fix, the truth's attitude and velocity fill :class:`OxtsExtra`, so
  that the IMU and GPS are scored as on KITTI;
- a ``NavSatFix`` truth (a reference receiver's positions) is put in the level frame of
  the GNSS fixes (the devkit's Mercator about the first fix; about the truth's first
  position where the bag has no fixes) and interpolated linearly to the frame times inside
  its span, leaving out frames in a gap of more than 2.5 of its median intervals. Its
  orientation is not known: the poses carry the identity and
  ``Sequence.truth_has_orientation`` is False, so no rotation figure is computed from it
  and there is no :class:`OxtsExtra`. Without cameras only (the camera truth
  ``T_cam0first_cam0`` needs the attitude).

Calibration: ``CameraInfo`` P of each side (baseline from the right P), ``/tf_static``
for ``T_cam0_imu`` (the chain between the IMU's and the left camera's ``frame_id``), or
Kalibr's ``camchain.yaml`` where the bag has none (an unrectified pinhole-radtan pair is
rectified with OpenCV's ``stereoRectify`` and each image remapped as it is read).
Images are read from the bag one frame at a time
(:class:`odofuse.io.rosbag_read.BagImageReader`).

Modules: :mod:`~odofuse.data.rosbag.topics` (the configured topics a bag has),
:mod:`~odofuse.data.rosbag.calibration`, :mod:`~odofuse.data.rosbag.truth` (the truth on
the frame clock) and :mod:`~odofuse.data.rosbag.loader` (:func:`load_rosbag`).
"""

from odofuse.data.rosbag.loader import load_rosbag
from odofuse.data.rosbag.topics import (
    KITTI2BAG_TOPICS,
    TOPIC_KEYS,
    bag_contents,
    rosbag_contents,
)

__all__ = ["TOPIC_KEYS", "KITTI2BAG_TOPICS", "bag_contents", "load_rosbag", "rosbag_contents"]
