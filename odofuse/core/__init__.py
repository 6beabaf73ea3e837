"""Pure maths and data types: never touches files, OpenCV or Hydra."""

from odofuse.core.types import GpsFixes, ImuSamples, StereoCalib, Trajectory

__all__ = ["GpsFixes", "ImuSamples", "StereoCalib", "Trajectory"]
