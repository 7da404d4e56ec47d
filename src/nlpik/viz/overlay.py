"""Text that stays inside the picture: a caption at the top left and a legend of the goals at the
top right, each a 2D text actor in pixels whose font shrinks until its box fits its place.

:func:`text_boxes` gives the pixel box (x0, x1, y0, y1), measured by VTK itself, of every visible
text actor of a renderer — what the tests hold against the image's edges.
"""

from __future__ import annotations

MARGIN = 6  # [px] from the image's edges


def text_actor(renderer, size: int, color=(0.1, 0.1, 0.1), right: bool = False):
    """A vtkTextActor in display coordinates, added to ``renderer`` (a vtkRenderer)."""
    from vtkmodules.vtkRenderingCore import vtkTextActor

    actor = vtkTextActor()
    prop = actor.GetTextProperty()
    prop.SetFontSize(int(size))
    prop.SetColor(*color)
    prop.SetVerticalJustificationToTop()
    prop.SetBackgroundColor(1.0, 1.0, 1.0)  # a light box: legible over the scene
    prop.SetBackgroundOpacity(0.75)
    if right:
        prop.SetJustificationToRight()
    else:
        prop.SetJustificationToLeft()
    renderer.AddViewProp(actor)
    return actor


def box(actor, renderer) -> tuple[float, float, float, float]:
    """(x0, x1, y0, y1) [px] of ``actor``'s text, y up from the bottom (VTK's own measure)."""
    b = [0.0, 0.0, 0.0, 0.0]
    actor.GetBoundingBox(renderer, b)  # relative to the actor's anchor
    x, y = actor.GetPosition()
    return (b[0] + x, b[1] + x, b[2] + y, b[3] + y)


def fit(actor, renderer, width: float, height: float, largest: int, smallest: int = 7) -> None:
    """Set the largest font (from ``largest`` down to ``smallest``) whose box is at most
    ``width`` × ``height`` pixels."""
    prop = actor.GetTextProperty()
    for size in range(int(largest), smallest - 1, -1):
        prop.SetFontSize(size)
        x0, x1, y0, y1 = box(actor, renderer)
        if x1 - x0 <= width and y1 - y0 <= height:
            return


def text_boxes(renderer) -> list[tuple[str, tuple[float, float, float, float]]]:
    """(text, box) of every visible vtkTextActor with text in ``renderer``."""
    from vtkmodules.vtkRenderingCore import vtkTextActor

    out = []
    props = renderer.GetViewProps()
    props.InitTraversal()
    for _ in range(props.GetNumberOfItems()):
        p = props.GetNextProp()
        if isinstance(p, vtkTextActor) and p.GetVisibility() and (p.GetInput() or "").strip():
            out.append((p.GetInput(), box(p, renderer)))
    return out
