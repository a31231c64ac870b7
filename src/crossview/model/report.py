"""The report of a modeling run: what each view did and what the model is after the last."""

from __future__ import annotations

__all__ = ["view_record", "fuse_report"]

#: Version of the report's JSON shape ("crossview-fuse-report").
REPORT_VERSION = 1


def view_record(name: str, summary, model) -> dict:
    """One view's line of the report, from its :class:`~crossview.model.UpdateSummary`."""
    return {"view": name, "skipped": summary.skipped, "extract_s": summary.seconds_extract,
            "fuse_s": summary.seconds_fuse, "points": summary.points_added, "gaps_closed": summary.gaps_closed,
            "completeness": summary.completeness, "gaps": len(model.gaps())}


def fuse_report(model, views: list, load_s: float = 0.0, mesh=None, mesh_path=None, mesh_s=None,
                exact_volume: float | None = None) -> dict:
    """The report (plain data, JSON-ready) of a run that fused ``views`` (records from
    :func:`view_record`) into ``model``; with the mesh written, and the exact volume of a
    simulated scene between the end planes when known."""
    report = {"format": "crossview-fuse-report", "version": REPORT_VERSION, "units": model.units,
              "planes": len(model), "views": views, "complete": model.complete, "completeness": model.completeness,
              "closed_planes": model.closed_planes, "gaps": len(model.gaps()), "volume": model.volume,
              "volume_bounds": list(model.volume_bounds), "load_s": load_s}
    if mesh is not None:
        closed = bool(mesh.is_watertight)
        # an open mesh (the seen surface of an incomplete model) encloses no volume
        report.update(mesh=str(mesh_path), mesh_watertight=closed, mesh_triangles=len(mesh.faces),
                      mesh_volume=float(mesh.volume) if closed else None, mesh_s=mesh_s,
                      surface_area=float(mesh.area))
    if exact_volume is not None:
        report["exact_volume"] = exact_volume
        if model.volume is not None:
            report["volume_error"] = model.volume / exact_volume - 1
    return report
