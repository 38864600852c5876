"""What a screenshot shows: how much of it is drawn and in how many colours.

Usage: python png_stats.py IMAGE.png

Prints {"ok": bool, "size": [w, h], "colours": n, "drawn_fraction": f}: the number
of distinct colours, and the fraction of pixels that differ from the most common
one (the background). ok is false (exit 3) when nothing is drawn.
"""
import json
import sys

from PIL import Image


def main():
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        sys.exit(2)
    try:
        im = Image.open(sys.argv[1]).convert("RGB")
    except Exception as e:  # unreadable image: bad input
        print(json.dumps({"ok": False, "error": repr(e)}))
        sys.exit(2)
    counts = im.getcolors(maxcolors=1 << 24) or []
    total = im.size[0] * im.size[1]
    background = max(counts)[0] if counts else total
    drawn = 1.0 - background / total
    out = {"ok": drawn > 0.0, "size": list(im.size), "colours": len(counts), "drawn_fraction": drawn}
    print(json.dumps(out))
    sys.exit(0 if out["ok"] else 3)


if __name__ == "__main__":
    main()
