"""The cross-section model: multi-view fusion, gaps, completeness, volume, surface."""

from .model import CrossSectionModel, Gap, UpdateSummary
from .unseen import unseen_region

__all__ = ["CrossSectionModel", "Gap", "UpdateSummary", "unseen_region"]
