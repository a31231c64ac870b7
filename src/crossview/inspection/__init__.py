"""Inspection against a design: registration without user input, deviations, dimensions, a report."""
