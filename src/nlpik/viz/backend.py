"""Where pyvista draws: off screen through EGL (or OSMesa) by default, on a display for ``drag``.

VTK's wheels (9.4 and later) choose a render window at run time: an X window when there is a
display, else EGL, else OSMesa.  Without a display nlpik asks for EGL directly
(``VTK_DEFAULT_OPENGL_WINDOW=vtkEGLRenderWindow``), so VTK does not first try, and warn about,
an X server that is not there.  EGL needs the system libraries ``libEGL.so.1`` and a Mesa
driver (Debian/Ubuntu: ``libegl1 libegl-mesa0 libgl1-mesa-dri``; Fedora: ``mesa-libEGL
mesa-dri-drivers``); :func:`rendering_problem` says in one line what is missing.
"""

from __future__ import annotations

import os
from functools import lru_cache

from nlpik.errors import NlpikError


class VizError(NlpikError, RuntimeError):
    """Rendering is impossible here, or a rendering request is malformed (size, path, frames)."""


#: Debian packages that off-screen rendering through EGL needs (what ``make system-deps`` installs).
EGL_PACKAGES = ("libegl1", "libegl-mesa0", "libgl1-mesa-dri")


def has_display() -> bool:
    """Whether an X11 or Wayland display is set (``DISPLAY`` / ``WAYLAND_DISPLAY``)."""
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def prefer_offscreen() -> None:
    """Without a display, ask VTK for an EGL window (unless the user chose a window class)."""
    if not has_display():
        os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")


def pyvista():
    """The ``pyvista`` module, set up for off-screen use; a one-line :class:`VizError` if absent."""
    prefer_offscreen()
    try:
        import pyvista as pv
    except ImportError as exc:  # pragma: no cover - pyvista is a core dependency
        raise VizError(f"rendering needs pyvista (pip install pyvista): {exc}") from None
    return pv


def plotter(size: tuple[int, int], off_screen: bool = True):
    """A ``pyvista.Plotter`` of ``size`` (width, height) [px]: white background, one headlight.

    Software rendering pays per light and pixel: pyvista's five-light kit is slower.
    """
    pv = pyvista()
    width, height = check_size(size)
    pl = pv.Plotter(off_screen=off_screen, window_size=(width, height), lighting="none")
    pl.add_light(pv.Light(light_type="headlight"))
    pl.set_background("white")
    return pl


def check_size(size) -> tuple[int, int]:
    """(width, height) as two integers in 16..8192, or a :class:`VizError` naming the value."""
    try:
        w, h = (int(v) for v in size)
    except (TypeError, ValueError):
        raise VizError(f"size must be (width, height) in pixels; got {size!r}") from None
    if not (16 <= w <= 8192 and 16 <= h <= 8192) or (w, h) != tuple(size):
        raise VizError(f"size must be two integers from 16 to 8192 pixels; got {size!r}")
    return w, h


@lru_cache(maxsize=1)
def rendering_problem() -> str | None:
    """``None`` when an off-screen render works here, else why not (one line, with the fix).

    Renders one tiny frame the first time it is called (about 0.1 s) and remembers the answer.
    """
    try:
        pl = plotter((16, 16))
        pl.add_mesh(pyvista().Sphere(), color="red")
        img = pl.screenshot(return_img=True)
        pl.close()
    except VizError as exc:
        return str(exc)
    except Exception as exc:  # noqa: BLE001 - any VTK failure means "cannot render here"
        return (
            f"off-screen rendering failed ({type(exc).__name__}: {exc}); on Debian/Ubuntu install "
            f"{' '.join(EGL_PACKAGES)} (see the README's rendering section)"
        )
    if img is None or img.size == 0:
        return f"off-screen rendering produced no image; install {' '.join(EGL_PACKAGES)}"
    return None


def require_rendering() -> None:
    """Raise :class:`VizError` (one line) when off-screen rendering is impossible here."""
    problem = rendering_problem()
    if problem:
        raise VizError(problem)
