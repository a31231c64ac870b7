"""Inspection against a design: registration without user input, deviations, dimensions, a report
(docs/inspection.md)."""

from .inspect import Inspection, inspect, load_design
from .register import Registration, Similarity, register
from .report import report_document, write_report

__all__ = ["Inspection", "inspect", "load_design", "Registration", "Similarity", "register", "report_document",
           "write_report"]
