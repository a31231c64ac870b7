"""A curved tunnel for a survey campaign: its alignment (a horizontal circular arc), its
design profile (circular or horseshoe), the built lining (the design plus a smooth
overbreak on the arch, less a few deformed rings at known stations), scanned by spherical
scanners on tripods turning a full 360 degrees.

Frame and units: metres; the alignment starts at the origin heading +x and curves to the
left (+y) about the centre (0, curve_radius, 0); z up, the tunnel's axis at z = 0. A profile
point is (lateral, up): lateral along the alignment's left normal, up along +z, measured
from the axis.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass

import numpy as np

from ..errors import InputError

__all__ = ["TunnelDesign", "alignment", "design_profile", "tunnel_solid", "write_tunnel_campaign"]

PROFILES = ("horseshoe", "circular")


@dataclass(frozen=True)
class TunnelDesign:
    """The design: ``length`` along the alignment, ``radius`` of the profile's arch,
    ``curve_radius`` of the alignment, and the profile's kind (a horseshoe has a flat invert
    0.6 radius below the axis)."""

    length: float = 500.0
    radius: float = 5.0
    curve_radius: float = 800.0
    profile: str = "horseshoe"

    def __post_init__(self):
        for k in ("length", "radius", "curve_radius"):
            v = getattr(self, k)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise InputError(f"--{k.replace('_', '-')}: must be a positive length in metres, got {v!r}")
        if self.profile not in PROFILES:
            raise InputError(f"--profile: {self.profile!r} is not one of {', '.join(PROFILES)}")
        if self.length > math.pi * self.curve_radius:
            raise InputError(f"--length: {self.length:g} m turns more than half a circle of radius "
                             f"{self.curve_radius:g} m")

    @property
    def invert(self) -> float:
        """Depth of the floor below the axis (m)."""
        return 0.6 * self.radius if self.profile == "horseshoe" else self.radius


def alignment(design: TunnelDesign, s) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Points (N, 3), unit tangents (N, 3) and left normals (N, 3) at stations ``s`` (m)."""
    s = np.asarray(s, float)
    th = s / design.curve_radius
    Rc = design.curve_radius
    p = np.stack([Rc * np.sin(th), Rc * (1 - np.cos(th)), np.zeros_like(th)], axis=-1)
    t = np.stack([np.cos(th), np.sin(th), np.zeros_like(th)], axis=-1)
    n = np.stack([-np.sin(th), np.cos(th), np.zeros_like(th)], axis=-1)
    return p, t, n


def _design_rho(design: TunnelDesign, phi) -> np.ndarray:
    """Distance from the axis of the design profile at polar angle phi (0: left, pi/2: crown)."""
    phi = np.asarray(phi, float)
    rho = np.full(phi.shape, design.radius)
    if design.profile == "horseshoe":
        down = -np.sin(phi)
        with np.errstate(divide="ignore"):
            floor = np.where(down > 0, design.invert / np.maximum(down, 1e-12), np.inf)
        rho = np.minimum(rho, floor)
    return rho


def design_profile(design: TunnelDesign, n: int = 720) -> np.ndarray:
    """The design profile as a closed polygon (n, 2) of (lateral, up) points, counter-clockwise."""
    phi = 2 * np.pi * np.arange(n) / n
    rho = _design_rho(design, phi)
    return np.stack([rho * np.cos(phi), rho * np.sin(phi)], axis=-1)


def _along_ring(s, station: float, width: float):
    """1 over a ring's width about its station, a cos^2 fall over a quarter metre either
    side, 0 beyond."""
    x = np.abs(s - station) - width / 2
    return np.where(x <= 0, 1.0, np.where(x < 0.25, np.cos(np.pi / 2 * x / 0.25) ** 2, 0.0))


class _Lining:
    """The built lining's radius rho(s, phi): design + overbreak - deformation (m)."""

    def __init__(self, design: TunnelDesign, rings, seed: int, overbreak: float):
        self.design = design
        self.rings = rings  # [(station, depth, width)]
        rng = np.random.default_rng(seed)
        k = 6
        self.ks = rng.uniform(0.02, 0.4, k)  # cycles per metre along s
        self.kp = rng.integers(1, 7, k)  # cycles round the profile
        self.ph = rng.uniform(0, 2 * np.pi, (k, 2))
        self.overbreak = overbreak

    def overbreak_at(self, s, phi):
        s, phi = np.broadcast_arrays(np.asarray(s, float), np.asarray(phi, float))
        g = np.zeros(s.shape)
        for ks, kp, (a, b) in zip(self.ks, self.kp, self.ph):
            g += np.sin(2 * np.pi * ks * s + a) * np.cos(kp * phi + b)
        g /= len(self.ks)
        arch = np.sin(phi) > -self.design.invert / self.design.radius + 1e-9 if self.design.profile == "horseshoe" \
            else np.ones(s.shape, bool)
        return np.where(arch, self.overbreak * (0.5 + 0.5 * g) ** 2, 0.0)

    def deformation_at(self, s, phi):
        """Inward squeeze of the deformed rings: full depth over the crown (a cos^2 fall to the
        springline) and over the ring's width, a quarter metre's taper either side."""
        s, phi = np.broadcast_arrays(np.asarray(s, float), np.asarray(phi, float))
        d = np.zeros(s.shape)
        crown = np.clip(np.sin(phi), 0, 1) ** 2
        for st, depth, width in self.rings:
            d += depth * _along_ring(s, st, width) * crown
        return d

    def in_ring(self, s):
        """1 within a deformed ring's width (where the lining, not the rock, is the surface), 0 away."""
        s = np.asarray(s, float)
        m = np.zeros(s.shape)
        for st, _, width in self.rings:
            m = np.maximum(m, _along_ring(s, st, width))
        return m

    def rho(self, s, phi):
        # a deformed ring is the lining squeezed in from the design: no overbreak over its width
        return (_design_rho(self.design, phi) + self.overbreak_at(s, phi) * (1 - self.in_ring(s))
                - self.deformation_at(s, phi))


def tunnel_solid(design: TunnelDesign, lining: "_Lining", ds: float = 0.25, n_phi: int = 360,
                 thickness: float = 0.5):
    """The lining as a closed solid: its inner surface (the built profile swept along the
    alignment every ``ds`` metres, ``n_phi`` points round), an outer surface ``thickness``
    beyond it, and the annular end caps."""
    from ..solids import from_triangles

    ns = int(math.ceil(design.length / ds)) + 1
    s = np.linspace(0.0, design.length, ns)
    phi = 2 * np.pi * np.arange(n_phi) / n_phi
    p, _, n = alignment(design, s)
    S, PHI = np.meshgrid(s, phi, indexing="ij")
    rho_in = lining.rho(S, PHI)
    z = np.array([0.0, 0.0, 1.0])

    def ring_points(rho):
        lat, up = rho * np.cos(PHI), rho * np.sin(PHI)
        return p[:, None, :] + lat[..., None] * n[:, None, :] + up[..., None] * z

    inner = ring_points(rho_in).reshape(-1, 3)
    outer = ring_points(rho_in + thickness).reshape(-1, 3)
    V = np.concatenate([inner, outer])
    off = len(inner)
    i, j = np.meshgrid(np.arange(ns - 1), np.arange(n_phi), indexing="ij")
    a = (i * n_phi + j).ravel()
    b = (i * n_phi + (j + 1) % n_phi).ravel()
    c = ((i + 1) * n_phi + (j + 1) % n_phi).ravel()
    d = ((i + 1) * n_phi + j).ravel()
    # the inner surface faces the axis (the material lies outside it), the outer faces away
    inner_f = np.concatenate([np.stack([a, d, c], 1), np.stack([a, c, b], 1)])
    outer_f = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)]) + off
    j = np.arange(n_phi)
    jn = (j + 1) % n_phi
    last = (ns - 1) * n_phi
    cap0 = np.concatenate([np.stack([j, jn, jn + off], 1), np.stack([j, jn + off, j + off], 1)])
    cap1 = np.concatenate([np.stack([last + j, last + j + off, last + jn + off], 1),
                           np.stack([last + j, last + jn + off, last + jn], 1)])
    F = np.concatenate([inner_f, outer_f, cap0, cap1])
    return from_triangles(V, F, name="tunnel")


def _rings(design: TunnelDesign, count: int, rng) -> list:
    """Deformed rings at whole-metre stations away from the ends, depths 40-150 mm, 1.5 m wide."""
    lo, hi = 3, int(design.length) - 3
    if count <= 0 or hi <= lo:
        return []
    stations = np.sort(rng.choice(np.arange(lo, hi + 1), size=min(count, hi - lo + 1), replace=False))
    return [(float(st), float(round(rng.uniform(0.04, 0.15), 3)), 1.5) for st in stations]


def write_tunnel_campaign(out, design: TunnelDesign, stations: int, rows: int, cols: int, seed: int = 0,
                          deformed: int = 3, overbreak: float = 0.15, noise_sigma: float = 0.002) -> dict:
    """Write a scanned tunnel campaign into folder ``out``: one range-image file per scanner
    station (``scan-NNN.npz``), the alignment (``alignment.csv``: station, x, y, z), the
    guide planes (``planes.toml``: a profile every metre, bounded to the tunnel), the design
    profile (``design-profile.csv``: lateral, up) and what was built (``campaign.json``: the
    design, the deformed rings' stations and depths, the scanners' stations). Returns the
    campaign's description (campaign.json's content).

    The scanners stand ``length / stations`` apart along the alignment, 1.5 m above the
    floor, a little off the axis; each turns a full circle (beta -180..180 degrees) from 75
    degrees below the horizon to 85 above, facing along the alignment.
    """
    from pathlib import Path

    from .._files import Outputs

    if not (isinstance(stations, int) and stations >= 1):
        raise InputError(f"--stations: expected a positive number of scanner stations, got {stations!r}")
    for k, v in (("rows", rows), ("cols", cols)):
        if not (isinstance(v, int) and v >= 16):
            raise InputError(f"--{k}: expected a whole number of at least 16, got {v!r}")
    rng = np.random.default_rng(seed)
    rings = _rings(design, deformed, rng)
    lining = _Lining(design, rings, seed, overbreak)
    solid = tunnel_solid(design, lining)
    with Outputs() as written:  # (a campaign whole, or none of its files: a full disk half way)
        return _write(written, Path(out), design, solid, rings, stations, rows, cols, seed, overbreak, noise_sigma,
                      rng)


def _write(written, out, design, solid, rings, stations, rows, cols, seed, overbreak, noise_sigma, rng) -> dict:
    from ..geometry import Pose, look_at_rotation
    from ..rangeimage import RangeImage
    from ..scene import Scene
    from ..sensors import NoiseModel, Sensor, SphericalDevice

    out = written.folder(out)
    spacing = design.length / stations
    st = (np.arange(stations) + 0.5) * spacing
    p, t, n = alignment(design, st)
    height = -design.invert + 1.5
    lateral = rng.uniform(-0.3, 0.3, stations)
    dev = SphericalDevice(rows, cols, (-85.0, 75.0), (-180.0, 180.0))
    scene = Scene([("tunnel", solid)], units="m")
    files = []
    for k in range(stations):
        pos = p[k] + lateral[k] * n[k] + [0.0, 0.0, height]
        pose = Pose(look_at_rotation(pos, pos + t[k], [0, 0, 1]), pos)
        noise = NoiseModel(sigma=noise_sigma, seed=seed * 100003 + k) if noise_sigma > 0 else None
        view = scene.scan_sensor(Sensor(f"scan-{k:03d}", dev, pose, noise=noise))
        # as a surveyor's scanner gives it: the ranges, without the simulation's truth (which
        # object and at what incidence each beam hit: a third of the file, and of its reading)
        view = RangeImage(view.ranges, view.device, view.pose, view.units, view.name, view.noise, view.max_range)
        path = out / f"scan-{k:03d}.npz"
        written.write(path, view.save)
        files.append(path.name)
    s_al = np.arange(0.0, design.length + 1e-9, 1.0)
    pa, _, _ = alignment(design, s_al)
    # the guide's points every metre up to half a metre short of the far end: profile planes at
    # every whole metre from 1 m, none at the ends' caps
    s_guide = np.append(np.arange(0.0, design.length - 0.5, 1.0), design.length - 0.5)
    pg, _, _ = alignment(design, s_guide)
    _text(written, out / "alignment.csv", _csv(np.column_stack([s_al, pa]), "station,x,y,z"))
    _text(written, out / "design-profile.csv", _csv(design_profile(design), "lateral,up"))
    reach = design.radius + overbreak + 1.0
    _text(written, out / "planes.toml",
        "# profile planes along the tunnel's alignment: one every metre, bounded to the tunnel\n"
        "family = \"guide\"\nfile = \"alignment-points.csv\"\nstep = 1.0\nstart = 1.0\n"
        f"radius = {reach:.3f}\n")
    _text(written, out / "alignment-points.csv", _csv(pg, None))
    info = {"format": "crossview-campaign", "version": 1, "kind": "tunnel", "units": "m",
            "design": asdict(design), "seed": seed, "overbreak": overbreak, "noise_sigma": noise_sigma,
            "deformed_rings": [{"station": s_, "depth": d_, "width": w_} for s_, d_, w_ in rings],
            "scanners": [{"file": f, "station": float(s_), "position": (p[k] + lateral[k] * n[k]
                          + [0.0, 0.0, height]).tolist()} for k, (f, s_) in enumerate(zip(files, st))],
            "rows": rows, "cols": cols, "profiles": {"start": 1.0, "step": 1.0, "planes": "planes.toml"}}
    _text(written, out / "campaign.json", json.dumps(info, indent=2))
    return info


def _csv(rows: np.ndarray, header: str | None) -> str:
    lines = [] if header is None else [header]
    lines += [",".join(f"{v:.6f}" for v in row) for row in np.asarray(rows, float)]
    return "\n".join(lines) + "\n"


def _text(written, path, text: str) -> None:
    from .._files import atomic_write

    written.write(path, lambda p: atomic_write(p, lambda fh: fh.write(text.encode())))
