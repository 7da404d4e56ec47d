"""A report as a list of blocks, rendered to Markdown (images as files beside it) or to one
self-contained HTML page (images embedded as base64 data URIs).  :class:`Details` folds blocks
away (``<details>``, which GitHub's Markdown renders too).

Text in blocks is plain; a span in backticks is code.  Renderers escape everything else.
"""

from __future__ import annotations

import base64
import html
import re
from dataclasses import dataclass, field


@dataclass
class Heading:
    """A section heading of ``level`` (1 is the title)."""

    level: int
    text: str


@dataclass
class Paragraph:
    """A paragraph of text."""

    text: str


@dataclass
class Note:
    """A remark the reader should not miss (a skipped plot, a partial run)."""

    text: str


@dataclass
class Bullets:
    """A bulleted list, one item per entry."""

    items: list[str]


@dataclass
class Table:
    """``columns`` headers and ``rows`` of cell text; ``numeric`` columns are right-aligned."""

    columns: list[str]
    rows: list[list[str]]
    caption: str = ""
    numeric: set[int] = field(default_factory=set)


@dataclass
class Image:
    """A plot saved as ``<name>.png`` (and ``<name>.svg``) beside the report."""

    name: str
    alt: str
    png: bytes
    caption: str = ""
    svg: bytes | None = None


@dataclass
class Details:
    """Blocks folded under a one-line ``summary``, open on request (no images: the writer saves
    only the top-level ones)."""

    summary: str
    blocks: list


Block = Heading | Paragraph | Note | Bullets | Table | Image | Details


# ---- Markdown --------------------------------------------------------------------------------
def _md_cell(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def to_markdown(blocks: list[Block]) -> str:
    """Markdown text; images are referenced as ``<name>.png`` (relative to the report)."""
    out: list[str] = []
    for b in blocks:
        if isinstance(b, Heading):
            out.append("#" * b.level + " " + b.text)
        elif isinstance(b, Paragraph):
            out.append(b.text)
        elif isinstance(b, Note):
            out.append("> **Note.** " + b.text)
        elif isinstance(b, Bullets):
            out.append("\n".join(f"- {item}" for item in b.items))
        elif isinstance(b, Table):
            lines = [
                "| " + " | ".join(_md_cell(c) for c in b.columns) + " |",
                "|"
                + "|".join("---:" if i in b.numeric else ":---" for i in range(len(b.columns)))
                + "|",
            ]
            lines += ["| " + " | ".join(_md_cell(c) for c in row) + " |" for row in b.rows]
            out.append("\n".join(lines))
            if b.caption:
                out.append(b.caption)
        elif isinstance(b, Image):
            text = f"![{b.alt}]({b.name}.png)"
            tail = [b.caption] if b.caption else []
            if b.svg is not None:
                tail.append(f"(Also as [SVG]({b.name}.svg).)")
            out.append(text + ("\n\n" + " ".join(tail) if tail else ""))
        elif isinstance(b, Details):
            # blank lines around the body, so GitHub renders the Markdown inside the HTML element
            out.append(
                f"<details>\n<summary>{html.escape(b.summary)}</summary>\n\n"
                + to_markdown(b.blocks)
                + "\n</details>"
            )
        else:  # pragma: no cover - the Block union is closed
            raise TypeError(f"unknown block {b!r}")
    return "\n\n".join(out) + "\n"


# ---- HTML ------------------------------------------------------------------------------------
_CSS = """
body { font-family: system-ui, -apple-system, 'Segoe UI', sans-serif; max-width: 1100px;
       margin: 2em auto; padding: 0 1em; color: #222; line-height: 1.45; }
table { border-collapse: collapse; margin: 0.6em 0 0.3em; font-size: 0.9em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.6em; vertical-align: top; }
th { background: #f2f2f2; } td.num { text-align: right; font-variant-numeric: tabular-nums; }
figure { margin: 1em 0; } figure img { max-width: 100%; }
figcaption, .caption { font-size: 0.9em; color: #444; }
.note { border-left: 4px solid #e0a000; background: #fff8e6; padding: 0.4em 0.8em; }
code { background: #f4f4f4; padding: 0 0.2em; }
"""


def _inline(text: str) -> str:
    """Escaped HTML with `code` spans."""
    parts = re.split(r"`([^`]*)`", str(text))
    return "".join(
        f"<code>{html.escape(p)}</code>" if i % 2 else html.escape(p) for i, p in enumerate(parts)
    )


def _slug(text: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-")


def to_html(blocks: list[Block], title: str) -> str:
    """One self-contained HTML page: inline CSS, PNGs embedded as ``data:image/png;base64``."""
    return (
        '<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
        f"<title>{html.escape(title)}</title>\n<style>{_CSS}</style>\n</head>\n<body>\n"
        + html_body(blocks)
        + "\n</body>\n</html>\n"
    )


def html_body(blocks: list[Block]) -> str:
    """The HTML of ``blocks``, one element per line (what :func:`to_html` puts in ``<body>``)."""
    body: list[str] = []
    for b in blocks:
        if isinstance(b, Heading):
            lvl = min(max(b.level, 1), 6)
            body.append(f'<h{lvl} id="{_slug(b.text)}">{_inline(b.text)}</h{lvl}>')
        elif isinstance(b, Paragraph):
            body.append(f"<p>{_inline(b.text)}</p>")
        elif isinstance(b, Note):
            body.append(f'<p class="note"><strong>Note.</strong> {_inline(b.text)}</p>')
        elif isinstance(b, Bullets):
            body.append("<ul>" + "".join(f"<li>{_inline(i)}</li>" for i in b.items) + "</ul>")
        elif isinstance(b, Table):
            head = "".join(f"<th>{_inline(c)}</th>" for c in b.columns)
            rows = "".join(
                "<tr>"
                + "".join(
                    f'<td class="num">{_inline(c)}</td>'
                    if i in b.numeric
                    else f"<td>{_inline(c)}</td>"
                    for i, c in enumerate(row)
                )
                + "</tr>"
                for row in b.rows
            )
            body.append(f"<table><thead><tr>{head}</tr></thead><tbody>{rows}</tbody></table>")
            if b.caption:
                body.append(f'<p class="caption">{_inline(b.caption)}</p>')
        elif isinstance(b, Image):
            data = base64.b64encode(b.png).decode("ascii")
            cap = f"<figcaption>{_inline(b.caption)}</figcaption>" if b.caption else ""
            body.append(
                f'<figure><img alt="{html.escape(b.alt)}" '
                f'src="data:image/png;base64,{data}">{cap}</figure>'
            )
        elif isinstance(b, Details):
            body.append(
                f"<details><summary>{_inline(b.summary)}</summary>\n{html_body(b.blocks)}\n</details>"
            )
        else:  # pragma: no cover
            raise TypeError(f"unknown block {b!r}")
    return "\n".join(body)
