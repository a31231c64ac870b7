"""PLY range grids (Stanford / Cyberware layout, and crossview's own export) and .conf files."""

from __future__ import annotations

import sys
import warnings
from pathlib import Path
from typing import NamedTuple

import numpy as np
from numba import njit
from scipy.spatial.transform import Rotation

from ...errors import FileFormatError, InputError
from ...geometry import Pose
from ...sensors.devices import check_pixels
from ..image import RangeImage

__all__ = ["read_ply_grid", "read_conf", "PLY_TYPES"]

PLY_TYPES = {
    "char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "i2", "int16": "i2",
    "ushort": "u2", "uint16": "u2", "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
    "float": "f4", "float32": "f4", "double": "f8", "float64": "f8",
}


class _Header(NamedTuple):
    """A PLY header as read: format, elements (dicts of name, count, props) and obj_info."""

    fmt: str
    elements: list
    info: dict
    body_start: int  # byte offset of the body


def _header(path: Path, data: bytes) -> _Header:
    end = data.find(b"end_header")
    if not data.startswith(b"ply") or end < 0:
        raise FileFormatError(f"{path}: not a PLY file (no 'ply' ... 'end_header')")
    nl = data.find(b"\n", end)
    body_start = nl + 1 if nl >= 0 else len(data)
    lines = data[:end].decode("ascii", "replace").replace("\r", "").split("\n")
    fmt, elements, info = None, [], {}
    for line in lines[1:]:
        w = line.split()
        if not w or w[0] in ("comment",):
            continue
        if w[0] == "format":
            fmt = w[1]
        elif w[0] == "obj_info":
            info[w[1]] = w[2:]
        elif w[0] == "element":
            elements.append({"name": w[1], "count": int(w[2]), "props": []})
        elif w[0] == "property":
            if not elements:
                raise FileFormatError(f"{path}: property before any element")
            if w[1] == "list":
                for t in (w[2], w[3]):
                    if t not in PLY_TYPES:
                        raise FileFormatError(f"{path}: unknown PLY property type {t!r} in {line.strip()!r}")
                elements[-1]["props"].append((w[4], "list", w[2], w[3]))
            else:
                if w[1] not in PLY_TYPES:
                    raise FileFormatError(f"{path}: unknown PLY property type {w[1]!r} in {line.strip()!r}")
                elements[-1]["props"].append((w[2], w[1]))
    if fmt not in ("ascii", "binary_little_endian", "binary_big_endian"):
        raise FileFormatError(f"{path}: unsupported PLY format {fmt!r}")
    return _Header(fmt, elements, info, body_start)


@njit(cache=True)
def _first_items(ints, count):
    """Walk ``count`` lists (a length, then its items) in ``ints``: (first item of each or -1,
    tokens used), or tokens used = -1 when they run out or a length is negative."""
    first = np.full(count, -1, np.int64)
    at = 0
    n = ints.shape[0]
    for i in range(count):
        if at >= n or ints[at] < 0 or at + ints[at] >= n:
            return first, -1
        if ints[at] > 0:
            first[i] = ints[at + 1]
        at += 1 + ints[at]
    return first, at


def _is_number(token: bytes) -> bool:
    try:
        float(token)
        return True
    except ValueError:
        return False


_INT_MAX = np.iinfo(np.int64).max
#: ASCII whitespace as bytes.split() takes it (space, tab, newline, vertical tab, form feed, return).
_SPACE = np.zeros(256, bool)
_SPACE[[9, 10, 11, 12, 13, 32]] = True


def _ascii_scalars(path, tokens: list, pos: int, el) -> np.ndarray:
    """Scalar element ``el`` as a (count, props) float array from ``tokens`` at ``pos``."""
    n = el["count"] * len(el["props"])
    if pos + n > len(tokens):
        raise FileFormatError(f"{path}: truncated in element {el['name']!r}")
    try:
        return np.array(tokens[pos:pos + n], dtype=float).reshape(el["count"], len(el["props"]))
    except ValueError:
        bad = next(t for t in tokens[pos:pos + n] if not _is_number(t))
        raise FileFormatError(f"{path}: element {el['name']!r} holds {bad.decode(errors='replace')!r} "
                              f"where a number belongs") from None


def _parse_ascii(path, body: bytes, elements):
    """Scalars as (count, props) float arrays; a list element as each list's first item (-1 if empty)."""
    fast = _parse_ascii_grid(path, body, elements)
    if fast is not None:
        return fast
    tokens = body.split()
    pos = 0
    out = {}
    for el in elements:
        props = el["props"]
        if all(len(p) == 2 for p in props):
            out[el["name"]] = _ascii_scalars(path, tokens, pos, el)
            pos += el["count"] * len(props)
        elif len(props) == 1:  # one list per element (range_grid, faces)
            # The rest as integers in one go when it is all integers (a range grid ends the file):
            # int() per token took most of the reading time. Otherwise token by token.
            try:
                ints = np.array(tokens[pos:], dtype=np.int64)
            except (ValueError, OverflowError):
                ints = None
            if ints is not None:
                first, used = _first_items(ints, el["count"])
                if used < 0:
                    raise FileFormatError(f"{path}: truncated or malformed in element {el['name']!r}")
                out[el["name"]] = first
                pos += used
                continue
            lists = []
            try:
                for _ in range(el["count"]):
                    c = int(tokens[pos])
                    lists.append([int(x) for x in tokens[pos + 1:pos + 1 + c]])
                    if len(lists[-1]) != c:
                        raise IndexError
                    pos += 1 + c
            except (IndexError, ValueError):
                raise FileFormatError(f"{path}: truncated or malformed in element {el['name']!r}") from None
            try:
                out[el["name"]] = np.array([c[0] if c else -1 for c in lists], np.int64)
            except OverflowError:
                big = next(c[0] for c in lists if c and not -2**63 <= c[0] < 2**63)
                raise FileFormatError(f"{path}: element {el['name']!r} holds index {big}, too large") from None
        else:
            raise FileFormatError(f"{path}: element {el['name']!r} mixes lists and scalars (not a range grid)")
    return out


def _parse_ascii_grid(path, body: bytes, elements):
    """:func:`_parse_ascii` of the usual range grid, or None for anything else (then read token
    by token, which names what is wrong): scalar elements of one line each, then one list
    element that ends the file, every token of it an integer. The lists' integers are read by
    numpy's C parser straight from the bytes, where splitting them into tokens and converting
    each was 40% of reading a Stanford scan."""
    if not elements or len(elements[-1]["props"]) != 1 or len(elements[-1]["props"][0]) == 2 or not all(
            all(len(q) == 2 for q in el["props"]) for el in elements[:-1]):
        return None  # (the last element one list, every other all scalars)
    lines = sum(el["count"] for el in elements[:-1])
    raw = np.frombuffer(body, np.uint8)
    if lines:
        ends = np.flatnonzero(raw == 10)
        if len(ends) < lines:
            return None
        cut = int(ends[lines - 1]) + 1
    else:
        cut = 0
    tokens = body[:cut].split()
    if len(tokens) != sum(el["count"] * len(el["props"]) for el in elements[:-1]):
        return None
    out, pos = {}, 0
    for el in elements[:-1]:  # (a number that is none: the error token by token would give)
        out[el["name"]] = _ascii_scalars(path, tokens, pos, el)
        pos += el["count"] * len(el["props"])
    rest = raw[cut:]
    space = _SPACE[rest]
    # tokens: where a run of non-space starts
    count = int(np.count_nonzero(~space[1:] & space[:-1])) + (1 if len(rest) and not space[0] else 0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # (numpy warns, then stops, at the first token that is no integer)
        try:
            ints = np.fromstring(body[cut:], dtype=np.int64, sep=" ")
        except (ValueError, Warning):
            return None
    if len(ints) != count or (count and (ints.max() == _INT_MAX or ints.min() == -_INT_MAX - 1)):
        return None  # (numpy's parser clips what overflows 64 bits: token by token names it)
    first, used = _first_items(ints, elements[-1]["count"])
    if used < 0:
        return None
    out[elements[-1]["name"]] = first
    return out


def _parse_binary(path, body: bytes, elements, big: bool):
    e = ">" if big else "<"
    pos = 0
    out = {}
    for el in elements:
        props = el["props"]
        if all(len(p) == 2 for p in props):
            dt = np.dtype([(p[0], e + PLY_TYPES[p[1]]) for p in props])
            n = el["count"] * dt.itemsize
            if pos + n > len(body):
                raise FileFormatError(f"{path}: truncated in element {el['name']!r}")
            rec = np.frombuffer(body, dt, el["count"], pos)
            out[el["name"]] = np.column_stack([rec[p[0]].astype(float) for p in props])
            pos += n
        elif len(props) == 1:
            _, _, ct, it = props[0]
            cdt, idt = np.dtype(e + PLY_TYPES[ct]), np.dtype(e + PLY_TYPES[it])
            lists = []
            for _ in range(el["count"]):
                if pos + cdt.itemsize > len(body):
                    raise FileFormatError(f"{path}: truncated in element {el['name']!r}")
                c = int(np.frombuffer(body, cdt, 1, pos)[0])
                pos += cdt.itemsize
                if pos + c * idt.itemsize > len(body):
                    raise FileFormatError(f"{path}: truncated in element {el['name']!r}")
                lists.append(np.frombuffer(body, idt, c, pos).tolist())
                pos += c * idt.itemsize
            out[el["name"]] = np.array([c[0] if c else -1 for c in lists], np.int64)
        else:
            raise FileFormatError(f"{path}: element {el['name']!r} mixes lists and scalars (not a range grid)")
    return out


def read_ply_grid(path, units: str | None = None, pose: Pose | None = None) -> RangeImage:
    """A range image from a PLY file holding a ``range_grid`` element.

    Parameters
    ----------
    path : str or Path
    units : str, optional
        Length unit of the coordinates. Default: crossview's ``obj_info crossview_units``
        when present, else metres (the Stanford scans' unit).
    pose : Pose, optional
        Scanner frame to modeling frame. Default: crossview's ``obj_info
        crossview_pose_*`` when present, else the identity.

    Returns
    -------
    RangeImage
        On a :class:`~crossview.sensors.GridDevice`: pixel (i, j) is grid cell
        ``i * num_cols + j``; its beam is its vertex's direction and its range
        the vertex's distance from the scanner origin; empty cells are no return,
        and so are vertices whose ``confidence`` property (when the file has one)
        is 0 or less.
    """
    p = Path(path)
    if not p.is_file():
        raise FileFormatError(f"{p}: PLY file not found")
    data = p.read_bytes()
    fmt, elements, info, start = _header(p, data)
    names = [el["name"] for el in elements]
    if "range_grid" not in names or "vertex" not in names:
        raise FileFormatError(f"{p}: no 'vertex' and 'range_grid' elements (not a range grid)")
    try:
        cols, rows = int(info["num_cols"][0]), int(info["num_rows"][0])
    except (KeyError, IndexError, ValueError):
        raise FileFormatError(f"{p}: missing obj_info num_cols / num_rows") from None
    if cols <= 0 or rows <= 0:
        raise FileFormatError(f"{p}: num_rows and num_cols must be positive, got {rows} x {cols}")
    try:
        check_pixels(rows, cols, "num_rows x num_cols")
    except InputError as exc:
        raise FileFormatError(f"{p}: {exc}") from None
    grid_el = elements[names.index("range_grid")]
    if grid_el["count"] != rows * cols:
        raise FileFormatError(f"{p}: range_grid has {grid_el['count']} cells, num_rows x num_cols is {rows * cols}")
    vprops = [q[0] for q in elements[names.index("vertex")]["props"]]
    if vprops[:3] != ["x", "y", "z"]:
        raise FileFormatError(f"{p}: vertex properties must start with x, y, z, got {vprops[:3]}")
    body = data[start:]
    parsed = _parse_ascii(p, body, elements) if fmt == "ascii" else _parse_binary(p, body, elements,
                                                                                   fmt == "binary_big_endian")
    verts = parsed["vertex"][:, :3]
    if "confidence" in vprops:
        # the scanner's own verdict on each sample (Stanford's scans carry one): a sample it gave
        # no confidence at all is not a measurement
        verts = np.where((parsed["vertex"][:, vprops.index("confidence")] > 0)[:, None], verts, np.nan)
    idx = parsed["range_grid"]  # each cell's first vertex index, -1 for an empty cell
    if idx.size and (idx.max() >= len(verts) or idx.min() < -1):
        bad = int(idx[(idx >= len(verts)) | (idx < -1)][0])
        raise FileFormatError(f"{p}: range_grid index {bad} out of range (the file has {len(verts)} vertices)")
    pts = np.full((rows * cols, 3), np.nan)
    pts[idx >= 0] = verts[idx[idx >= 0]]
    pts = pts.reshape(rows, cols, 3)
    if units is None:
        units = info.get("crossview_units", ["m"])[0]
    if pose is None:
        if "crossview_pose_rotation" in info:
            try:
                R = np.array(info["crossview_pose_rotation"], float).reshape(3, 3)
                t = np.array(info["crossview_pose_translation"], float)
                pose = Pose(R, t)
            except (KeyError, ValueError, InputError) as exc:
                raise FileFormatError(f"{p}: bad crossview pose in obj_info ({exc})") from None
        else:
            pose = Pose.identity()
    if info.get("crossview_frame", ["device"])[0] == "model":
        pts = pose.apply_inverse(pts)
    viewpoint = None
    if "is_cyberware_data" in info and np.isfinite(pts).any():
        viewpoint = cyberware_viewpoint(pts)
    try:
        return RangeImage.from_points(pts, pose, units=units, name=p.stem, viewpoint=viewpoint)
    except InputError as exc:
        raise FileFormatError(f"{p}: {exc}") from None


def cyberware_viewpoint(points) -> np.ndarray:
    """Where a Cyberware scan's beams come from, estimated from the scan's own points.

    Parameters
    ----------
    points : (H, W, 3) float64, scan frame; NaN = empty cell

    Returns
    -------
    (3,) float64, scan frame: the apex of the rows' beams in y-z, at the middle of the scan in x.

    Notes
    -----
    A Cyberware scan's frame is not centred on the scanner: the head translates along x (one
    column per step, ``echo_lgincr`` apart) and looks down -z. Every row is one beam in the y-z
    plane, translated with the head: its points, whatever their depth, lie on one line (to
    about 0.05 mm on the bunny's scans). The rows' lines fan out from one apex about a metre
    above the object; the least-squares meeting point of the lines is that apex. The beams are
    parallel in x, which one viewpoint cannot express: it sits at the middle of the scan's x,
    so a beam's direction is off by at most the half-width of the scan over the apex distance
    (about 3 degrees on the bunny), where a viewpoint straight above the frame's origin was off
    by 10-15 degrees. When too few rows spread enough to fit, the viewpoint is 2.5 times the
    scan's size above its highest point (about half a metre for the bunny's scans).
    """
    p = np.asarray(points, np.float64)
    valid = p[np.isfinite(p).all(axis=-1)]
    size = float(np.linalg.norm(valid.max(axis=0) - valid.min(axis=0))) if len(valid) else 0.0
    A = np.zeros((2, 2))
    b = np.zeros(2)
    rows = 0
    for row in p[..., 1:]:
        ok = np.isfinite(row).all(axis=1)
        if ok.sum() < 20:
            continue
        q = row[ok]
        c = q.mean(axis=0)
        _, s, vt = np.linalg.svd(q - c, full_matrices=False)
        if s[0] < 0.04 * size * np.sqrt(len(q)) or s[1] > 0.1 * s[0]:
            continue  # a short row (RMS spread under 4% of the scan size, 1 cm on the bunny) or not a line
        M = (np.eye(2) - np.outer(vt[0], vt[0])) * len(q)
        A += M
        b += M @ c
        rows += 1
    x = 0.5 * (np.nanmin(p[..., 0]) + np.nanmax(p[..., 0]))
    top = float(np.nanmax(p[..., 2]))
    if rows >= 10 and np.linalg.cond(A) < 1e8:
        y, z = np.linalg.solve(A, b)
        if z > top:  # the apex is above the object (the scanner looks down -z)
            return np.array([x, y, z])
    return np.array([x, 0.0, top + 2.5 * size])


def read_conf(path, units: str = "m") -> list[RangeImage]:
    """The scans a Stanford ``.conf`` file lists, posed as it says.

    Each ``bmesh FILE tx ty tz qx qy qz qw`` line names a PLY range grid
    (relative to the .conf file) and its pose. Convention (checked against
    the bunny's reference mesh in the tests): a scan point x maps to the
    common frame as ``X = R(q)^T x + t``, R(q) being the rotation of the unit
    quaternion (qx, qy, qz, qw). ``camera`` lines are viewer settings and are
    ignored.
    """
    p = Path(path)
    if not p.is_file():
        raise FileFormatError(f"{p}: .conf file not found")
    try:
        text = p.read_text()
    except UnicodeDecodeError:
        raise FileFormatError(f"{p}: not a .conf file (not text)") from None
    except OSError as exc:
        raise FileFormatError(f"{p}: cannot read ({exc.strerror or exc})") from None
    views = []
    for n, line in enumerate(text.splitlines(), 1):
        w = line.split()
        if not w or w[0] != "bmesh":
            continue
        if len(w) != 9:
            raise FileFormatError(f"{p}: line {n}: expected 'bmesh FILE tx ty tz qx qy qz qw', got {line.strip()!r}")
        try:
            t = np.array(w[2:5], float)
            q = np.array(w[5:9], float)
        except ValueError:
            raise FileFormatError(f"{p}: line {n}: numbers expected in {line.strip()!r}") from None
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(q)) and np.linalg.norm(q) > 0):
            raise FileFormatError(f"{p}: line {n}: pose must be finite with a non-zero quaternion")
        R = Rotation.from_quat(q / np.linalg.norm(q)).as_matrix().T
        views.append(read_ply_grid(p.parent / w[1], units=units, pose=Pose(R, t)))
    if not views:
        raise FileFormatError(f"{p}: no 'bmesh' lines")
    return views


if __name__ == "__main__":  # pragma: no cover
    print(read_ply_grid(sys.argv[1]))
