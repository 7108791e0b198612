"""The one template of the studies' offline HTML reports: a self-contained page (head, style,
title, sections, PNG figures embedded with a caption each, tables) and the subset of
markdown the reports write, as HTML. Every text given here is escaped, except the HTML
fragments a page is built of (``sections``)."""

from __future__ import annotations

import base64
import html
from collections.abc import Callable, Iterable, Mapping, Sequence

__all__ = ["STYLE", "figure", "figures", "markdown_html", "page", "table"]

STYLE = """body { font-family: sans-serif; max-width: 1200px; margin: 2em auto; color: #222; }
table { border-collapse: collapse; margin: 0.5em 0 1.5em; font-size: 0.85em; }
td, th { border: 1px solid #bbb; padding: 3px 6px; text-align: right; }
td:first-child, th:first-child { text-align: left; }
img { max-width: 100%; } figure { margin: 1.5em 0; }
figcaption { font-size: 0.9em; color: #333; max-width: 60em; }"""
"""The style sheet every report shares (a page may add rules)."""


def page(title: str, heading: str, sections: Iterable[str], style: str = "") -> str:
    """A whole HTML page: ``title`` (the browser's), ``heading`` (the one ``<h1>``), then the
    ``sections`` (HTML fragments, in order); ``style``: rules added to :data:`STYLE`."""
    css = STYLE + ("\n" + style if style else "")
    body = "\n".join(s for s in sections if s)
    title, heading = html.escape(title, quote=False), html.escape(heading, quote=False)
    return (f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8"><title>{title}</title>'
            f"\n<style>\n{css}\n</style></head><body>\n<h1>{heading}</h1>\n{body}\n"
            "</body></html>\n")  # fmt: skip


def figure(name: str, png: bytes, caption: str) -> str:
    """One PNG embedded in the page (``name`` its alternative text) with its caption."""
    data = base64.b64encode(png).decode()
    return (f"<figure><img alt='{html.escape(name)}' src='data:image/png;base64,{data}'>"
            f"<figcaption>{html.escape(caption)}</figcaption></figure>")  # fmt: skip


def figures(pngs: Mapping[str, bytes], caption: Callable[[str], str]) -> str:
    """Every figure of ``pngs`` (name -> PNG), in order, with ``caption(name)``."""
    return "".join(figure(name, png, caption(name)) for name, png in pngs.items())


def table(rows: Iterable[Sequence[object]], head: Sequence[str] | None = None,
          css_class: str | None = None) -> str:  # fmt: skip
    """An HTML table of ``rows`` (each cell as text, escaped) under the header ``head``."""
    cls = f" class='{css_class}'" if css_class else ""
    out = [f"<table{cls}>"]
    if head is not None:
        out.append("<tr>" + "".join(f"<th>{html.escape(str(c))}</th>" for c in head) + "</tr>")
    for row in rows:
        out.append("<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in row) + "</tr>")
    return "".join(out) + "</table>"


def markdown_html(md: str, bold_heading: int | None = None) -> str:
    """The ``#`` to ``######`` headings (``<h1>`` to ``<h6>``), ``|`` tables (the first row the
    header) and other lines (as paragraphs) of a markdown text as HTML (the subset the reports
    write). With ``bold_heading``, a line that is all bold (``**text**``) is a heading of that
    level."""
    out, in_table = [], False

    def close() -> None:
        nonlocal in_table
        if in_table:
            out.append("</table>")
            in_table = False

    for line in md.splitlines():
        hashes = len(line) - len(line.lstrip("#"))
        bold = bold_heading is not None and len(line) > 4 and line[:2] == line[-2:] == "**"
        if 1 <= hashes <= 6 and line[hashes : hashes + 1] == " ":
            close()
            out.append(f"<h{hashes}>{html.escape(line[hashes + 1 :])}</h{hashes}>")
        elif bold:
            close()
            out.append(f"<h{bold_heading}>{html.escape(line[2:-2])}</h{bold_heading}>")
        elif line.startswith("|---"):
            continue
        elif line.startswith("|"):
            cells = [html.escape(c.strip()) for c in line.strip().strip("|").split("|")]
            tag = "th" if not in_table else "td"
            if not in_table:
                out.append("<table>")
                in_table = True
            out.append("<tr>" + "".join(f"<{tag}>{c}</{tag}>" for c in cells) + "</tr>")
        else:
            close()
            if line.strip():
                out.append(f"<p>{html.escape(line)}</p>")
    close()
    return "\n".join(out)
