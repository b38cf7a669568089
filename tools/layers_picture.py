"""Draw docs/layers.svg: the layers of the package and the plugin, from the tree.

    python tools/layers_picture.py            # writes docs/layers.svg

The modules of each layer are the ``*.py`` files of ``core/<layer>/`` (and of
``plugin/`` and ``plugin/tools/``), so a rerun after a module is added, moved or removed redraws the
picture; which layer may import which is read from ``ALLOWED`` in
tests/test_layout.py.  Plain SVG written by hand (standard library only): the
modules that carry the one-parser, one-result flow are drawn in colour.
"""

import ast
import html
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "layers.svg"

#: role of each band, one line
ROLES = {
    "plugin": "QGIS Processing provider and algorithms: QGIS layers in, sinks out (never imported by core)",
    "commands": "the profileshift command: argparse, messages, exit status 2 on bad input",
    "outputs": "results.csv, GeoPackage / GeoJSON / shapefile, QML styles, pictures, atomic writing",
    "measurement": "pseudo-parallaxes from images (scipy, Pillow)",
    "method": "frames, the reduction (rigorous, paper, adjusted), accuracy, many series, stereopairs",
    "input": "one door for input: tables, the survey file and model, CRS and grid factors",
    "statistics": "distributions and tests, numpy only",
    "data": "demo surveys, QML styles",
}
#: the flow, in order: (layer, module, what it holds)
FLOW = [("input", "tables", "RawTable"), ("input", "survey", "build_survey"),
        ("input", "model", "Survey"), ("method", "dispatch", "reduce_survey"),
        ("method", "results", "Results"), ("outputs", "writing", "write_outputs")]
COLOURS = {"plugin": "#f2f2f2", "commands": "#e8eef8", "outputs": "#e6f2e6",
           "measurement": "#e3f1f4",
           "method": "#fdf1dc", "input": "#f8e6e6", "statistics": "#ece6f5",
           "data": "#f4f4e8"}
EDGE = {"plugin": "#8c8c8c", "commands": "#5b7db3", "outputs": "#4c9a4c",
        "measurement": "#3d8ea0",
        "method": "#c88b1f", "input": "#b35b5b", "statistics": "#7a5bb3", "data": "#9a9a4c"}
FLOW_FILL = "#c0392b"

W = 1000                 # picture width, px
M = 20                   # outer margin
CH = 7.83                # advance of DejaVu Sans Mono at 13 px
CHIP_H, CHIP_GAP = 22, 8
TITLE_H = 50


def allowed():
    """``ALLOWED`` of tests/test_layout.py (layer -> layers it may import)."""
    tree = ast.parse((ROOT / "tests" / "test_layout.py").read_text(encoding="utf-8"))
    for node in tree.body:
        if isinstance(node, ast.Assign) and getattr(node.targets[0], "id", "") == "ALLOWED":
            return ast.literal_eval(node.value)
    raise SystemExit("ALLOWED not found in tests/test_layout.py")


def modules(folder):
    """Module names of ``folder`` (its ``*.py`` files but ``__init__``), sorted."""
    return sorted(p.stem for p in folder.glob("*.py") if p.stem != "__init__")


def text(x, y, s, size=13, weight="normal", anchor="start", fill="#222", mono=False,
         style="normal"):
    fam = "DejaVu Sans Mono, monospace" if mono else "DejaVu Sans, Arial, sans-serif"
    return (f'<text x="{x:.1f}" y="{y:.1f}" font-family="{fam}" font-size="{size}" '
            f'font-weight="{weight}" font-style="{style}" text-anchor="{anchor}" '
            f'fill="{fill}">{html.escape(s)}</text>')


def chips(names, x0, y0, width, layer, flow):
    """SVG of the module chips of one band, wrapped to ``width``; their height."""
    out, x, y = [], x0, y0
    for name in names:
        label = f"{flow[name]} {name}" if name in flow else name
        w = len(label) * CH + 14
        if x + w > x0 + width and x > x0:
            x, y = x0, y + CHIP_H + CHIP_GAP
        on = name in flow
        out.append(f'<rect x="{x:.1f}" y="{y:.1f}" width="{w:.1f}" height="{CHIP_H}" rx="5" '
                   f'fill="{FLOW_FILL if on else "white"}" stroke="{FLOW_FILL if on else EDGE[layer]}"'
                   f' stroke-width="1"/>')
        out.append(text(x + 7, y + 15.5, label, mono=True, fill="white" if on else "#222",
                        weight="bold" if on else "normal"))
        x += w + CHIP_GAP
    return out, y + CHIP_H - y0


def band(layer, label, names, x, y, w, flow, h_min=0, role=None):
    """A layer: its name, role and modules in a box; SVG and height."""
    inner, h_chips = chips(names, x + 14, y + 50, w - 28, layer, flow)
    h = max(50 + h_chips + 14, h_min)
    out = [f'<rect x="{x:.1f}" y="{y:.1f}" width="{w:.1f}" height="{h:.1f}" rx="9" '
           f'fill="{COLOURS[layer]}" stroke="{EDGE[layer]}" stroke-width="1.6"'
           + (' stroke-dasharray="6 4"' if layer == "plugin" else "") + '/>',
           text(x + 14, y + 22, label, size=15, weight="bold", fill=EDGE[layer]),
           text(x + 14, y + 40, role or ROLES[layer], size=12, fill="#444")]
    return out + inner, h


def arrow(x, y1, y2, label="", colour="#555"):
    """A downward arrow from y1 to y2 at x, labelled on its right."""
    out = [f'<line x1="{x:.1f}" y1="{y1:.1f}" x2="{x:.1f}" y2="{y2 - 7:.1f}" stroke="{colour}" '
           f'stroke-width="1.8"/>',
           f'<path d="M {x - 5:.1f} {y2 - 9:.1f} L {x + 5:.1f} {y2 - 9:.1f} L {x:.1f} {y2:.1f} Z" '
           f'fill="{colour}"/>']
    if label:
        out.append(text(x + 9, (y1 + y2) / 2 + 4, label, size=11.5, fill=colour, style="italic"))
    return out


def row(specs, y, gap=24):
    """Bands side by side, of equal height: ``specs`` of (layer, label, names,
    width, flow, role); SVG, height and the x of each band."""
    xs, x = [], M
    for spec in specs:
        xs.append(x)
        x += spec[3] + gap
    heights = [band(l, lab, n, x0, y, w, f, role=r)[1]
               for (l, lab, n, w, f, r), x0 in zip(specs, xs)]
    svg = []
    for (l, lab, n, w, f, r), x0 in zip(specs, xs):
        svg += band(l, lab, n, x0, y, w, f, h_min=max(heights), role=r)[0]
    return svg, max(heights), xs


def picture():
    rules = allowed()
    flow = {}
    for i, (layer, mod, what) in enumerate(FLOW):
        flow.setdefault(layer, {})[mod] = f"{i + 1}"
    mods = {layer: modules(ROOT / "core" / layer) for layer in rules if layer != "data"}
    mods["plugin"] = modules(ROOT / "plugin") + [f"tools/{m}" for m in
                                                 modules(ROOT / "plugin" / "tools")]
    body = [text(M, 30, "profileshift: the layers of core/, and the two front ends on top",
                 size=18, weight="bold"),
            text(M, 47, "each layer imports only the layers below it "
                 "(tests/test_layout.py: no import cycles, lazy imports included)",
                 size=12.5, fill="#444")]
    full = W - 2 * M
    gap_y = 34
    side = 250
    y = TITLE_H + 14
    # 1. the two front ends
    w_cmd = 340
    svg, h, xs = row([("commands", "core/commands/", mods["commands"], w_cmd,
                       flow.get("commands", {}), "the profileshift command (CLI)"),
                      ("plugin", "plugin/  (QGIS; outside the package)", mods["plugin"],
                       full - w_cmd - 24, {}, "Processing algorithms: QGIS layers in, "
                       "feature sinks out; core never imports it")], y)
    body += svg
    y_next = y + h + gap_y
    body += arrow(xs[0] + 120, y + h, y_next, "imports")
    body += arrow(xs[1] + 120, y + h, y_next, "imports outputs, measurement, method, input")
    y = y_next
    # 2. outputs and measurement, with data beside them
    w_meas = 300
    svg, h, xs = row([("outputs", "core/outputs/", mods["outputs"], full - side - w_meas - 48,
                       flow.get("outputs", {}), "CSV, layers, QML styles, pictures, atomic "
                       "writing"),
                      ("measurement", "core/measurement/", mods["measurement"], w_meas, {},
                       None),
                      ("data", "core/data/", [], side, {},
                       "demo surveys, QML styles")], y)
    body += svg
    body.append(text(xs[2] + 14, y + 60, "imported by outputs and commands;", size=12,
                     fill="#444", style="italic"))
    body.append(text(xs[2] + 14, y + 76, "imports nothing", size=12, fill="#444",
                     style="italic"))
    y_next = y + h + gap_y
    body += arrow(xs[0] + 120, y + h, y_next, "imports")
    body += arrow(xs[1] + 120, y + h, y_next, "imports")
    skips = sorted(rules["outputs"] - {"method", "data"})
    body.append(text(xs[2] + side - 14, y + h + 22,
                     f"(outputs and commands may also import {' and '.join(skips)})",
                     size=11.5, fill="#555", anchor="end", style="italic"))
    y = y_next
    # 3. method
    svg, h, xs = row([("method", "core/method/", mods["method"], full, flow.get("method", {}),
                       None)], y)
    body += svg
    y_next = y + h + gap_y
    assert rules["method"] == {"input", "statistics"}, rules["method"]
    w_in = (full - 24) * 0.64
    body += arrow(M + 120, y + h, y_next, "imports")
    body += arrow(M + w_in + 24 + 120, y + h, y_next, "imports")
    y = y_next
    # 4. input and statistics
    svg, h, xs = row([("input", "core/input/", mods["input"], w_in, flow.get("input", {}),
                       None),
                      ("statistics", "core/statistics/", mods["statistics"],
                       full - w_in - 24, {}, None)], y)
    body += svg
    # the flow, spelled out under the bands
    y_flow = y + h + 32
    steps = [f"{i + 1} {mod}.{what}" for i, (_, mod, what) in enumerate(FLOW)]
    body += [f'<rect x="{M}" y="{y_flow - 14}" width="14" height="14" rx="3" fill="{FLOW_FILL}"/>',
             text(M + 22, y_flow - 2, "the one-parser, one-result flow (numbered in the boxes):",
                  size=13, weight="bold"),
             text(M + 22, y_flow + 18, "survey.toml + CSV, or QGIS layers  \u2192  "
                  + "  \u2192  ".join(steps[:3]), size=13),
             text(M + 22, y_flow + 37, "\u2192  " + steps[3] + " (the dispatch by method)  "
                  "\u2192  " + steps[4], size=13),
             text(M + 22, y_flow + 56, "\u2192  " + steps[5] + " (CLI: CSV, GeoPackage, "
                  "pictures), or the plugin's feature sinks from the same columns", size=13)]
    height = y_flow + 72
    return (f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{height:.0f}" '
            f'viewBox="0 0 {W} {height:.0f}">\n'
            f'<rect width="{W}" height="{height:.0f}" fill="white"/>\n'
            + "\n".join(body) + "\n</svg>\n")


def main():
    OUT.write_text(picture(), encoding="utf-8")
    print(f"wrote {OUT.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
