"""Reads a map_server map the way Nav2 loads it, for `crates/cli/tests/real_files.rs`.

Usage: python scripts/read_nav2.py MAP.yaml > map.json

PyYAML reads the YAML, Pillow the image; the pixels become the OccupancyGrid that Nav2's
map_server publishes (nav2_map_server map_io: shade = pixel / 255; in `mode: raw` the value is
round(shade * 255), kept when 0..100, else -1; grid row 0 is the image's bottom row), and each
value the cost Nav2's static layer gives it with `trinary_costmap: false` and
`lethal_cost_threshold: 100` (>= 100: 254, -1: 255, else int(v / 100 * 254)). Prints JSON.
Dev and test tool only: the product does not depend on Python.
"""

import json
import sys
from pathlib import Path

import yaml
from PIL import Image


def main(path: Path) -> None:
    doc = yaml.safe_load(path.read_text())
    for key in ("image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh", "mode"):
        if key not in doc:
            raise SystemExit(f"{path}: no `{key}`")
    if doc["mode"] != "raw":
        raise SystemExit(f"{path}: mode {doc['mode']!r}, expected raw")
    img = Image.open(path.parent / doc["image"])
    if img.mode != "L":
        raise SystemExit(f"{path}: image mode {img.mode}, expected 8-bit gray")
    w, h = img.size
    pixels = list(img.getdata())
    data = []
    for row in range(h - 1, -1, -1):  # the OccupancyGrid starts at the image's bottom row
        for col in range(w):
            value = round(pixels[row * w + col] / 255.0 * 255.0)
            data.append(value if value <= 100 else -1)

    def cost(v: int) -> int:
        if v == -1:
            return 255
        if v >= 100:
            return 254
        return int(v / 100 * 254)

    json.dump(
        {
            "width": w,
            "height": h,
            "resolution": float(doc["resolution"]),
            "origin": [float(x) for x in doc["origin"]],
            "data": data,
            "costs": [cost(v) for v in data],
        },
        sys.stdout,
    )


if __name__ == "__main__":
    main(Path(sys.argv[1]))
