"""A self-contained, printable HTML page: inline CSS, figures as base64 PNG, no script.

Nothing in the page refers to anything outside it (no link, font, script or
image by address), so it reads offline and prints as it shows.
"""

from __future__ import annotations

import base64
import html
import math
import platform
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

CSS = """
body{font-family:system-ui,-apple-system,"Segoe UI",Helvetica,Arial,sans-serif;margin:1.5em auto;
max-width:62em;padding:0 1em;color:#222;line-height:1.4}
h1{font-size:1.5em;margin-bottom:.2em}h2{font-size:1.2em;border-bottom:1px solid #ccc;
margin-top:1.6em}
table{border-collapse:collapse;margin:.6em 0;font-size:.85em}
.wide{max-width:100%;overflow-x:auto}
th,td{border:1px solid #ccc;padding:.2em .5em;text-align:right}
th:first-child,td:first-child{text-align:left}th{background:#f2f2f2}
td.text{text-align:left}
pre,code{font-family:ui-monospace,Menlo,Consolas,monospace;font-size:.85em}
pre{background:#f6f6f6;padding:.6em;overflow-x:auto;white-space:pre-wrap}
figure{margin:1em 0;break-inside:avoid;page-break-inside:avoid}
figure img{max-width:100%;height:auto;border:1px solid #eee}
figcaption{font-size:.85em;color:#555}
.warn{background:#fff4e0;border-left:4px solid #e69f00;padding:.4em .8em}
.verdict{background:#eef6ee;border-left:4px solid #009e73;padding:.4em .8em;font-weight:600}
td.bad{color:#b00020;font-weight:600}
.missing{background:#fde8e8;border-left:4px solid #d55e00;padding:.4em .8em}
.meta{color:#555;font-size:.9em}
@media print{body{max-width:none;margin:0}h2{break-after:avoid}pre{white-space:pre-wrap}
.wide{overflow:visible}}
"""

_VERSIONED = ("servogantry", "numpy", "numba", "scipy", "pandas", "matplotlib", "pyarrow")


def versions() -> dict[str, str]:
    out = {"python": platform.python_version()}
    for name in _VERSIONED:
        try:
            out[name] = version(name)
        except PackageNotFoundError:  # pragma: no cover
            out[name] = "not installed"
    return out


def esc(value) -> str:
    return html.escape(str(value), quote=True)


def number(value, scale: float = 1.0, fmt: str = ".4g") -> str:
    """A table cell holding ``value`` (SI) in ``data-value`` and ``value * scale`` shown."""
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return '<td data-value="nan">n/a</td>'
    return f'<td data-value="{float(value)!r}">{float(value) * scale:{fmt}}</td>'


def table(headers: list[str], rows: list[list[str]], name: str) -> str:
    """``rows`` hold ready cells (``<td>...</td>``)."""
    # a long metric name may break after its underscores (<wbr>), a narrow page scrolls
    head = "".join(f"<th>{esc(h).replace('_', '_<wbr>')}</th>" for h in headers)
    body = "".join(f"<tr>{''.join(r)}</tr>" for r in rows)
    return (
        f'<div class="wide"><table data-table="{esc(name)}"><thead><tr>{head}</tr></thead>'
        f"<tbody>{body}</tbody></table></div>"
    )


def text_cell(value) -> str:
    return f'<td class="text">{esc(value)}</td>'


def status_cell(status) -> str:
    """A status cell, marked when the status is not ``OK``."""
    bad = "" if status == "OK" else " bad"
    return f'<td class="text{bad}">{esc(status)}</td>'


def figure(path: Path, caption: str = "") -> str:
    """The PNG at ``path`` inline; a visible *missing figure* block when it is absent (the
    ``<img>`` then has no source, renders with zero size, and the report check fails)."""
    name = path.stem
    if not path.is_file():
        return (
            f'<figure data-figure="{esc(name)}"><img alt="missing figure {esc(path.name)}">'
            f'<figcaption class="missing">missing figure: {esc(path.name)}</figcaption>'
            "</figure>"
        )
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    return (
        f'<figure data-figure="{esc(name)}"><img alt="{esc(name)}" '
        f'src="data:image/png;base64,{data}"><figcaption>{esc(path.name)}'
        f"{': ' + esc(caption) if caption else ''}</figcaption></figure>"
    )


def _verdict(text: str) -> str:
    if not text:
        return ""
    return f'<section><h2>Verdict</h2><p class="verdict" data-verdict>{esc(text)}</p></section>'


def page(
    title: str,
    subtitle: str,
    sections: list[tuple[str, str]],
    warnings: list[str],
    command: str,
    verdict: str = "",
) -> str:
    """The whole document; ``sections`` are (heading, HTML body); ``verdict`` (text) goes at
    the top, before the warnings."""
    warn = "".join(f'<p class="warn">warning: {esc(w)}</p>' for w in warnings)
    vers = table(
        ["package", "version"],
        [[text_cell(k), text_cell(v)] for k, v in versions().items()],
        "versions",
    )
    body = "".join(f"<section><h2>{esc(h)}</h2>{b}</section>" for h, b in sections)
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>{esc(title)}</title><style>{CSS}</style></head>
<body><header><h1>{esc(title)}</h1><p class="meta">{esc(subtitle)}</p></header>
{_verdict(verdict)}
<section><h2>Warnings</h2>{warn or "<p>none</p>"}</section>
<section><h2>Reproduce</h2><pre data-command>{esc(command)}</pre></section>
{body}
<section><h2>Versions</h2>{vers}</section>
</body></html>
"""
