from odofuse.data.sequence import OxtsExtra, Sequence, StereoFrames

__all__ = ["OxtsExtra", "Sequence", "StereoFrames"]
