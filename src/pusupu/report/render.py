"""The report's Markdown as one standalone HTML page (markdown-it-py, CommonMark + GFM tables).

:func:`report_html` renders ``report.md`` with a maintained CommonMark parser (tables enabled,
raw HTML disabled) and rules of its own:

* a paragraph that starts with an image is a figure: ``<figure><img><figcaption>``, the image
  inlined as a ``data:`` URI read from the report folder, the rest of the paragraph (the
  caption, one line under the image in the Markdown) in the caption;
* every table cell but the first of a row is right-aligned (the numbers);
* every heading gets the ``id`` GitHub gives it (:func:`heading_slug`), so that the report's
  table of contents links work in ``index.html`` and in ``report.md`` on GitHub alike.

The report folder is self-contained: :func:`write_docs` renders the repository's
``docs/*.md`` into it as ``docs_NAME.html`` (links between them rewritten), and
:func:`link_docs` turns each bare mention of ``docs/NAME.md`` into a link to that file of the
folder (left as text when the repository's ``docs/`` is not there, e.g. an installed wheel).
"""

from __future__ import annotations

import base64
import html
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from markdown_it import MarkdownIt
from markdown_it.rules_core import StateCore
from markdown_it.token import Token

from ..errors import OutputError
from .plots import PAGE_MAX_WIDTH_PX

#: The repository's docs folder (next to ``src/``), when pusupu runs from a checkout.
DOCS_DIR = Path(__file__).resolve().parents[3] / "docs"
#: A bare ``docs/NAME.md`` (not already a link's text or target).
_DOC_MENTION = re.compile(r"(?<![\[/\w`])docs/([A-Za-z0-9_\-]+)\.md(?![\]\w`])")
#: A Markdown link's target that is another page of docs/ (``](NAME.md)`` or ``](NAME.md#x)``).
_DOC_LINK = re.compile(r"\]\(([A-Za-z0-9_\-]+)\.md(#[^)]*)?\)")

_STYLE = (
    f"body{{font-family:sans-serif;max-width:{PAGE_MAX_WIDTH_PX}px;margin:2em auto;"
    "padding:0 1em;line-height:1.45;color:#222}"
    "table{border-collapse:collapse;margin:1em 0;font-size:0.95em}"
    "td,th{border:1px solid #bbb;padding:2px 8px;text-align:right}"
    "td:first-child,th:first-child{text-align:left}th{background:#f2f2f2}"
    "figure{margin:1.5em 0}figure img{max-width:100%;height:auto;display:block}"
    "figcaption{font-size:0.95em;color:#333;margin-top:0.4em}"
    "code{background:#f4f4f4;padding:0 3px}"
    "pre{background:#f4f4f4;padding:0.5em;overflow-x:auto}"
)


def doc_page(name: str) -> str:
    """The file name of the rendered ``docs/NAME.md`` inside a report folder."""
    return f"docs_{name}.html"


def doc_pages(docs_dir: Path = DOCS_DIR) -> tuple[str, ...]:
    """The file names :func:`write_docs` writes (none when ``docs_dir`` is not there)."""
    return tuple(doc_page(p.stem) for p in sorted(docs_dir.glob("*.md")))


def heading_slug(text: str) -> str:
    """The anchor GitHub gives a heading: lower case, punctuation dropped, spaces to ``-``."""
    return re.sub(r"[^\w\- ]", "", text.strip().lower()).replace(" ", "-")


def link_docs(md: str, docs_dir: Path = DOCS_DIR) -> str:
    """``md`` with each bare ``docs/NAME.md`` of an existing file linked to its page here.

    The link target is the page :func:`write_docs` puts beside the report
    (``docs_NAME.html``), relative, so that the folder can be moved or copied whole.

    Args:
        md: Markdown text.
        docs_dir: The repository's docs folder.
    """
    def link(m: re.Match[str]) -> str:
        if not (docs_dir / f"{m.group(1)}.md").is_file():
            return m.group(0)
        return f"[{m.group(0)}]({doc_page(m.group(1))})"

    return _DOC_MENTION.sub(link, md)


def write_docs(folder: Path, docs_dir: Path = DOCS_DIR) -> list[Path]:
    """Render every ``docs_dir/*.md`` into ``folder`` as ``docs_NAME.html``.

    Links between the pages (``[x](NAME.md)`` and bare ``docs/NAME.md``) point at the rendered
    pages, so the folder reads offline and after a move.

    Returns:
        The pages written (none when ``docs_dir`` is not there).
    """
    names = {p.stem for p in docs_dir.glob("*.md")}
    md = MarkdownIt("commonmark", {"html": False}).enable("table")
    md.core.ruler.push("pusupu_heading_ids", _heading_ids)

    def page_link(m: re.Match[str]) -> str:
        if m.group(1) not in names:
            return m.group(0)
        return f"]({doc_page(m.group(1))}{m.group(2) or ''})"

    written = []
    for src in sorted(docs_dir.glob("*.md")):
        text = link_docs(_DOC_LINK.sub(page_link, src.read_text(encoding="utf-8")), docs_dir)
        title = next((line.lstrip("# ").strip() for line in text.splitlines()
                      if line.startswith("# ")), src.stem)
        body = md.render(text)
        page = folder / doc_page(src.stem)
        page.write_text(_page(f"pusupu: {title}", f'<p><a href="index.html">&larr; the '
                              f"report</a> &middot; docs/{src.name}</p>\n{body}"),
                        encoding="utf-8")
        written.append(page)
    return written


def _heading_ids(state: StateCore) -> None:
    """Give each heading GitHub's anchor as its ``id`` (core rule)."""
    tokens = state.tokens
    for i, tok in enumerate(tokens[:-1]):
        if tok.type == "heading_open" and tokens[i + 1].type == "inline":
            tok.attrSet("id", heading_slug(tokens[i + 1].content))


def _mark_figures(state: StateCore) -> None:
    """Mark paragraphs whose first inline child is an image as figures (core rule)."""
    tokens = state.tokens
    for i, tok in enumerate(tokens[:-2]):
        inline = tokens[i + 1]
        if (tok.type == "paragraph_open" and inline.type == "inline" and inline.children
                and inline.children[0].type == "image"):
            rest = inline.children[1:]
            while rest and rest[0].type in ("softbreak", "hardbreak"):
                rest = rest[1:]
            tok.meta["figure"] = (inline.children[0], rest)
            inline.children = []
            tokens[i + 2].meta["figure_close"] = True


def _parser(folder: Path) -> MarkdownIt:
    md = MarkdownIt("commonmark", {"html": False}).enable("table")
    md.core.ruler.push("pusupu_figures", _mark_figures)
    md.core.ruler.push("pusupu_heading_ids", _heading_ids)

    def image_html(token: Token) -> str:
        src = str(token.attrGet("src") or "")
        alt = "".join(c.content for c in token.children or [])
        path = folder / src
        try:
            data = base64.b64encode(path.read_bytes()).decode("ascii")
        except OSError as err:
            raise OutputError(f"figure {src!r} of the report cannot be read: {err}",
                              path) from err
        return (f'<img alt="{html.escape(alt)}" src="data:image/png;base64,{data}" '
                f'data-file="{html.escape(src)}"/>')

    def paragraph_open(self: Any, tokens: Sequence[Token], idx: int, options: Any,
                       env: Any) -> str:
        fig = tokens[idx].meta.get("figure")
        if fig is None:
            return "<p>"
        image, rest = fig
        caption = self.renderInline(rest, options, env) if rest else ""
        return (f"<figure>{image_html(image)}<figcaption>{caption}</figcaption>"
                "</figure>\n")

    def paragraph_close(self: Any, tokens: Sequence[Token], idx: int, options: Any,
                        env: Any) -> str:
        return "" if tokens[idx].meta.get("figure_close") else "</p>\n"

    md.add_render_rule("paragraph_open", paragraph_open)
    md.add_render_rule("paragraph_close", paragraph_close)
    return md


def _page(title: str, body: str) -> str:
    return (f"<!DOCTYPE html>\n<html lang='en'><head><meta charset='utf-8'>"
            f"<meta name='viewport' content='width=device-width, initial-scale=1'>"
            f"<title>{html.escape(title)}</title><style>{_STYLE}</style></head>\n"
            f"<body>\n{body}</body></html>\n")


def report_html(md: str, folder: Path, title: str = "pusupu reproduction") -> str:
    """The whole HTML page of the Markdown report ``md`` whose figures are in ``folder``.

    Raises:
        OutputError: A figure the Markdown names is not in ``folder``.
    """
    return _page(title, _parser(folder).render(md))
