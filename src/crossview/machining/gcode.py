"""RS-274 G-code (LinuxCNC and grbl dialects' common part) for a toolpath."""

from __future__ import annotations


from .._files import atomic_write

__all__ = ["gcode_text", "write_gcode"]


def _f(v: float) -> str:
    s = f"{v:.4f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


def gcode_text(tp, name: str = "part") -> str:
    """The program: millimetres (G21), absolute (G90), XY plane (G17), the tool in a comment,
    spindle on (S, M3), every move (G0 rapid, G1 feed, G2/G3 arcs with I J), spindle off
    (M5), end (M2)."""
    f = tp.summary["feeds"]
    out = [f"(crossview machine: {name})", f"(tool: {tp.tool.label()} mm, flute length {_f(tp.tool.flute_length)})",
           f"(stock: {' x '.join(_f(v) for v in tp.stock.hi - tp.stock.lo)} mm, top at z {_f(tp.stock.hi[2])})",
           "G21 G90 G17 G94", f"G0 Z{_f(tp.safe_z)}", f"S{int(f['spindle'])} M3"]
    feed = None
    for (code, x, y, z, i, j), kind in zip(tp.moves, tp.kinds):
        code = int(code)
        want = None if code == 0 else (f["plunge"] if kind == "plunge" else f["cut"])
        words = [f"G{code}"]  # on every line: readers that do not keep the motion mode modal read it too
        words += [f"X{_f(x)}", f"Y{_f(y)}", f"Z{_f(z)}"]
        if code in (2, 3):
            words += [f"I{_f(i)}", f"J{_f(j)}"]
        if want is not None and want != feed:
            words.append(f"F{_f(want)}")
            feed = want
        out.append(" ".join(words))
    out += ["M5", "M2", ""]
    return "\n".join(out)


def write_gcode(tp, path, name: str = "part") -> None:
    """Write the program to ``path``, whole or not at all."""
    text = gcode_text(tp, name)
    atomic_write(path, lambda fh: fh.write(text.encode("ascii")))
