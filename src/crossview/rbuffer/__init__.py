"""The r-buffer: nearest range per beam, cast with Embree."""

from .raycast import RBuffer, RBufferResult

__all__ = ["RBuffer", "RBufferResult"]
