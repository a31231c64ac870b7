"""An inspection's report: the JSON document, the deviation colour map, the HTML page, the
points' CSV (docs/inspection.md)."""

from __future__ import annotations

import base64
import html
import io
import json
import math

import numpy as np

from .._files import atomic_write
from .._numbers import nice

__all__ = ["report_document", "deviation_picture", "report_html", "write_report", "FORMAT", "VERSION"]

FORMAT = "crossview-inspection"
VERSION = 1


def _num(v):
    if v is None:
        return None
    if isinstance(v, (list, tuple, np.ndarray)):
        return [_num(x) for x in v]
    if isinstance(v, dict):
        return {k: _num(x) for k, x in v.items()}
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (int, np.integer)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        return float(v) if math.isfinite(v) else None
    return v


def report_document(ins) -> dict:
    """The inspection as a JSON-ready dict (schema: crossview/schemas/inspection.schema.json)."""
    T = ins.registration.transform
    tol = ins.tolerance
    dev = ins.deviation
    out = np.abs(dev) > tol
    planes = [p for p in ins.planes if p["status"] != "empty"]
    failing = [p["index"] for p in planes if p["status"] == "fail"]
    partly = [p["index"] for p in planes if p["status"] in ("unseen", "pass, partly unseen")]
    doc = {
        "format": FORMAT, "version": VERSION, "units": ins.units, "design": ins.design,
        "scale_mode": ins.scale_mode, "planes_from": ins.planes_from, "tolerance": tol,
        "transform": {"maps": "design to model frame: x = scale * rotation @ x_design + translation",
                      "rotation": T.rotation, "translation": T.translation, "scale": T.scale,
                      "matrix": T.matrix(), "sigma": ins.registration.sigma, "rms": ins.registration.rms,
                      "points_kept": ins.registration.kept, "starts_tried": ins.registration.candidates},
        "summary": {"pass": not failing, "points": int(len(dev)), "out_of_tolerance": int(out.sum()),
                    "fraction_out_of_tolerance": float(out.mean()) if len(dev) else 0.0,
                    "max_deviation": float(np.abs(dev).max()) if len(dev) else None,
                    "rms_deviation": float(np.sqrt(np.mean(dev ** 2))) if len(dev) else None,
                    "mean_deviation": float(dev.mean()) if len(dev) else None,
                    "planes": len(planes), "planes_failing": failing, "planes_partly_unseen": partly,
                    "unseen_length": float(sum(p["unseen_length"] for p in planes))},
        "planes": planes,
    }
    return _num(doc)


# -- the deviation colour map -------------------------------------------------------------------
def _colour(t):
    """Diverging map, t in [-1, 1]: blue (inside the design), white, red (material outside)."""
    t = np.clip(t, -1, 1)
    neg = np.array([40, 90, 200.0])
    pos = np.array([210, 40, 40.0])
    white = np.array([245, 245, 245.0])
    a = np.abs(t)[:, None]
    c = np.where((t < 0)[:, None], white + (neg - white) * a, white + (pos - white) * a)
    return c.astype(np.uint8)


def deviation_picture(ins, size=(900, 680), azimuth=-60.0, elevation=25.0, up=None):
    """(H, W, 3) uint8: the compared points seen orthographically, coloured by signed deviation
    (colour bar in model units, symmetric about 0, reaching twice the tolerance or the largest
    deviation), out-of-tolerance points drawn larger with a black ring."""
    from PIL import Image, ImageDraw, ImageFont

    from ..display import INK, view_axes

    W, H = size
    P, dev, tol = ins.points, ins.deviation, ins.tolerance
    img = Image.new("RGB", (W, H), (255, 255, 255))
    draw = ImageDraw.Draw(img)
    font = ImageFont.load_default(size=12)
    if len(P):
        right, screen_up = view_axes(np.array([0, 0, 1.0]) if up is None else up, azimuth, elevation)
        x, y = P @ right, P @ screen_up
        depth = P @ np.cross(right, screen_up)
        span = max(np.ptp(x), np.ptp(y), 1e-9)
        scale = min((W - 190) / max(np.ptp(x), 1e-9), (H - 90) / max(np.ptp(y), 1e-9)) if span else 1.0
        X = 20 + (x - x.min()) * scale
        Y = H - 40 - (y - y.min()) * scale
        reach = max(2 * tol, float(np.quantile(np.abs(dev), 0.999)))
        reach = nice(reach) if reach > 0 else 1.0
        col = _colour(dev / reach)
        order = np.argsort(depth)  # far first
        bad = np.abs(dev) > tol
        for i in order:
            if not bad[i]:
                draw.rectangle([float(X[i]), float(Y[i]), float(X[i]) + 1, float(Y[i]) + 1],
                               fill=tuple(int(v) for v in col[i]))
        for i in np.flatnonzero(bad):
            draw.ellipse([X[i] - 2.5, Y[i] - 2.5, X[i] + 2.5, Y[i] + 2.5], fill=tuple(int(v) for v in col[i]),
                         outline=(0, 0, 0))
        # the colour bar
        x0, top, bottom = W - 150, 40, H - 80
        for j in range(bottom - top):
            t = 1 - 2 * j / (bottom - top - 1)
            draw.line([(x0, top + j), (x0 + 16, top + j)], fill=tuple(int(v) for v in _colour(np.array([t]))[0]))
        draw.rectangle([x0, top, x0 + 16, bottom], outline=INK)
        for frac in np.linspace(-1, 1, 5):
            yy = top + (1 - (frac + 1) / 2) * (bottom - top)
            draw.line([(x0 + 16, yy), (x0 + 20, yy)], fill=INK)
            draw.text((x0 + 23, yy - 7), f"{frac * reach:+.3g}", fill=INK, font=font)
        for s in (1, -1):
            yy = top + (1 - (s * tol / reach + 1) / 2) * (bottom - top)
            draw.line([(x0 - 4, yy), (x0 + 20, yy)], fill=(0, 0, 0), width=2)
        draw.text((x0 - 10, bottom + 6), f"deviation ({ins.units or 'units'})", fill=INK, font=font)
        draw.text((x0 - 10, bottom + 22), f"tolerance +-{tol:g} (black)", fill=INK, font=font)
        # a scale bar
        bar = nice(0.25 * span)
        draw.line([(20, H - 18), (20 + bar * scale, H - 18)], fill=INK, width=2)
        draw.text((24 + bar * scale, H - 26), f"{bar:g} {ins.units}", fill=INK, font=font)
    n_bad = int(np.sum(np.abs(dev) > tol))
    draw.text((10, 8), f"signed deviation from the design: {len(dev)} points, {n_bad} out of tolerance "
                       f"(red: material outside, blue: inside)", fill=INK, font=font)
    return np.asarray(img)


# -- the HTML page --------------------------------------------------------------------------------
_CSS = """body{font-family:sans-serif;margin:24px;color:#222}table{border-collapse:collapse;margin:8px 0 20px}
td,th{border:1px solid #ccc;padding:3px 7px;text-align:right;font-size:13px}th{background:#f0f0f0}
td.l,th.l{text-align:left}.fail{color:#b00;font-weight:bold}.pass{color:#070}img{max-width:100%}"""


def _f(v, digits=4):
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.{digits}g}"
    return html.escape(str(v))


def report_html(doc: dict, picture_png: bytes) -> str:
    """A self-contained page (no external file, script or font): the summary, the transform,
    the colour map and the per-plane and feature tables."""
    s, T, u = doc["summary"], doc["transform"], doc["units"]
    verdict = '<span class="pass">PASS</span>' if s["pass"] else '<span class="fail">FAIL</span>'
    img = base64.b64encode(picture_png).decode("ascii")
    rows = []
    for p in doc["planes"]:
        cls = "fail" if p["status"] == "fail" else ""
        rows.append("<tr>" + "".join(f"<td>{_f(p[k])}</td>" for k in (
            "index", "position", "points", "model_area", "cad_area", "area_difference", "model_perimeter",
            "cad_perimeter", "max_deviation", "rms_deviation", "out_of_tolerance", "unseen_length"))
            + f'<td class="l {cls}">{html.escape(p["status"])}</td></tr>')
    feats = []
    for p in doc["planes"]:
        for f in p["features"]:
            d, m, diff = f["design"], f.get("measured"), f.get("difference", {})
            if f["kind"] == "circle":
                what = f'{"circle" if f["full"] else "arc"}: diameter {_f(d["diameter"])}'
                meas = "-" if m is None else f'diameter {_f(m["diameter"])}, centre off by {_f(diff["centre"])}'
            else:
                what = f'line: length {_f(d["length"])}'
                meas = "-" if m is None else (f'straightness {_f(m["straightness"])}, '
                                              f'angle {_f(diff["angle_deg"])} deg')
            feats.append(f'<tr><td>{p["index"]}</td><td class="l">{what}</td><td class="l">{meas}</td></tr>')
    sig = T["sigma"]
    return f"""<!DOCTYPE html><html><head><meta charset="utf-8"><title>crossview inspection</title>
<style>{_CSS}</style></head><body>
<h1>Inspection against the design: {verdict}</h1>
<p>Design: {html.escape(str(doc["design"]))}. Tolerance &plusmn;{_f(doc["tolerance"])} {html.escape(u)};
{s["points"]} points compared, {s["out_of_tolerance"]} out of tolerance
({100 * s["fraction_out_of_tolerance"]:.3g}%); max |deviation| {_f(s["max_deviation"])}, RMS {_f(s["rms_deviation"])}
{html.escape(u)}; planes failing: {len(s["planes_failing"])} of {s["planes"]}; partly unseen: {len(s["planes_partly_unseen"])}
(unseen contour {_f(s["unseen_length"])} {html.escape(u)}: not measured, not counted as deviation).</p>
<h2>Registration (design to part, {html.escape(doc["scale_mode"])} scale)</h2>
<table><tr><th class="l">scale</th><td>{T["scale"]:.6f} &plusmn; {_f(sig["scale"], 2)}</td></tr>
<tr><th class="l">translation ({html.escape(u)})</th><td>{", ".join(f"{v:.4f}" for v in T["translation"])}</td></tr>
<tr><th class="l">rotation</th><td>{"<br>".join(", ".join(f"{v:+.6f}" for v in r) for r in T["rotation"])}</td></tr>
<tr><th class="l">1-sigma rotation (deg), translation</th><td>{", ".join(_f(v, 2) for v in sig["rotation_deg"])};
{", ".join(_f(v, 2) for v in sig["translation"])}</td></tr>
<tr><th class="l">RMS residual, points kept</th><td>{_f(T["rms"])} {html.escape(u)}, {100 * T["points_kept"]:.1f}%</td></tr></table>
<h2>Deviation map</h2><img alt="signed deviation map" src="data:image/png;base64,{img}">
<h2>Planes</h2><table><tr><th>plane</th><th>position</th><th>points</th><th>model area</th><th>design area</th>
<th>area diff.</th><th>model perimeter</th><th>design perimeter</th><th>max |dev.|</th><th>RMS dev.</th>
<th>out of tol.</th><th>unseen length</th><th class="l">status</th></tr>{"".join(rows)}</table>
<h2>Features</h2><table><tr><th>plane</th><th class="l">design</th><th class="l">measured</th></tr>{"".join(feats)}</table>
</body></html>
"""


def write_report(ins, folder) -> dict:
    """Write report.json, deviation.png, report.html and points.csv into ``folder`` (each
    whole or not at all); returns the document."""
    from pathlib import Path

    from PIL import Image

    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    doc = report_document(ins)
    pic = deviation_picture(ins)
    buf = io.BytesIO()
    Image.fromarray(pic).save(buf, format="PNG")
    png = buf.getvalue()
    atomic_write(out / "report.json", lambda fh: fh.write(json.dumps(doc, indent=1).encode()))
    atomic_write(out / "deviation.png", lambda fh: fh.write(png))
    atomic_write(out / "report.html", lambda fh: fh.write(report_html(doc, png).encode()))
    lines = ["x,y,z,plane,deviation"] + [f"{p[0]:.6f},{p[1]:.6f},{p[2]:.6f},{k},{d:.6f}"
                                         for p, k, d in zip(ins.points, ins.plane_of, ins.deviation)]
    atomic_write(out / "points.csv", lambda fh: fh.write(("\n".join(lines) + "\n").encode()))
    return doc
