"""Text that stays inside the picture and off the scene: a caption in a band at the top left, the
goals' legend and the joint colours' key in a side panel at the right, each a 2D text actor in
pixels whose font shrinks until its box fits its place.  :class:`Layout` says where those places
are and how the camera is set so that the scene is drawn in the rest of the image only.

:func:`text_boxes` gives the pixel box (x0, x1, y0, y1), measured by VTK itself, of every visible
text actor of a renderer — what the tests hold against the image's edges.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

MARGIN = 6  # [px] from the image's edges
#: Width of the side panel [fraction of the image's width]: with a goal legend, with the key only.
PANEL, KEY_PANEL = 0.3, 0.2


@dataclass(frozen=True)
class Layout:
    """Where the scene and the text go in a ``width`` × ``height`` image: the side panel of
    ``panel`` px at the right (legend and key), the band of ``top`` px at the top (caption), the
    scene in the rest.  The camera draws the scene there: a pose framed for :attr:`aspect` is
    given :meth:`view_angle` and :meth:`window_center`."""

    width: int
    height: int
    panel: int = 0
    top: int = 0

    @classmethod
    def of(cls, size, legend: bool, key: bool, caption_font: int) -> Layout:
        """The layout of an image of ``size`` with a goal ``legend`` and/or the joint ``key``
        (no panel without either) and a caption band for a font of ``caption_font`` px."""
        w, h = (int(v) for v in size)
        frac = PANEL if legend else KEY_PANEL if key else 0.0
        top = caption_font + 2 * MARGIN + 4 if legend or key else 0
        return cls(w, h, int(round(frac * w)), min(top, h // 4))

    @property
    def scene(self) -> tuple[int, int]:
        """(width, height) [px] of the scene's part of the image."""
        return self.width - self.panel, self.height - self.top

    @property
    def aspect(self) -> float:
        """Width / height of the scene's part."""
        w, h = self.scene
        return w / h

    def view_angle(self, angle: float) -> float:
        """The camera's vertical view angle [deg] over the whole image for ``angle`` over the
        scene's part."""
        half = math.radians(angle) / 2
        return math.degrees(2 * math.atan(math.tan(half) * self.height / self.scene[1]))

    def window_center(self) -> tuple[float, float]:
        """The camera's window centre (VTK's viewport coordinates, [-1, 1] each way) that puts
        the focal point at the centre of the scene's part (left of the panel, below the band)."""
        w, h = self.scene  # VTK moves the image by minus the centre given
        return 1.0 - w / self.width, 1.0 - h / self.height

    @property
    def panel_box(self) -> tuple[float, float, float, float]:
        """(x0, x1, y0, y1) [px] inside which the panel's text goes, margins off."""
        return (self.width - self.panel + MARGIN, self.width - MARGIN, MARGIN, self.height - MARGIN)


def backdrop(renderer, layout: Layout) -> None:
    """Paint the side panel white over the scene (the ground grid runs under it) with a grey
    line at its left edge: 2D actors in pixels, drawn before the text."""
    if not layout.panel:
        return
    from vtkmodules.vtkCommonCore import vtkPoints
    from vtkmodules.vtkCommonDataModel import vtkCellArray, vtkPolyData
    from vtkmodules.vtkRenderingCore import vtkActor2D, vtkPolyDataMapper2D

    x, w, h = layout.width - layout.panel, layout.width, layout.height
    for corners, color in (
        (((x, 0), (w, 0), (w, h), (x, h)), (1.0, 1.0, 1.0)),
        (((x, 0), (x + 1, 0), (x + 1, h), (x, h)), (0.8, 0.8, 0.8)),
    ):
        pts, cells = vtkPoints(), vtkCellArray()
        for cx, cy in corners:
            pts.InsertNextPoint(cx, cy, 0.0)
        cells.InsertNextCell(4)
        for i in range(4):
            cells.InsertCellPoint(i)
        poly = vtkPolyData()
        poly.SetPoints(pts)
        poly.SetPolys(cells)
        mapper = vtkPolyDataMapper2D()
        mapper.SetInputData(poly)
        actor = vtkActor2D()
        actor.SetMapper(mapper)
        actor.GetProperty().SetColor(*color)
        renderer.AddViewProp(actor)


def stack(actors, renderer, area, largest: int, top: bool = True) -> float:
    """Place ``actors`` (left-justified) one below the other in ``area`` = (x0, x1, y0, y1) [px],
    from its top (or so that the last ends at its bottom), in one font, the largest from
    ``largest`` down to 7 at which every line fits the width and all of them the height.
    Returns the height they take [px]."""
    x0, x1, y0, y1 = area
    for font in range(int(largest), 6, -1):
        boxes = []
        for t in actors:
            t.GetTextProperty().SetFontSize(font)
            boxes.append(box(t, renderer))
        heights = [b[3] - b[2] for b in boxes]
        total = sum(heights) + 2 * (len(actors) - 1)
        if total <= y1 - y0 and max(b[1] - b[0] for b in boxes) <= x1 - x0:
            break
    y = y1 if top else y0 + total
    for t, h in zip(actors, heights, strict=True):
        t.SetPosition(x0, y)
        y -= h + 2
    return total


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
