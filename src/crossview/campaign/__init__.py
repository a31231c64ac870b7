"""Synthetic scan campaigns: a curved tunnel scanned by terrestrial scanners on tripods,
with its alignment and design profile (docs/distributed.md)."""

from .tunnel import TunnelDesign, alignment, design_profile, tunnel_solid, write_tunnel_campaign

__all__ = ["TunnelDesign", "alignment", "design_profile", "tunnel_solid", "write_tunnel_campaign"]
