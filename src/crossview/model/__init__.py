"""The cross-section model: multi-view fusion, gaps, completeness, volume, surface."""

from .model import CrossSectionModel, Gap, UpdateSummary

__all__ = ["CrossSectionModel", "Gap", "UpdateSummary"]
