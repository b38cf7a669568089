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
table.kv th{text-align:left;background:#f5f5f5;width:210px;white-space:nowrap}
table.kv{font-size:13px}
figure{margin:10px 0}
figure img{max-width:100%;height:auto;border:1px solid #ddd}
figcaption{font-size:12px;color:#444}
.gallery{display:flex;flex-wrap:wrap;gap:10px;margin:8px 0}
.gallery figure{margin:0;flex:0 0 calc((100% - 20px) / 3)}
.gallery figure img{width:100%;image-rendering:pixelated}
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
    if kind == "gallery":
        return '<div class="gallery">' + "".join(
            f'<figure><img alt="{_e(c)}" src="{png_data_uri(p)}"><figcaption>{_e(c)}'
            "</figcaption></figure>" for p, c in block[1]) + "</div>\n"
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


#: cells of at most this many characters never wrap in Qt's tables (numbers, ids, roles)
QT_NOWRAP = 12


def _qt_header(h):
    """A header on lines of whole words, as long as its longest word (6 characters at
    least), for Qt (which would break a word of a squeezed column anywhere)."""
    import textwrap
    width = max([6] + [len(w) for w in str(h).split()])
    return "<br>".join(_e(line) for line in textwrap.wrap(str(h), width,
                                                          break_long_words=False))


def _qt_table(t):
    """A table for Qt: short cells and numbers kept on one line (Qt breaks words of a
    squeezed column anywhere), the marked rows on the marking colour, wide tables in a
    smaller type so that they fit the page."""
    num = t.numeric or [False] * len(t.header)
    size = "font-size:5.5pt;" if len(t.header) > 10 else ""
    head = "".join(f'<th bgcolor="#eef2f7" style="white-space:nowrap"><span style="{size}">'
                   f"{_qt_header(h)}</span></th>" for h in t.header)
    rows = []
    for i, row in enumerate(t.rows):
        bg = ' bgcolor="#fde2dc"' if t.marked and t.marked[i] else ""
        rows.append(f"<tr{bg}>" + "".join(
            f'<td align="{"right" if n else "left"}" style="{size}'
            + ("white-space:nowrap" if n or len(str(v)) <= QT_NOWRAP else "")
            + f'">{_e(v)}</td>' for v, n in zip(row, num)) + "</tr>")
    note = f" <i>({_e(t.note)})</i>" if t.note else ""
    return (f"<p><b>{_e(t.caption)}</b>{note}</p><table width=\"100%\" border=\"1\" "
            f"cellspacing=\"0\" cellpadding=\"1\"><thead><tr>{head}</tr></thead>"
            f"{''.join(rows)}</table>")


def _qt_block(b, page_width):
    kind = b[0]
    if kind == "figure":
        _, path, caption, width = b
        return (f'<p><img width="{int(page_width * width * 0.8)}" src="{png_data_uri(path)}">'
                f'<br><span style="font-size:7pt;color:#444444">{_e(caption)}</span></p>')
    if kind == "break":
        return '<p style="page-break-before:always"></p>'
    if kind == "gallery":
        n = b[2]
        w = int(page_width / n * 0.9)
        cells = [f'<td align="center"><img width="{w}" src="{png_data_uri(p)}"><br>'
                 f'<span style="font-size:7pt;color:#444444">{_e(c)}</span></td>'
                 for p, c in b[1]]
        rows = ["<tr>" + "".join(cells[i:i + n]) + "</tr>" for i in range(0, len(cells), n)]
        return f'<table cellspacing="4" cellpadding="0">{"".join(rows)}</table>'
    if kind == "table":
        return _qt_table(b[1])
    if kind == "code":      # Qt does not wrap <pre>: a paragraph in a fixed font wraps
        return f'<p style="font-family:monospace;background-color:#f5f5f5">{_e(b[1])}</p>'
    if kind == "kv":
        rows = "".join(f'<tr><th align="left" bgcolor="#f5f5f5">{_e(k)}</th><td>{_e(v)}</td>'
                       "</tr>" for k, v in b[1])
        return f'<table width="100%" border="1" cellspacing="0" cellpadding="2">{rows}</table>'
    return _block_html(b)
