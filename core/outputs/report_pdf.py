"""``report.pdf``: the report laid out by reportlab's platypus (imported lazily).

A4 portrait; tables flow over pages with their header repeated, moving
benchmarks on a red background in bold; figures are the report's PNGs; each
profile starts a page.  The font is DejaVu Sans (from matplotlib's own data,
so that sigma, arrows and degree signs print), the page footer carries the
title and the page number.
"""

import os

from ..input.errors import SurveyError

__all__ = ["write_pdf", "need_reportlab"]

MARK = "#fde2dc"
HEAD = "#eef2f7"


def need_reportlab():
    try:
        import reportlab  # noqa: F401
    except ImportError:
        raise SurveyError("report.pdf needs reportlab: pip install profileshift") from None


def _fonts():
    """Register DejaVu Sans (regular, bold, mono) from matplotlib's data; their names."""
    import matplotlib
    from reportlab.pdfbase import pdfmetrics
    from reportlab.pdfbase.ttfonts import TTFont
    d = os.path.join(matplotlib.get_data_path(), "fonts", "ttf")
    names = {"regular": "DejaVuSans", "bold": "DejaVuSans-Bold", "mono": "DejaVuSansMono"}
    for n in names.values():
        if n not in pdfmetrics.getRegisteredFontNames():
            pdfmetrics.registerFont(TTFont(n, os.path.join(d, f"{n}.ttf")))
    return names


def _styles(f):
    from reportlab.lib.styles import ParagraphStyle
    base = ParagraphStyle("body", fontName=f["regular"], fontSize=9, leading=11.5)
    return dict(
        body=base,
        para=ParagraphStyle("para", parent=base, spaceBefore=3, spaceAfter=4),
        title=ParagraphStyle("title", parent=base, fontName=f["bold"], fontSize=18,
                             leading=22, spaceAfter=2),
        subtitle=ParagraphStyle("subtitle", parent=base, textColor="#555555", spaceAfter=8),
        h2=ParagraphStyle("h2", parent=base, fontName=f["bold"], fontSize=13, leading=16,
                          spaceBefore=8, spaceAfter=4, textColor="#1d3f63"),
        caption=ParagraphStyle("caption", parent=base, fontSize=7.5, leading=9,
                               textColor="#444444", spaceAfter=6),
        tcaption=ParagraphStyle("tcaption", parent=base, fontName=f["bold"], fontSize=8,
                                leading=10, spaceBefore=4, spaceAfter=2),
        cell=ParagraphStyle("cell", parent=base, fontSize=6.6, leading=8),
        head=ParagraphStyle("head", parent=base, fontName=f["bold"], fontSize=6.6, leading=8),
        code=ParagraphStyle("code", parent=base, fontName=f["mono"], fontSize=7, leading=9,
                            wordWrap="CJK", backColor="#f5f5f5", borderPadding=3),
    )


def _e(s):
    from xml.sax.saxutils import escape
    return escape(str(s))


def _col_widths(t, width):
    """Column widths proportional to the longest cell (headers wrap)."""
    longest = []
    for j, h in enumerate(t.header):
        body = max((len(str(r[j])) for r in t.rows), default=1)
        word = max((len(w) for w in str(h).split()), default=1)
        longest.append(max(body, word, 3) + 1.5)
    total = float(sum(longest))
    return [width * n / total for n in longest]


def _table(t, st, f, width):
    from reportlab.lib import colors
    from reportlab.platypus import Paragraph, Table, TableStyle
    num = t.numeric or [False] * len(t.header)
    data = [[Paragraph(_e(h), st["head"]) for h in t.header]]
    for row in t.rows:
        data.append([Paragraph(_e(v), st["cell"]) if not n else str(v) for v, n in zip(row, num)])
    style = [("FONTNAME", (0, 0), (-1, -1), f["regular"]), ("FONTSIZE", (0, 0), (-1, -1), 6.6),
             ("GRID", (0, 0), (-1, -1), 0.4, colors.HexColor("#c8c8c8")),
             ("BACKGROUND", (0, 0), (-1, 0), colors.HexColor(HEAD)),
             ("VALIGN", (0, 0), (-1, -1), "TOP"),
             ("TOPPADDING", (0, 0), (-1, -1), 1.5), ("BOTTOMPADDING", (0, 0), (-1, -1), 1.5),
             ("LEFTPADDING", (0, 0), (-1, -1), 2.5), ("RIGHTPADDING", (0, 0), (-1, -1), 2.5)]
    style += [("ALIGN", (j, 1), (j, -1), "RIGHT") for j, n in enumerate(num) if n]
    for i, m in enumerate(t.marked or []):
        if m:
            style += [("BACKGROUND", (0, i + 1), (-1, i + 1), colors.HexColor(MARK)),
                      ("FONTNAME", (0, i + 1), (-1, i + 1), f["bold"])]
    tab = Table(data, colWidths=_col_widths(t, width), repeatRows=1, hAlign="LEFT")
    tab.setStyle(TableStyle(style))
    out = [Paragraph(_e(t.caption), st["tcaption"]), tab]
    if t.note:
        out.append(Paragraph(_e(t.note), st["caption"]))
    return out


def _figure(path, caption, frac, st, width, height):
    from reportlab.lib.utils import ImageReader
    from reportlab.platypus import Image, KeepTogether, Paragraph
    iw, ih = ImageReader(path).getSize()
    w = width * frac
    h = w * ih / iw
    if h > 0.8 * height:
        h = 0.8 * height
        w = h * iw / ih
    return [KeepTogether([Image(path, width=w, height=h), Paragraph(_e(caption), st["caption"])])]


def _gallery(items, per_row, st, width):
    """Small pictures ``per_row`` to a row, each with its caption under it."""
    from reportlab.lib.utils import ImageReader
    from reportlab.platypus import Image, Paragraph, Table, TableStyle
    if not items:
        return []
    w = width / per_row - 6
    cells = []
    for path, caption in items:
        iw, ih = ImageReader(path).getSize()
        cells.append([Image(path, width=w, height=w * ih / iw),
                      Paragraph(_e(caption), st["caption"])])
    rows = [cells[i:i + per_row] for i in range(0, len(cells), per_row)]
    rows[-1] += [""] * (per_row - len(rows[-1]))
    tab = Table(rows, colWidths=[width / per_row] * per_row, hAlign="LEFT")
    tab.setStyle(TableStyle([("VALIGN", (0, 0), (-1, -1), "TOP"),
                             ("LEFTPADDING", (0, 0), (-1, -1), 0),
                             ("RIGHTPADDING", (0, 0), (-1, -1), 6)]))
    return [tab]


def _kv(rows, st, width):
    from reportlab.lib import colors
    from reportlab.platypus import Paragraph, Table, TableStyle
    data = [[Paragraph(f"<b>{_e(k)}</b>", st["body"]), Paragraph(_e(v), st["body"])]
            for k, v in rows]
    tab = Table(data, colWidths=[0.3 * width, 0.7 * width], hAlign="LEFT")
    tab.setStyle(TableStyle([("GRID", (0, 0), (-1, -1), 0.4, colors.HexColor("#c8c8c8")),
                             ("BACKGROUND", (0, 0), (0, -1), colors.HexColor("#f5f5f5")),
                             ("VALIGN", (0, 0), (-1, -1), "TOP")]))
    return [tab]


def _flowables(report, st, f, width, height):
    from reportlab.platypus import PageBreak, Paragraph, Spacer
    out = [Paragraph(_e(report.title), st["title"]), Paragraph(_e(report.subtitle),
                                                              st["subtitle"])]
    for b in report.blocks:
        kind = b[0]
        if kind == "h":
            out.append(Paragraph(_e(b[2]), st["h2"]))
        elif kind == "p":
            out.append(Paragraph(_e(b[1]), st["para"]))
        elif kind == "code":
            out += [Paragraph(_e(b[1]), st["code"]), Spacer(1, 4)]
        elif kind == "kv":
            out += _kv(b[1], st, width)
        elif kind == "table":
            out += _table(b[1], st, f, width)
        elif kind == "figure":
            out += _figure(b[1], b[2], b[3], st, width, height)
        elif kind == "gallery":
            out += _gallery(b[1], b[2], st, width)
        elif kind == "break":
            out.append(PageBreak())
    return out


def write_pdf(report, path):
    """Write ``report`` to ``path`` (PDF, A4)."""
    need_reportlab()
    from reportlab.lib.pagesizes import A4
    from reportlab.lib.units import mm
    from reportlab.platypus import SimpleDocTemplate
    f = _fonts()
    st = _styles(f)
    doc = SimpleDocTemplate(path, pagesize=A4, leftMargin=14 * mm, rightMargin=14 * mm,
                            topMargin=14 * mm, bottomMargin=16 * mm, title=report.title,
                            author="profileshift", subject=report.subtitle)

    def footer(canvas, d):
        canvas.saveState()
        canvas.setFont(f["regular"], 7)
        canvas.setFillColorRGB(0.35, 0.35, 0.35)
        canvas.drawString(14 * mm, 9 * mm, f"{report.title} \u2014 {report.subtitle}"[:130])
        canvas.drawRightString(A4[0] - 14 * mm, 9 * mm, f"page {d.page}")
        canvas.restoreState()

    doc.build(_flowables(report, st, f, doc.width, doc.height), onFirstPage=footer,
              onLaterPages=footer)
