"""Machining from the model: z-level roughing and waterline finishing for a 3-axis mill, G-code
(docs/machining.md)."""

from .gcode import gcode_text, write_gcode
from .paths import Stock, Toolpath, part_of, toolpaths
from .setup import UP_AXES, Setup, machine_frame
from .tools import TOOL_KINDS, Tool, parse_tool

__all__ = ["Tool", "parse_tool", "TOOL_KINDS", "Stock", "Toolpath", "toolpaths", "part_of", "gcode_text",
           "write_gcode", "Setup", "machine_frame", "UP_AXES"]
