"""``report.html``: the report as one self-contained page (stdlib only).

Figures are embedded as base64 PNG (``data:`` URIs), the style sheet is
inline, and there is no reference to anything outside the file: no link,
font, script or image from the network.  A print style sheet starts each
profile on a new page and repeats the table headers.  The page is written
block by block to the file, so memory does not grow with the profiles.
"""

import base64
import html

__all__ = ["write_html", "html_text", "qt_html", "CSS"]

CSS = """
body{font-family:"DejaVu Sans",Arial,Helvetica,sans-serif;color:#222;margin:0 auto;
 max-width:1100px;padding:18px 28px;line-height:1.35;font-size:14px}
h1{font-size:24px;margin:0 0 4px}
.subtitle{color:#555;margin:0 0 14px}
h2{font-size:19px;border-bottom:2px solid #2a5a8a;padding-bottom:3px;margin-top:30px}
table{border-collapse:collapse;margin:8px 0 4px;font-size:12px}
caption{text-align:left;font-weight:bold;padding:4px 0;caption-side:top}
th,td{border:1px solid #c8c8c8;padding:2px 6px;vertical-align:top}
th{background:#eef2f7;font-weight:bold}
td.num{text-align:right;font-variant-numeric:tabular-nums;white-space:nowrap}
tr.moving td{background:#fde2dc;font-weight:bold}
tr.moving td:first-child::before{content:"\\25B2 ";color:#c0392b}
table.kv th{text-align:left;background:#f5f5f5;width:210px}
table.kv{font-size:13px}
figure{margin:10px 0}
figure img{max-width:100%;height:auto;border:1px solid #ddd}
figcaption{font-size:12px;color:#444}
.note{font-size:11px;color:#555;margin:0 0 10px}
pre{background:#f5f5f5;padding:6px;white-space:pre-wrap;word-break:break-all;font-size:12px}
nav{font-size:12px;margin:6px 0 12px}
nav a{color:#2a5a8a;margin-right:10px}
@media print{
 body{max-width:none;padding:0;font-size:11px}
 .pagebreak{break-before:page;page-break-before:always}
 thead{display:table-header-group}
 tr,figure{break-inside:avoid;page-break-inside:avoid}
 nav{display:none}
 a{color:inherit;text-decoration:none}
 @page{size:A4;margin:14mm}
}
"""


def _e(s):
    return html.escape(str(s), quote=True)


def png_data_uri(path):
    """The PNG file ``path`` as a ``data:`` URI."""
    with open(path, "rb") as fh:
        return "data:image/png;base64," + base64.b64encode(fh.read()).decode("ascii")


def _block_html(block):
    kind = block[0]
    if kind == "h":
        _, level, text, anchor = block
        return f'<h{level} id="{_e(anchor)}">{_e(text)}</h{level}>\n'
    if kind == "p":
        return f"<p>{_e(block[1])}</p>\n"
    if kind == "code":
        return f"<pre>{_e(block[1])}</pre>\n"
    if kind == "kv":
        rows = "".join(f"<tr><th>{_e(k)}</th><td>{_e(v)}</td></tr>" for k, v in block[1])
        return f'<table class="kv">{rows}</table>\n'
    if kind == "table":
        return _table_html(block[1])
    if kind == "figure":
        _, path, caption, width = block
        return (f'<figure><img alt="{_e(caption)}" style="width:{100 * width:.0f}%" '
                f'src="{png_data_uri(path)}"><figcaption>{_e(caption)}</figcaption>'
                "</figure>\n")
    if kind == "break":
        return '<div class="pagebreak"></div>\n'
    raise ValueError(f"unknown report block {kind!r}")


def _table_html(t):
    num = t.numeric or [False] * len(t.header)
    head = "".join(f"<th>{_e(h)}</th>" for h in t.header)
    body = []
    for i, row in enumerate(t.rows):
        cls = ' class="moving"' if t.marked and t.marked[i] else ""
        cells = "".join(f'<td class="num">{_e(v)}</td>' if n else f"<td>{_e(v)}</td>"
                        for v, n in zip(row, num))
        body.append(f"<tr{cls}>{cells}</tr>")
    note = f'<p class="note">{_e(t.note)}</p>' if t.note else ""
    return (f'<table class="{_e(t.kind)}"><caption>{_e(t.caption)}</caption>'
            f"<thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table>{note}\n")


def _head(report):
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{_e(report.title)}</title><style>{CSS}</style></head><body>\n"
            f"<h1>{_e(report.title)}</h1><p class=\"subtitle\">{_e(report.subtitle)}</p>\n"
            + _nav(report))


def _nav(report):
    links = [(b[3], b[2]) for b in report.blocks if b[0] == "h" and b[1] == 2]
    if len(links) > 40:          # many profiles: the main sections only
        links = [(a, t) for a, t in links if not a.startswith("profile-")]
    return "<nav>" + "".join(f'<a href="#{_e(a)}">{_e(t)}</a>' for a, t in links) + "</nav>\n"


def write_html(report, path, progress=None):
    """Write ``report`` to ``path`` (UTF-8), block by block."""
    n = max(len(report.blocks), 1)
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(_head(report))
        for k, b in enumerate(report.blocks):
            fh.write(_block_html(b))
            if progress and k % 20 == 0:
                progress(k / n)
        fh.write("</body></html>\n")
    if progress:
        progress(1.0)


def html_text(report):
    """The whole page as a string (for small reports and for Qt's QTextDocument)."""
    return _head(report) + "".join(_block_html(b) for b in report.blocks) + \
        "</body></html>\n"


def qt_html(report, page_width):
    """The page in the HTML subset of Qt's QTextDocument (for the PDF inside QGIS):
    table borders and marks as attributes, figures ``page_width`` wide at most."""
    out = [f"<html><head><meta charset=\"utf-8\"><title>{_e(report.title)}</title></head>"
           "<body>",
           f"<h1>{_e(report.title)}</h1><p>{_e(report.subtitle)}</p>"]
    for b in report.blocks:
        out.append(_qt_block(b, page_width))
    return "".join(out) + "</body></html>"


def _qt_block(b, page_width):
    kind = b[0]
    if kind == "figure":
        _, path, caption, width = b
        return (f'<p><img width="{int(page_width * width * 0.8)}" src="{png_data_uri(path)}">'
                f'<br><span style="font-size:7pt;color:#444444">{_e(caption)}</span></p>')
    if kind == "break":
        return '<p style="page-break-before:always"></p>'
    if kind == "table":
        t = b[1]
        num = t.numeric or [False] * len(t.header)
        head = "".join(f'<th bgcolor="#eef2f7">{_e(h)}</th>' for h in t.header)
        rows = []
        for i, row in enumerate(t.rows):
            bg = ' bgcolor="#fde2dc"' if t.marked and t.marked[i] else ""
            wt = "<b>{}</b>" if t.marked and t.marked[i] else "{}"
            rows.append(f"<tr{bg}>" + "".join(
                f'<td align="{"right" if n else "left"}">{wt.format(_e(v))}</td>'
                for v, n in zip(row, num)) + "</tr>")
        note = f" <i>({_e(t.note)})</i>" if t.note else ""
        return (f"<p><b>{_e(t.caption)}</b>{note}</p><table width=\"100%\" border=\"1\" "
                f"cellspacing=\"0\" cellpadding=\"2\"><thead><tr>{head}</tr></thead>"
                f"{''.join(rows)}</table>")
    if kind == "kv":
        rows = "".join(f'<tr><th align="left" bgcolor="#f5f5f5">{_e(k)}</th><td>{_e(v)}</td>'
                       "</tr>" for k, v in b[1])
        return f'<table width="100%" border="1" cellspacing="0" cellpadding="2">{rows}</table>'
    return _block_html(b)
