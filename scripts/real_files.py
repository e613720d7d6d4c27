"""Writes the files researchers' tools write, for `crates/cli/tests/real_files.rs`.

Usage: python scripts/real_files.py OUT_DIR

Pillow writes class masks in its modes (1, L, LA, P, I;16, RGB), numpy writes grids with
`savetxt` (its default space delimiter, commas, tabs) and `save` (.npy), and rasterio (GDAL)
writes DEMs the way GIS tools do: a projected DEM with a nodata value, SRTM-style int16 with
-32768, float32 with NaN nodata, a DEM in EPSG:4326, ZSTD / LERC / Deflate-with-predictor
compression, a cloud-optimised GeoTIFF with overviews and a two-band raster. Next to them,
`expected.json` records what each file holds (the arrays, the nodata cells, the pixel sizes), so
the Rust test compares terrawatt's readers with what the tools wrote. Dev and test tool only:
the product does not depend on Python.
"""

import json
import sys
from pathlib import Path

import numpy as np
import rasterio
from PIL import Image
from rasterio.transform import Affine, from_origin


def main(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(7)
    expected: dict = {"masks": {}, "grids": {}, "dems": {}}

    # Class masks, 5 wide and 4 high.
    classes = rng.integers(0, 2, size=(4, 5)).astype(np.uint8)
    Image.fromarray(classes.astype(bool)).save(out / "mask-1bit.png")  # mode "1"
    expected["masks"]["mask-1bit.png"] = classes.tolist()
    Image.fromarray(classes * 3).save(out / "mask-L.png")  # mode "L"
    expected["masks"]["mask-L.png"] = (classes * 3).tolist()
    la = np.stack([classes * 3, np.full_like(classes, 200)], axis=-1)
    Image.fromarray(la).save(out / "mask-LA.png")  # mode "LA"
    expected["masks"]["mask-LA.png"] = (classes * 3).tolist()
    # Pascal VOC style: indices 0..20 shown with a colour palette.
    voc = rng.integers(0, 21, size=(4, 5)).astype(np.uint8)
    p = Image.new("P", (5, 4))
    p.putdata(voc.flatten().tolist())
    p.putpalette([v for i in range(256) for v in ((i * 37) % 256, (i * 91) % 256, (i * 53) % 256)])
    p.save(out / "mask-P.png")
    expected["masks"]["mask-P.png"] = voc.tolist()
    # 16-bit gray (class ids above 255).
    wide = (classes.astype(np.uint16) * 1000 + 7)
    Image.fromarray(wide).save(out / "mask-I16.png")  # mode "I;16"
    expected["masks"]["mask-I16.png"] = wide.tolist()

    # Grids, as numpy writes them.
    grid = rng.uniform(20.0, 90.0, size=(4, 5))
    np.savetxt(out / "grid-default.txt", grid)
    np.savetxt(out / "grid-comma.csv", grid, delimiter=",")
    np.savetxt(out / "grid-tab.txt", grid, delimiter="\t", header="energy J/m")
    np.savetxt(out / "grid-int.txt", classes, fmt="%5d")
    np.save(out / "grid.npy", grid)
    expected["grids"] = {
        "grid-default.txt": grid.tolist(),
        "grid-comma.csv": grid.tolist(),
        "grid-tab.txt": grid.tolist(),
        "grid-int.txt": classes.astype(float).tolist(),
    }

    # DEMs, 6 wide and 4 high, 0.5 m pixels, UTM 15N.
    dem = rng.uniform(100.0, 110.0, size=(4, 6)).astype(np.float32)
    transform = from_origin(480_000.0, 4_980_000.0, 0.5, 0.5)

    def write(name, data, dtype="float32", crs="EPSG:32615", nodata=None, count=1, **opts):
        with rasterio.open(
            out / name, "w", driver="GTiff", width=data.shape[-1], height=data.shape[-2], count=count,
            dtype=dtype, crs=crs, transform=transform, nodata=nodata, **opts,
        ) as d:
            if count == 1:
                d.write(data.astype(dtype), 1)
            else:
                d.write(data.astype(dtype))

    holed = dem.copy()
    holed[0, 0] = -9999.0
    holed[2, 3] = -9999.0
    write("dem-nodata.tif", holed, nodata=-9999.0)
    srtm = np.round(dem).astype(np.int16)
    srtm[3, :2] = -32768
    write("dem-srtm-int16.tif", srtm, dtype="int16", nodata=-32768)
    nan = dem.copy()
    nan[1, 1] = np.nan
    write("dem-nan.tif", nan, nodata=float("nan"))
    write("dem-4326.tif", dem, crs="EPSG:4326")
    write("dem-zstd.tif", dem, compress="zstd", predictor=3)
    write("dem-deflate.tif", dem, compress="deflate", predictor=3)
    write("dem-lerc.tif", dem, compress="lerc")
    write("dem-two-bands.tif", np.stack([dem, dem]), count=2)
    # Rotated 30° (GDAL writes a ModelTransformationTag): its frame is read, not refused.
    rotated = Affine.translation(480_000.0, 4_980_000.0) * Affine.rotation(-30.0) * Affine.scale(0.5, -0.5)
    with rasterio.open(
        out / "dem-rotated.tif", "w", driver="GTiff", width=6, height=4, count=1, dtype="float32",
        crs="EPSG:32615", transform=rotated,
    ) as d:
        d.write(dem, 1)
    expected["rotated_transform"] = list(rotated)[:6]
    with rasterio.open(
        out / "dem-cog.tif", "w", driver="GTiff", width=6, height=4, count=1, dtype="float32",
        crs="EPSG:32615", transform=transform, tiled=True, blockxsize=16, blockysize=16,
    ) as d:
        d.write(dem, 1)
    with rasterio.open(out / "dem-cog.tif", "r+") as d:
        d.build_overviews([2], rasterio.enums.Resampling.average)

    def nodata_cells(mask):
        return [[int(x), int(y)] for y, x in zip(*np.nonzero(mask))]

    expected["dems"] = {
        "dem-nodata.tif": {"values": dem.astype(float).tolist(), "nodata": nodata_cells(holed == -9999.0)},
        "dem-srtm-int16.tif": {"values": srtm.astype(float).tolist(), "nodata": nodata_cells(srtm == -32768)},
        "dem-nan.tif": {"values": dem.astype(float).tolist(), "nodata": nodata_cells(np.isnan(nan))},
        "dem-zstd.tif": {"values": dem.astype(float).tolist(), "nodata": []},
        "dem-deflate.tif": {"values": dem.astype(float).tolist(), "nodata": []},
        "dem-cog.tif": {"values": dem.astype(float).tolist(), "nodata": []},
    }
    expected["refused"] = {
        "dem-4326.tif": "geographic CRS (EPSG:4326)",
        "dem-lerc.tif": "LERC",
        "dem-two-bands.tif": "one band",
        "grid.npy": "NumPy .npy file",
    }
    expected["pixel_size_m"] = 0.5
    expected["top_left"] = [480_000.0, 4_980_000.0]
    (out / "expected.json").write_text(json.dumps(expected))


if __name__ == "__main__":
    main(Path(sys.argv[1]))
