"""The report document: headings, Markdown text, tables and figures, rendered as
``report.md`` (figures as linked PNG files) and a self-contained ``report.html``
(figures inlined as data URIs, opens offline)."""

from __future__ import annotations

import base64
import html
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from calibkit.results import Provenance

__all__ = ["Document", "Figure", "md_to_html"]

_CSS = (
    "body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}"
    "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #ccc;padding:3px 8px;text-align:right}"
    "th{background:#f3f3f3}td:first-child,th:first-child{text-align:left}img{max-width:100%}"
    "figure{margin:1.5em 0}figcaption{color:#555;font-size:90%}code{background:#f5f5f5;padding:0 3px}"
    ".warn{color:#a40}"
)


@dataclass(frozen=True)
class Figure:
    """A figure of a report: its file name, caption and PNG bytes."""

    file: str
    caption: str
    png: bytes = field(repr=False)


@dataclass
class Document:
    """A report being assembled: a title and blocks of Markdown or figures."""

    title: str
    blocks: list[str | Figure] = field(default_factory=list)

    def heading(self, text: str, level: int = 2) -> None:
        self.blocks.append(f"{'#' * level} {text}\n")

    def text(self, md: str) -> None:
        self.blocks.append(md.rstrip() + "\n")

    def bullets(self, items: Sequence[str], *, empty: str = "None.") -> None:
        """A bulleted list, or ``empty`` when there are no items."""
        self.text("\n".join(f"- {x}" for x in items) if items else empty)

    def table(
        self,
        header: Sequence[str],
        rows: Sequence[Sequence[object]],
        *,
        decimals: int | None = None,
    ) -> None:
        """A Markdown table; floats with 4 significant digits, or ``decimals`` fixed."""

        def cell(v: object) -> str:
            if isinstance(v, float):
                if decimals is not None:
                    return f"{v:.{decimals}f}"
                return f"{v:.4g}" if abs(v) < 1e5 else f"{v:.6g}"
            return str(v).replace("|", "\\|")

        lines = [
            "| " + " | ".join(str(h).replace("|", "\\|") for h in header) + " |",
            "|" + "|".join("---" for _ in header) + "|",
        ]
        lines += ["| " + " | ".join(cell(v) for v in r) + " |" for r in rows]
        self.blocks.append("\n".join(lines) + "\n")

    def provenance(self, prov: Provenance | None) -> None:
        """A closing section saying how the report was made (version, time, command,
        input hashes); nothing when ``prov`` is None."""
        if not prov:
            return
        self.heading("Provenance")
        items = [f"calibkit {prov.get('calibkit_version', '')}, {prov.get('created_utc', '')}"]
        if prov.get("command"):
            items.append(f"command: `{prov['command']}`")
        hashes = prov.get("inputs_sha256")
        if isinstance(hashes, Mapping):
            items += [f"input `{k}`: sha256 `{v}`" for k, v in hashes.items()]
        self.bullets(items)

    def figure(self, file: str, caption: str, png: bytes) -> None:
        self.blocks.append(Figure(file, caption, png))

    @property
    def figures(self) -> list[Figure]:
        return [b for b in self.blocks if isinstance(b, Figure)]

    def markdown(self) -> str:
        out = [f"# {self.title}\n"]
        for b in self.blocks:
            out.append(b if isinstance(b, str) else f"![{b.caption}]({b.file})\n\n*{b.caption}*\n")
        return "\n".join(out)

    def html(self) -> str:
        """Self-contained HTML: the Markdown subset used here, figures inlined as data URIs."""
        body = [f"<h1>{html.escape(self.title)}</h1>"]
        for b in self.blocks:
            if isinstance(b, Figure):
                data = base64.b64encode(b.png).decode()
                body.append(
                    f'<figure><img src="data:image/png;base64,{data}" alt="{html.escape(b.caption)}"><figcaption>{html.escape(b.caption)}</figcaption></figure>'
                )
            else:
                body.append(md_to_html(b))
        return f'<!DOCTYPE html><html><head><meta charset="utf-8"><title>{html.escape(self.title)}</title><style>{_CSS}</style></head><body>{"".join(body)}</body></html>\n'

    def write(
        self,
        folder: Path,
        *,
        provenance: Provenance | None = None,
        files: Mapping[str, str] | None = None,
    ) -> list[Path]:
        """Write the figures, ``report.md``, ``report.html`` (closing with the provenance
        section when given) and the report's other ``files`` (name → text, written as
        given) into ``folder``, atomically file by file; returns the paths written."""
        from calibkit.io import atomic_write

        self.provenance(provenance)
        written = []
        for name, text in (files or {}).items():
            with atomic_write(folder / name, newline="") as fh:
                fh.write(text)
            written.append(folder / name)
        for f in self.figures:
            with atomic_write(folder / f.file, "wb") as fh:
                fh.write(f.png)
            written.append(folder / f.file)
        for name, text in (("report.md", self.markdown()), ("report.html", self.html())):
            with atomic_write(folder / name) as fh:
                fh.write(text)
            written.append(folder / name)
        return written


def _inline(s: str) -> str:
    s = html.escape(s)
    s = re.sub(r"`([^`]+)`", r"<code>\1</code>", s)
    s = re.sub(r"\*\*([^*]+)\*\*", r"<b>\1</b>", s)
    # *italic*: an asterisk not touching a word on its outer side, text not starting or
    # ending with a space (so "2 * 3" and "a*b" stay as written)
    s = re.sub(r"(?<![\w*])\*(?=\S)([^*]*?\S)\*(?![\w*])", r"<em>\1</em>", s)
    return s


def md_to_html(md: str) -> str:
    """HTML of the Markdown subset the reports use: headings, tables, bullets, paragraphs
    with ``code``, **bold** and *italic*."""
    out: list[str] = []
    lines = md.splitlines()
    i = 0
    while i < len(lines):
        ln = lines[i]
        if ln.startswith("#"):
            level = len(ln) - len(ln.lstrip("#"))
            out.append(f"<h{level}>{_inline(ln[level:].strip())}</h{level}>")
        elif ln.startswith("|"):
            rows = []
            while i < len(lines) and lines[i].startswith("|"):
                rows.append(
                    [
                        c.strip().replace("\\|", "|")
                        for c in lines[i].strip().strip("|").split(" | ")
                    ]
                )
                i += 1
            head, body = rows[0], rows[2:]
            out.append("<table><tr>" + "".join(f"<th>{_inline(c)}</th>" for c in head) + "</tr>")
            out += ["<tr>" + "".join(f"<td>{_inline(c)}</td>" for c in r) + "</tr>" for r in body]
            out.append("</table>")
            continue
        elif ln.startswith("- "):
            items = []
            while i < len(lines) and lines[i].startswith("- "):
                items.append(f"<li>{_inline(lines[i][2:])}</li>")
                i += 1
            out.append("<ul>" + "".join(items) + "</ul>")
            continue
        elif ln.strip():
            out.append(f"<p>{_inline(ln)}</p>")
        i += 1
    return "\n".join(out)
