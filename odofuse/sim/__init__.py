"""odofuse.sim: the synthetic drive, its world, its sensors and its renderer.

A drive is made from :class:`~odofuse.sim.params.SyntheticParams` and a seed, in KITTI raw
layout, and read back by the reader of real data
(:func:`odofuse.data.loaders.load_synthetic`). One module per part:

- :mod:`~odofuse.sim.params`: the settings (``dataset.synthetic.*``), one dataclass per part.
- :mod:`~odofuse.sim.route`: the true car motion (speed profile, turns, grade, banking).
- :mod:`~odofuse.sim.sensors`: IMU, OXTS records, wheel speed, camera-IMU pose.
- :mod:`~odofuse.sim.world`: the world as data (terrain, boxes, texture pyramids).
- :mod:`~odofuse.sim.scene`: the street built along the path.
- :mod:`~odofuse.sim.render`: the ray-cast renderer (the package's only OpenCV user).
- :mod:`~odofuse.sim.drive`: the scene of a seed, and the drive's files.
"""

from __future__ import annotations

from odofuse.sim.drive import SyntheticScene, generate_drive, render_stereo, synthetic_scene
from odofuse.sim.params import SyntheticParams

__all__ = ["SyntheticParams", "SyntheticScene", "generate_drive", "render_stereo",
           "synthetic_scene"]
