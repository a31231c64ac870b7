"""Next-view planning: candidate sensor positions ranked by what each would close."""

from .candidates import aimed_sensor, ring_candidates, sphere_candidates
from .files import candidates_from_file
from .loop import AutoStep, auto_model
from .plan import PlannedView, plan_views

__all__ = ["AutoStep", "PlannedView", "aimed_sensor", "auto_model", "candidates_from_file", "plan_views",
           "ring_candidates", "sphere_candidates"]
