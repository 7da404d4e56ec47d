"""A self-contained, offline, interactive 3D view of a pose, a solve or a clip: one HTML file.

The scene is drawn as for a picture (:class:`~nlpik.viz.image.Renderer`: meshes or sticks, goal
markers in their state's colour), serialised the way trame-vtk serialises a render window for
vtk.js, and embedded with trame-vtk's standalone vtk.js viewer (``trame_vtk.tools``) into a page
that needs no server and no network: rotate, pan and zoom with the mouse.  A clip is drawn at
its last frame with the path of each goal site (or of the figure's first sites) over the whole
clip.  The title and the goals' legend are plain HTML above the canvas.

Needs the ``view3d`` extra (trame-vtk).  The viewer's favicon links, which point at a web site,
are replaced by an empty data URL, so opening the file makes no request at all.
"""

from __future__ import annotations

import html
import io
import json
import zipfile
from pathlib import Path

import numpy as np

from nlpik.files import atomic_path
from nlpik.goals.marker import format_errors
from nlpik.viz.backend import VizError

_FAVICON = "https://kitware.github.io/vtk-js/icon/favicon-${t}x${t}.png"


def _scene_zip(render_window, renderer) -> bytes:
    """The render window as trame-vtk's standalone scene (index.json in a zip)."""
    from trame_vtk.modules.vtk.serializers import (
        SynchronizationContext,
        extract_array_hash,
        initialize_serializers,
        reference_id,
        serialize,
    )

    initialize_serializers()
    ctx = SynchronizationContext()
    ctx.set_ignore_last_dependencies(True)
    camera = renderer.GetActiveCamera()
    view = serialize(None, render_window, reference_id(render_window), ctx, 1)
    view["extra"] = {
        "vtkRefId": reference_id(render_window),
        "centerOfRotation": camera.GetFocalPoint(),
        "camera": reference_id(camera),
    }
    hashes = {
        e["hash"]: dict(**e, content=ctx.get_cached_data_array(e["hash"], False))
        for e in extract_array_hash(view)
    }
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "a") as z:
        z.writestr(
            "index.json", json.dumps({"hashes": hashes, "scene": view}), zipfile.ZIP_DEFLATED
        )
    return buf.getvalue()


def write_view_html(
    figure,
    path: str | Path,
    q=None,
    goals=None,
    frames=None,
    title: str | None = None,
    size=(960, 720),
    tolerances: dict | None = None,
) -> Path:
    """Write the interactive view of ``figure`` at ``q`` (default: rest) with ``goals``, or of a
    clip's ``frames`` (N, dof), to ``path`` (.html); returns the path."""
    try:
        from trame_vtk.tools.vtksz2html import write_html
    except ImportError:
        raise VizError("the 3D view needs trame-vtk: pip install 'nlpik[view3d]'") from None
    from nlpik.kinematics import kinematics
    from nlpik.viz.backend import pyvista
    from nlpik.viz.image import Renderer

    path = Path(path)
    if path.suffix.lower() != ".html":
        raise VizError(f"{path}: the 3D view is written as .html; got {path.suffix!r}")
    qs = None if frames is None else figure.check_q(np.atleast_2d(np.asarray(frames, float)))
    q = figure.check_q(qs[-1] if qs is not None else (figure.rest if q is None else q))
    with Renderer(figure, size, goals, poses=q if qs is None else qs, tolerances=tolerances) as r:
        r.draw(q)
        if qs is not None and len(qs) > 1:
            sites = [g.site for g, _ in r.pairs if g.site] or [s.name for s in figure.sites[:4]]
            S, _ = kinematics(figure).sites(qs)
            for site in dict.fromkeys(sites):
                trail = pyvista().lines_from_points(S[:, figure.site_index[site]])
                r.plotter.add_mesh(trail, color="#7f7f7f", line_width=3)
        r.render()
        data = _scene_zip(r.plotter.ren_win, r.plotter.renderer)
        legend = [
            (g.name, format_errors(e) or g.kind, met)
            for (g, _), (e, met) in zip(r.pairs, r.status, strict=True)
        ]
    head = _overlay(title or figure.name, legend)
    page = io.StringIO()
    write_html(data, page)
    text = page.getvalue().replace(_FAVICON, "data:,").replace("<body>", "<body>" + head, 1)
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return path


def _overlay(title: str, legend: list[tuple[str, str, bool]]) -> str:
    """The title and the goals' legend as an HTML block over the top of the page."""
    rows = "".join(
        f'<div style="color:{"#00802f" if met else "#b30085"}">{html.escape(name)}: '
        f"{html.escape(err)}</div>"
        for name, err, met in legend
    )
    key = "<div style='color:#444'>goals (green met, magenta missed)</div>" if legend else ""
    return (
        '<div id="nlpik-title" style="position:fixed;top:6px;left:8px;right:8px;z-index:10;'
        'font:14px sans-serif;pointer-events:none;display:flex;justify-content:space-between">'
        f"<div><b>{html.escape(title)}</b></div><div style='text-align:right;"
        f"background:rgba(255,255,255,0.75)'>{key}{rows}</div></div>"
    )
