"""The blocks a report is made of, and their two renderings, Markdown and HTML.

:func:`reports.document.document` turns the data model into one list of blocks;
:func:`markdown_of` and :func:`html_of` draw that same list, so both renderings hold
the same headings, paragraphs, tables and figures, in the same order.

Text is plain; a span between backticks is code (``certify tune``), rendered as
such in both. Markdown escapes ``|`` and ``*`` so that table cells and products
such as ``phi*`` survive; HTML escapes everything.
"""

from __future__ import annotations

import base64
import html
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass

__all__ = ["Heading", "Paragraph", "Bullets", "Table", "Image", "Block", "markdown_of", "html_of", "STATUS_CLASSES"]

STATUS_CLASSES = ("certified", "refuted", "sampled", "uncertified", "not_applicable", "confirmed", "corrected")


@dataclass(frozen=True)
class Heading:
    level: int  # 1 = the title
    text: str
    anchor: str = ""


@dataclass(frozen=True)
class Paragraph:
    text: str


@dataclass(frozen=True)
class Bullets:
    """A list; each item is ``(lead, text)``, the lead (a status, a name) drawn in bold, or empty."""

    items: tuple[tuple[str, str], ...]


@dataclass(frozen=True)
class Table:
    """``header`` and ``rows`` of cell texts; cells of the ``status`` columns are coloured by their status."""

    header: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]
    status: tuple[int, ...] = ()


@dataclass(frozen=True)
class Image:
    title: str
    file: str
    caption: str


Block = Heading | Paragraph | Bullets | Table | Image

_CODE = re.compile(r"`([^`]+)`")


def _md(text: str) -> str:
    """Markdown-escape ``|`` and ``*`` outside code spans."""
    parts = _CODE.split(text)
    return "".join(f"`{p}`" if i % 2 else p.replace("|", r"\|").replace("*", r"\*") for i, p in enumerate(parts))


def markdown_of(blocks: Sequence[Block]) -> str:
    out: list[str] = []
    for b in blocks:
        if isinstance(b, Heading):
            out += ["#" * b.level + " " + _md(b.text), ""]
        elif isinstance(b, Paragraph):
            out += [_md(b.text), ""]
        elif isinstance(b, Bullets):
            out += [f"- **{_md(lead)}**: {_md(text)}" if lead else f"- {_md(text)}" for lead, text in b.items] + [""]
        elif isinstance(b, Table):
            out.append("| " + " | ".join(_md(h) for h in b.header) + " |")
            out.append("|" + " --- |" * len(b.header))
            out += ["| " + " | ".join(_md(c) for c in row) + " |" for row in b.rows]
            out.append("")
        elif isinstance(b, Image):
            out += [f"![{_md(b.title)}]({b.file})", "", _md(b.caption), ""]
    return "\n".join(out).rstrip("\n") + "\n"


def _h(text: str) -> str:
    """HTML-escape, then turn backtick spans into ``<code>``."""
    return _CODE.sub(r"<code>\1</code>", html.escape(text))


def _cell(text: str, tag: str, status: bool) -> str:
    cls = f" class='{text}'" if status and text in STATUS_CLASSES else ""
    return f"<{tag}{cls}>{_h(text)}</{tag}>"


STYLE = (
    "body{font-family:system-ui,sans-serif;max-width:72em;margin:auto;padding:1em;line-height:1.45}"
    "table{border-collapse:collapse;margin:.5em 0}td,th{border:1px solid #ccc;padding:.2em .5em;vertical-align:top}"
    "th{background:#f3f3f3}code{background:#f3f3f3;padding:0 .2em}figure{margin:1em 0}img{max-width:100%}"
    ".certified,.confirmed{color:#060}.refuted{color:#a00}.sampled{color:#005}.uncertified{color:#a60}"
    ".not_applicable{color:#777}.corrected{color:#505}li{margin:.3em 0}"
)


def html_of(blocks: Sequence[Block], image_data: Callable[[str], bytes]) -> str:
    """A self-contained page: ``image_data(file)`` gives each figure's PNG bytes, embedded as a data URI."""
    title = next((b.text for b in blocks if isinstance(b, Heading) and b.level == 1), "report")
    parts = [
        "<!doctype html>",
        "<html lang='en'><head><meta charset='utf-8'>",
        "<meta name='viewport' content='width=device-width, initial-scale=1'>",
        "<link rel='icon' href='data:,'>",  # no favicon request
        f"<title>{html.escape(title)}</title><style>{STYLE}</style></head><body>",
    ]
    for b in blocks:
        if isinstance(b, Heading):
            anchor = f" id='{html.escape(b.anchor)}'" if b.anchor else ""
            parts.append(f"<h{b.level}{anchor}>{_h(b.text)}</h{b.level}>")
        elif isinstance(b, Paragraph):
            parts.append(f"<p>{_h(b.text)}</p>")
        elif isinstance(b, Bullets):
            items = "".join(
                f"<li><b{_status_class(lead)}>{_h(lead)}</b>: {_h(text)}</li>" if lead else f"<li>{_h(text)}</li>"
                for lead, text in b.items
            )
            parts.append(f"<ul>{items}</ul>")
        elif isinstance(b, Table):
            head = "".join(_cell(h, "th", False) for h in b.header)
            rows = "".join(
                "<tr>" + "".join(_cell(c, "td", i in b.status) for i, c in enumerate(row)) + "</tr>" for row in b.rows
            )
            parts.append(f"<table><thead><tr>{head}</tr></thead><tbody>{rows}</tbody></table>")
        elif isinstance(b, Image):
            data = base64.b64encode(image_data(b.file)).decode()
            parts.append(
                f"<figure><img alt='{html.escape(b.title, quote=True)}' src='data:image/png;base64,{data}'>"
                f"<figcaption><b>{_h(b.title)}</b>. {_h(b.caption)}</figcaption></figure>"
            )
    parts.append("</body></html>")
    return "\n".join(parts) + "\n"


def _status_class(lead: str) -> str:
    return f" class='{lead}'" if lead in STATUS_CLASSES else ""
