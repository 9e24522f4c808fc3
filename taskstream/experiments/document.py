"""The report as a list of blocks (headings, paragraphs, tables, images), and its two
renderings, Markdown and HTML, so that every section is written once for both."""

from __future__ import annotations

import html
import re
from dataclasses import dataclass


@dataclass(frozen=True)
class Block:
    kind: str
    """"h1", "h2", "h3", "p", "table" or "img"."""
    text: str = ""
    header: tuple[str, ...] = ()
    rows: tuple[tuple[str, ...], ...] = ()


def table(header, rows) -> Block:
    return Block("table", header=tuple(header), rows=tuple(tuple(r) for r in rows))


def render_markdown(blocks: list[Block]) -> str:
    out = []
    for b in blocks:
        if b.kind in ("h1", "h2", "h3"):
            out.append("#" * int(b.kind[1]) + " " + b.text)
        elif b.kind == "p":
            out.append(b.text)
        elif b.kind == "img":
            out.append(f"![{b.header[0] if b.header else ''}]({b.text})")
        elif b.kind == "table":
            cells = [[c.replace("|", "\\|") for c in row] for row in (b.header, *b.rows)]
            out.append("| " + " | ".join(cells[0]) + " |")
            out.append("|" + "|".join("---" for _ in b.header) + "|")
            out.extend("| " + " | ".join(row) + " |" for row in cells[1:])
        out.append("")
    return "\n".join(out)


_CSS = (
    "body{font-family:system-ui,sans-serif;max-width:75em;margin:2em auto;padding:0 1em}"
    "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #ccc;padding:.3em .6em;"
    "text-align:right}th{background:#f3f3f3}td:first-child,th:first-child{text-align:left}"
    "img{max-width:100%}"
)


_LINK = re.compile(r"\[([^\]]+)\]\(([^)\s]+)\)")


def _cell_html(text: str) -> str:
    """A table cell; one that is exactly a Markdown link [text](path) becomes a link."""
    match = _LINK.fullmatch(text)
    if match is None:
        return html.escape(text)
    return f'<a href="{html.escape(match[2])}">{html.escape(match[1])}</a>'


def render_html(blocks: list[Block], title: str) -> str:
    e = html.escape
    out = [
        "<!DOCTYPE html>",
        f'<html lang="en"><head><meta charset="utf-8"><title>{e(title)}</title>',
        f"<style>{_CSS}</style></head><body>",
    ]
    for b in blocks:
        if b.kind in ("h1", "h2", "h3"):
            out.append(f"<{b.kind}>{e(b.text)}</{b.kind}>")
        elif b.kind == "p":
            out.append(f"<p>{e(b.text)}</p>")
        elif b.kind == "img":
            alt = b.header[0] if b.header else ""
            out.append(f'<figure><img src="{e(b.text)}" alt="{e(alt)}"></figure>')
        elif b.kind == "table":
            out.append("<table><thead><tr>" + "".join(f"<th>{e(c)}</th>" for c in b.header))
            out.append("</tr></thead><tbody>")
            for row in b.rows:
                out.append("<tr>" + "".join(f"<td>{_cell_html(c)}</td>" for c in row) + "</tr>")
            out.append("</tbody></table>")
    out.append("</body></html>")
    return "\n".join(out)
