"""Read ROS 1 ``.bag`` files and ROS 2 bags (sqlite3, MCAP) with ``rosbags`` (no ROS install).

Every reader returns header stamps (int nanoseconds), never record times (except for a
speed without a header, :func:`read_speed`), and NumPy arrays in the units of the message.
A bag is a ROS 1 ``.bag`` file or a ROS 2 bag folder (holding ``metadata.yaml`` and its
``.db3``/``.mcap`` files); a ``.db3``/``.mcap`` file given alone stands for its folder.
Errors name the bag and the topic.

Messages read: ``sensor_msgs/Image`` (mono8, bgr8, rgb8) and ``CompressedImage``
(:class:`BagImageReader`, one message at a time), ``CameraInfo`` (:func:`read_camera_info`),
``tf2_msgs/TFMessage`` on ``/tf_static`` (:func:`read_static_transforms`),
``sensor_msgs/Imu`` (:func:`read_imu`), ``NavSatFix`` (:func:`read_navsatfix`),
``geometry_msgs/TwistStamped``, ``TwistWithCovarianceStamped`` or ``std_msgs/Float64``,
``Float32`` (:func:`read_speed`) and, as truth, ``PoseStamped``,
``nav_msgs/Odometry`` or ``NavSatFix`` (:func:`read_truth`).

Modules: :mod:`~odofuse.io.rosbag_read.bags` (opening a bag, iterating a topic's messages,
header-stamp order), :mod:`~odofuse.io.rosbag_read.sensors` (IMU, GNSS, speed, truth),
:mod:`~odofuse.io.rosbag_read.calibration` (CameraInfo, ``/tf_static``) and
:mod:`~odofuse.io.rosbag_read.images`.
"""

from odofuse.io.rosbag_read.bags import (
    BAD_SAMPLE_POLICIES,
    bag_files,
    bag_fingerprint,
    bag_topics,
    messages,
    open_bag,
)
from odofuse.io.rosbag_read.calibration import read_camera_info, read_static_transforms
from odofuse.io.rosbag_read.images import IMAGE_TYPES, BagImageReader, read_image_index
from odofuse.io.rosbag_read.sensors import (
    NavSatFixes,
    Truth,
    read_imu,
    read_navsatfix,
    read_speed,
    read_truth,
)

__all__ = ["BAD_SAMPLE_POLICIES", "IMAGE_TYPES", "BagImageReader", "NavSatFixes", "Truth",
           "bag_files", "bag_fingerprint", "bag_topics", "messages", "open_bag",
           "read_camera_info", "read_image_index", "read_imu", "read_navsatfix", "read_speed",
           "read_static_transforms", "read_truth"]
