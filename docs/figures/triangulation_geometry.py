"""Draws docs/images/triangulation-geometry.png: the triangulation sensor in its x-z plane
(docs/triangulation.md). Run from the repository: python3 docs/figures/triangulation_geometry.py"""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

B, b, theta, phi = 100.0, 25.0, np.radians(22.0), np.radians(6.0)
S = (B * np.cos(theta) + b * np.sin(theta)) / np.sin(theta + phi)
P = np.array([S * np.sin(phi), S * np.cos(phi)])
M = np.array([B, b])
fig, ax = plt.subplots(figsize=(6.4, 6.0), dpi=110)
ax.plot([0, 0], [-10, P[1] + 30], color="0.75", lw=0.8, ls="--")  # optical axis
ax.plot([M[0], M[0]], [M[1] - 10, P[1] + 30], color="0.75", lw=0.8, ls="--")
ax.plot([0, P[0]], [0, P[1]], color="tab:blue", lw=1.6)  # camera ray
ax.plot([M[0], P[0]], [M[1], P[1]], color="tab:red", lw=1.6)  # light plane (edge-on)
ax.plot([0, M[0]], [0, 0], color="k", lw=1.0)
ax.plot([M[0], M[0]], [0, M[1]], color="k", lw=1.0, ls=":")
f = 14.0
ax.plot([-12, 12], [f, f], color="tab:blue", lw=2.5)  # image plane (drawn in front)
xp = f * np.tan(phi)
ax.plot([xp], [f], "o", color="tab:blue", ms=4)
ax.annotate("x_plane", (xp, f), (xp + 4, f - 11), fontsize=9, color="tab:blue",
            arrowprops=dict(arrowstyle="-", color="tab:blue", lw=0.6))
ax.plot(*P, "o", color="k", ms=5)
ax.text(P[0] + 3, P[1] + 3, "P (lit point)", fontsize=10)
ax.text(-2, -10, "C (optical centre)", fontsize=9, ha="right")
ax.text(M[0] + 2, M[1] - 4, "mirror axis (B, b)", fontsize=9)
ax.text(B / 2, -9, "B", fontsize=11, ha="center")
ax.text(M[0] + 2, b / 2 - 2, "b", fontsize=11)
ax.text(-16, f - 1, "f", fontsize=11)
for centre, start, end, label, r in ((np.zeros(2), 90 - np.degrees(phi), 90, "phi", 38.0),
                                     (M, 90, 90 + np.degrees(theta), "theta", 34.0)):
    a = np.radians(np.linspace(start, end, 30))
    ax.plot(centre[0] + r * np.cos(a), centre[1] + r * np.sin(a), color="0.3", lw=0.8)
    mid = np.radians((start + end) / 2)
    ax.text(centre[0] + (r + 6) * np.cos(mid) - 4, centre[1] + (r + 6) * np.sin(mid), label, fontsize=10)
ax.text(P[0] / 2 - 14, P[1] / 2, "S", fontsize=12, color="tab:blue")
ax.set_aspect("equal")
ax.set_xlabel("x (towards increasing image column)")
ax.set_ylabel("z (optical axis)")
ax.set_title("S = (B cos theta + b sin theta) / sin(theta + phi)   (11.8)", fontsize=10)
ax.set_xlim(-60, B + 45)
ax.set_ylim(-15, P[1] + 35)
fig.tight_layout()
out = Path(__file__).resolve().parent.parent / "images" / "triangulation-geometry.png"
fig.savefig(out)
print(out)
