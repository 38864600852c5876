"""Check a report.html: its structure, and how headless Chromium renders it.

Usage: python render_check.py REPORT.html OUT.png

Prints one JSON object:
- "header": the summary table's data-key -> data-value;
- "svgs": per <svg>: id, drawable elements (outside defs / clipPath / pattern),
  its layout rectangle and content bounding box as the browser computes them
  (getBoundingClientRect, getBBox), and from the screenshot the number of distinct
  colours and the fraction of pixels that differ from the picture's background;
- "external": attributes that reference anything outside the file;
- "scripts": number of <script> elements; "unclosed": tags left open;
- "screenshot": OUT.png, the whole page at 1400 px wide.

The layout comes from a copy of the report with a small script appended that writes
the measurements into the DOM (read back with --dump-dom), so the report itself
needs no script. Exit status 1 with a message on stderr when the page cannot be
parsed or rendered.
"""
import json
import os
import subprocess
import sys
import tempfile
from html.parser import HTMLParser

from PIL import Image

HERE = os.path.dirname(os.path.abspath(__file__))
DRAWABLE = {"path", "polygon", "polyline", "line", "circle", "ellipse", "rect", "text"}
NON_RENDERED = {"defs", "clippath", "pattern", "mask", "marker", "symbol"}
VOID = {"meta", "br", "img", "hr", "input", "link"}

MEASURE = """
<script>
(function () {
  var out = [];
  var svgs = document.querySelectorAll('svg');
  for (var i = 0; i < svgs.length; i++) {
    var s = svgs[i], r = s.getBoundingClientRect(), b = {width: 0, height: 0};
    try { b = s.getBBox(); } catch (e) {}
    out.push({id: s.id, x: r.left + window.scrollX, y: r.top + window.scrollY,
              w: r.width, h: r.height, bw: b.width, bh: b.height});
  }
  var pre = document.createElement('pre');
  pre.id = 'torse-layout';
  pre.textContent = JSON.stringify({svgs: out, height: document.documentElement.scrollHeight,
                                    width: document.documentElement.scrollWidth});
  document.body.appendChild(pre);
})();
</script>
"""


class Structure(HTMLParser):
    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.stack = []
        self.header = {}
        self.svgs = []
        self.external = []
        self.scripts = 0
        self.mismatched = []
        self.hidden_depth = 0

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        for k, v in attrs:
            if k in ("src", "href", "xlink:href") and v and not v.startswith("#"):
                self.external.append(f"{tag} {k}={v}")
            if v and "url(" in v and "url(#" not in v:
                self.external.append(f"{tag} {k}={v}")
        if tag == "script":
            self.scripts += 1
        if tag == "tr" and "data-key" in a:
            self.header[a["data-key"]] = a.get("data-value")
        if tag == "svg":
            self.svgs.append({"id": a.get("id", ""), "drawable": 0})
        if tag in NON_RENDERED:
            self.hidden_depth += 1
        if tag in DRAWABLE and self.svgs and "svg" in self.stack and self.hidden_depth == 0:
            self.svgs[-1]["drawable"] += 1
        if tag not in VOID:
            self.stack.append(tag)

    def handle_startendtag(self, tag, attrs):
        # <path .../>: counted as a start tag without pushing it
        self.handle_starttag(tag, attrs)
        if tag not in VOID and self.stack and self.stack[-1] == tag:
            self.stack.pop()
            if tag in NON_RENDERED:
                self.hidden_depth -= 1

    def handle_endtag(self, tag):
        if tag in VOID:
            return
        if not self.stack or self.stack[-1] != tag:
            self.mismatched.append(f"</{tag}> with open {self.stack[-3:]}")
            if tag in self.stack:
                while self.stack and self.stack.pop() != tag:
                    pass
            return
        self.stack.pop()
        if tag in NON_RENDERED:
            self.hidden_depth -= 1


def browser(*args):
    cmd = ["bash", os.path.join(HERE, "browser.sh"), *args]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed ({r.returncode}):\n{r.stderr[-4000:]}")
    return r.stdout


def main():
    if len(sys.argv) != 3:
        sys.exit("usage: render_check.py REPORT.html OUT.png")
    page, png = os.path.abspath(sys.argv[1]), os.path.abspath(sys.argv[2])
    text = open(page, encoding="utf-8").read()
    st = Structure()
    st.feed(text)
    st.close()

    # layout, measured in an instrumented copy next to the report
    with tempfile.TemporaryDirectory() as tmp:
        copy = os.path.join(tmp, "measure.html")
        i = text.rfind("</body>")
        if i < 0:
            sys.exit(f"{page}: no </body>")
        with open(copy, "w", encoding="utf-8") as f:
            f.write(text[:i] + MEASURE + text[i:])
        dom = browser("dump-dom", copy)
    start = dom.find('<pre id="torse-layout">')
    if start < 0:
        sys.exit(f"{page}: the browser did not run the measuring script:\n{dom[:2000]}")
    start = dom.find(">", start) + 1
    end = dom.find("</pre>", start)
    import html as _html

    layout = json.loads(_html.unescape(dom[start:end]))
    height = int(min(max(layout["height"], 200), 30000)) + 10
    browser("screenshot", page, png, f"1400,{height}")
    im = Image.open(png).convert("RGB")

    svgs = []
    for parsed, lay in zip(st.svgs, layout["svgs"]):
        x0, y0 = int(lay["x"]) + 2, int(lay["y"]) + 2
        x1, y1 = int(lay["x"] + lay["w"]) - 2, int(lay["y"] + lay["h"]) - 2
        x1, y1 = min(x1, im.width), min(y1, im.height)
        colours, coverage = 0, 0.0
        if x1 > x0 and y1 > y0:
            crop = im.crop((x0, y0, x1, y1))
            # the picture's background is its most common colour
            counts = crop.getcolors(maxcolors=1 << 24) or []
            total = sum(c for c, _ in counts)
            bg = max(counts)[1] if counts else (255, 255, 255)
            quant = {(p[0] >> 3, p[1] >> 3, p[2] >> 3) for _, p in counts}
            colours = len(quant)
            near_bg = sum(c for c, p in counts if max(abs(p[k] - bg[k]) for k in range(3)) <= 8)
            coverage = 1.0 - near_bg / total if total else 0.0
        svgs.append({**parsed, "rect": [lay["x"], lay["y"], lay["w"], lay["h"]],
                     "bbox": [lay["bw"], lay["bh"]], "colours": colours, "coverage": coverage})
    print(json.dumps({
        "header": st.header,
        "svgs": svgs,
        "svg_count_layout": len(layout["svgs"]),
        "external": st.external,
        "scripts": st.scripts,
        "unclosed": st.stack,
        "mismatched": st.mismatched[:20],
        "page": [layout["width"], layout["height"]],
        "screenshot": png,
        "screenshot_size": [im.width, im.height],
    }))


if __name__ == "__main__":
    main()
