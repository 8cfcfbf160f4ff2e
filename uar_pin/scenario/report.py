"""One report per run: ``report.md`` and ``report.html`` from one description (``uar mission``, ``uar simulate``,
``uar montecarlo``).

A :class:`Report` is a list of blocks -- headings, paragraphs, tables whose cells may carry a verdict
(:class:`Verdict`: pass in green, fail in red), figures and the 3D replay -- written twice
(:meth:`Report.write`):

* ``report.md``: the tables in Markdown, figures as image links and the replay as a link, all relative to the
  report's folder (it reads on a repository host or in an editor beside the files);
* ``report.html``: self-contained -- the figures embedded as ``data:`` URIs (PNG, GIF), the 3D replay
  (``replay.html``, :mod:`uar_pin.scenario.replay3d`) embedded whole in an ``<iframe srcdoc>``, no script or
  style from elsewhere, no ``http:``, ``https:`` or ``file:`` reference: the one file can be mailed and opens
  offline. The replay is embedded rather than linked so that the report keeps it when moved alone (the cost:
  the report is as large as its replays, about 3.6 MB per 50 s mission at 25 fps).

Both files are written whole or not at all (:func:`uar_pin.core.files.write_atomic`). A figure or replay that a
run did not write (e.g. ``--replay none``) is left out of both.
"""

from __future__ import annotations

import base64
import html
from dataclasses import dataclass, field
from pathlib import Path

from ..core.files import write_atomic

__all__ = ["Report", "Verdict", "fmt"]

_MIME = {".png": "image/png", ".gif": "image/gif", ".jpg": "image/jpeg", ".jpeg": "image/jpeg", ".svg": "image/svg+xml"}

_STYLE = """
body { font: 15px/1.45 system-ui, sans-serif; margin: 2em auto; max-width: 1100px; padding: 0 1em; color: #222; }
h1 { font-size: 1.6em; } h2 { font-size: 1.3em; margin-top: 1.6em; border-bottom: 1px solid #ddd; }
table { border-collapse: collapse; margin: 0.8em 0; }
th, td { border: 1px solid #ccc; padding: 3px 9px; text-align: right; }
th:first-child, td:first-child { text-align: left; }
th { background: #f2f2f2; }
td.pass { background: #d9f2d9; color: #135f13; font-weight: 600; }
td.fail { background: #f9d6d5; color: #8b1410; font-weight: 600; }
figure { margin: 1em 0; } figure img { max-width: 100%; border: 1px solid #eee; }
figcaption { color: #555; font-size: 0.9em; }
iframe.replay { width: 100%; height: 560px; border: 1px solid #ccc; }
"""


@dataclass(frozen=True)
class Verdict:
    """A table cell that passes (``ok``) or fails: green or red in HTML, ``**text**`` when it fails in Markdown."""

    text: str
    ok: bool


def fmt(value, digits: int = 4) -> str:
    """A number as the reports print it (``digits`` significant digits; ``-`` for None)."""
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value)
    return f"{value:.{digits}g}"


@dataclass
class Report:
    """A run's report (module docstring); ``folder`` is where it is written and what figure paths are relative to."""

    title: str
    folder: Path
    blocks: list = field(default_factory=list)

    def heading(self, text: str) -> "Report":
        """A section heading."""
        self.blocks.append(("heading", text))
        return self

    def text(self, text: str) -> "Report":
        """A paragraph of plain text."""
        self.blocks.append(("text", text))
        return self

    def table(self, header, rows) -> "Report":
        """A table: ``header`` (strings) and ``rows`` (sequences of strings or :class:`Verdict`)."""
        self.blocks.append(("table", (list(header), [list(r) for r in rows])))
        return self

    def figure(self, path, caption: str) -> "Report":
        """An image (PNG or GIF) at ``path``, relative to the report's folder; left out if the run did not write it."""
        self.blocks.append(("figure", (str(path), caption)))
        return self

    def replay(self, path, caption: str) -> "Report":
        """The 3D replay page at ``path`` (relative to the folder); left out if the run did not write it."""
        self.blocks.append(("replay", (str(path), caption)))
        return self

    def _exists(self, rel: str) -> bool:
        return (self.folder / rel).is_file()

    def markdown(self) -> str:
        """``report.md``'s text."""
        out = [f"# {self.title}", ""]
        for kind, value in self.blocks:
            if kind == "heading":
                out += [f"## {value}", ""]
            elif kind == "text":
                out += [value, ""]
            elif kind == "table":
                header, rows = value
                out.append("| " + " | ".join(header) + " |")
                out.append("| --- |" + " --- |" * (len(header) - 1))
                for row in rows:
                    out.append("| " + " | ".join(
                        (c.text if c.ok else f"**{c.text}**") if isinstance(c, Verdict) else str(c)
                        for c in row) + " |")
                out.append("")
            elif kind == "figure" and self._exists(value[0]):
                out += [f"![{value[1]}]({value[0]})", ""]
            elif kind == "replay" and self._exists(value[0]):
                out += [f"[{value[1]}]({value[0]}) (open it in a browser: play, pause, scrub)", ""]
        return "\n".join(out)

    def html(self) -> str:
        """``report.html``'s text: self-contained (module docstring)."""
        e = html.escape
        out = ["<!DOCTYPE html>", '<html lang="en">', "<head>", '<meta charset="utf-8">',
               '<meta name="viewport" content="width=device-width, initial-scale=1">',
               f"<title>{e(self.title)}</title>", f"<style>{_STYLE}</style>", "</head>", "<body>",
               f"<h1>{e(self.title)}</h1>"]
        for kind, value in self.blocks:
            if kind == "heading":
                out.append(f"<h2>{e(value)}</h2>")
            elif kind == "text":
                out.append(f"<p>{e(value)}</p>")
            elif kind == "table":
                header, rows = value
                out.append("<table>")
                out.append("<tr>" + "".join(f"<th>{e(h)}</th>" for h in header) + "</tr>")
                for row in rows:
                    cells = []
                    for c in row:
                        if isinstance(c, Verdict):
                            cells.append(f'<td class="{"pass" if c.ok else "fail"}">{e(c.text)}</td>')
                        else:
                            cells.append(f"<td>{e(str(c))}</td>")
                    out.append("<tr>" + "".join(cells) + "</tr>")
                out.append("</table>")
            elif kind == "figure" and self._exists(value[0]):
                path = self.folder / value[0]
                mime = _MIME.get(path.suffix.lower(), "application/octet-stream")
                data = base64.b64encode(path.read_bytes()).decode("ascii")
                out.append(f'<figure><img alt="{e(value[1])}" src="data:{mime};base64,{data}">'
                           f"<figcaption>{e(value[1])}</figcaption></figure>")
            elif kind == "replay" and self._exists(value[0]):
                page = (self.folder / value[0]).read_text(encoding="utf-8")
                out.append(f'<figure><iframe class="replay" title="{e(value[1])}" srcdoc="{e(page, quote=True)}">'
                           f"</iframe><figcaption>{e(value[1])} (drag to orbit; Controls &rarr; Animations: "
                           "play, pause, time)</figcaption></figure>")
        out += ["</body>", "</html>", ""]
        return "\n".join(out)

    def write(self) -> tuple[Path, Path]:
        """Write ``report.md`` and ``report.html`` into the folder, each whole or not at all; return their paths."""
        self.folder.mkdir(parents=True, exist_ok=True)
        md = write_atomic(self.folder / "report.md", self.markdown())
        page = write_atomic(self.folder / "report.html", self.html())
        return md, page
