"""A self-contained HTML report: sections of text, tables and figures.

Figures are PNG files beside the report, linked relatively, so the folder can
be moved or archived as a whole.
"""

from __future__ import annotations

import datetime
import html
import platform
from dataclasses import dataclass, field
from pathlib import Path

from .files import write_text

__all__ = ["Report", "Section", "software_versions"]

_STYLE = """
body { font-family: system-ui, sans-serif; max-width: 60rem; margin: 2rem auto; padding: 0 1rem; color: #222; }
h1 { border-bottom: 2px solid #444; } h2 { margin-top: 2.2rem; border-bottom: 1px solid #bbb; }
table { border-collapse: collapse; margin: 0.8rem 0; font-size: 0.92rem; }
th, td { border: 1px solid #ccc; padding: 0.25rem 0.6rem; text-align: right; }
th { background: #f0f0f0; } td.text { text-align: left; }
figure { margin: 1rem 0; } figcaption { font-size: 0.9rem; color: #555; }
pre { background: #f7f7f7; padding: 0.6rem; overflow-x: auto; font-size: 0.85rem; }
.warning { color: #a40000; }
footer { margin-top: 2rem; font-size: 0.85rem; color: #555; }
"""


@dataclass
class Section:
    """One titled part of a report, built up in order."""

    title: str
    parts: list = field(default_factory=list)
    folder: str = ""

    def text(self, paragraph, css_class=None):
        """Add a paragraph (plain text, escaped)."""
        cls = f' class="{css_class}"' if css_class else ""
        self.parts.append(f"<p{cls}>{html.escape(paragraph)}</p>")
        return self

    def table(self, header, rows, caption=None):
        """Add a table; numbers are formatted with 6 significant digits."""
        head = "".join(f"<th>{html.escape(str(h))}</th>" for h in header)
        body = []
        for row in rows:
            cells = []
            for value in row:
                if isinstance(value, float):
                    cells.append(f"<td>{value:.6g}</td>")
                elif isinstance(value, int):
                    cells.append(f"<td>{value}</td>")
                else:
                    cells.append(f'<td class="text">{html.escape(str(value))}</td>')
            body.append("<tr>" + "".join(cells) + "</tr>")
        cap = f"<caption>{html.escape(caption)}</caption>" if caption else ""
        self.parts.append(f"<table>{cap}<tr>{head}</tr>{''.join(body)}</table>")
        return self

    def figure(self, filename, caption):
        """Add a figure by file name relative to the section's folder (the report's by default)."""
        if self.folder:
            filename = f"{self.folder}/{filename}"
        self.parts.append(f'<figure><img src="{html.escape(filename)}" alt="{html.escape(caption)}" '
                          f'style="max-width:100%"><figcaption>{html.escape(caption)}</figcaption></figure>')
        return self

    def files(self, names, label="Data"):
        """Add a paragraph linking files beside the report (relative to the section's folder)."""
        links = ", ".join(f'<a href="{html.escape(self._path(n))}">{html.escape(n)}</a>' for n in names)
        self.parts.append(f"<p>{html.escape(label)}: {links}</p>")
        return self

    def _path(self, filename):
        return f"{self.folder}/{filename}" if self.folder else filename

    def preformatted(self, text):
        """Add preformatted text (e.g. the study file)."""
        self.parts.append(f"<pre>{html.escape(text)}</pre>")
        return self


@dataclass
class Report:
    """An HTML report made of :class:`Section` objects."""

    title: str
    sections: list = field(default_factory=list)
    prefix: str = ""
    folder: str = ""
    footer: str = ""

    def section(self, title):
        """Start a new section and return it.

        Its title starts with :attr:`prefix` and its figures are looked up in
        :attr:`folder` (relative to the report), so that several studies can
        share one report.
        """
        s = Section(self.prefix + title, folder=self.folder)
        self.sections.append(s)
        return s

    def write(self, path):
        """Write the report to ``path`` (HTML) and return the path."""
        path = Path(path)
        stamp = datetime.datetime.now().isoformat(timespec="seconds")
        toc = "".join(f'<li><a href="#s{k}">{html.escape(s.title)}</a></li>' for k, s in enumerate(self.sections))
        body = "".join(f'<h2 id="s{k}">{html.escape(s.title)}</h2>' + "".join(s.parts)
                       for k, s in enumerate(self.sections))
        page = (f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html.escape(self.title)}</title>"
                f"<style>{_STYLE}</style></head><body><h1>{html.escape(self.title)}</h1>"
                f"<p>Generated {stamp} by sawblade.</p><ul>{toc}</ul>{body}"
                f"<footer><hr><p>{html.escape(self.footer or f'Generated {stamp} by sawblade.')}</p></footer>"
                "</body></html>")
        return write_text(path, page)


def software_versions():
    """Versions of Python and the libraries results depend on, as (name, version) rows."""
    import importlib.metadata as md

    rows = [("python", platform.python_version()), ("platform", platform.platform())]
    for name in ("sawblade", "numpy", "scipy", "control", "slycot", "xarray", "h5netcdf", "pint", "matplotlib", "tqdm",
                 "dask", "distributed"):
        try:
            rows.append((name, md.version(name)))
        except md.PackageNotFoundError:
            rows.append((name, "not installed"))
    return rows
