#!/usr/bin/env python3
"""Writes the bundled example terrains (ESRI ASCII grids) and release areas (GeoJSON).

    python3 scripts/make_terrain.py            # (re)writes examples/terrain/
    python3 scripts/make_terrain.py --check    # fails if the committed files differ

Three topographies, small enough for CI-sized runs (lab scale: metres, not kilometres; a
3D SPH run resolves the release thickness with several particles, so a real-scale slope
would need millions of them):

* parabolic_slope.asc: AvaFrame's idealised parabola (topography "PF" of its test
  suite): h(x) = C (1 - x/f)^2 for x < f, flat beyond, with C = 0.5 m of drop over
  f = 1.5 m; the slope is 33.7 degrees at the top and eases to zero where the runout
  flat begins. Uniform across the slope (z).
* slope_2d.csv: the same parabola as a 2-D scene's profile (distance,height rows every
  5 cm, piecewise linear between them), for examples/slope_2d.toml.
* alpine_gully.asc: a real-looking mountainside: a concave slope from 0.55 m down to a
  valley floor, cut by a gully that meanders down its middle, with a cirque at the top
  and a smooth roughness made of a fixed sum of sines (no random numbers, so the file is
  the same on every machine). alpine_gully_release.geojson outlines the cirque in the
  grid's map coordinates, as a GIS tool would export it.

Only the Python standard library is used.
"""
import math
import sys
from pathlib import Path

OUT = Path(__file__).resolve().parent.parent / "examples" / "terrain"


def asc(heights, cellsize, xll, yll):
    """ESRI ASCII grid text; heights[row][col], row 0 the northernmost."""
    nrows, ncols = len(heights), len(heights[0])
    lines = [
        f"ncols {ncols}",
        f"nrows {nrows}",
        f"xllcorner {xll}",
        f"yllcorner {yll}",
        f"cellsize {cellsize}",
        "NODATA_value -9999",
    ]
    for row in heights:
        lines.append(" ".join(f"{h:.5f}" for h in row))
    return "\n".join(lines) + "\n"


def parabola(x):
    """AvaFrame's PF topography at lab scale: 0.5 m of drop over 1.5 m, then flat."""
    drop, flat_at = 0.5, 1.5
    return drop * (1.0 - x / flat_at) ** 2 if x < flat_at else 0.0


def parabolic_slope():
    length, cs = 2.4, 0.02
    ncols, nrows = round(length / cs), 4
    row = [parabola((c + 0.5) * cs) for c in range(ncols)]
    return asc([row] * nrows, cs, 0.0, 0.0)


def slope_2d():
    step, n = 0.05, 48
    rows = [f"{k * step:.2f},{parabola(k * step):.5f}" for k in range(n + 1)]
    return "distance,height\n" + "\n".join(rows) + "\n"


# The alpine gully's grid: 1.2 m east-west, 0.8 m north-south, 2 cm cells, georeferenced
# as a Swiss LV95 tile would be.
GULLY_CS, GULLY_NX, GULLY_NZ = 0.02, 60, 40
GULLY_XLL, GULLY_YLL = 2600000.0, 1200000.0


def gully_height(x, z):
    """Elevation at scene (x east, z south) [m]."""
    # Concave main slope falling eastwards, then a gently tilted valley floor.
    s = min(x / 0.9, 1.0)
    main = 0.55 * (1.0 - s) ** 1.6 + 0.03 * (1.2 - x)
    # A gully meandering down the middle (z = 0.4 m), 0.12 m wide, deepest mid-slope.
    centre = 0.4 + 0.05 * math.sin(4.0 * x)
    depth = 0.06 * math.sin(math.pi * min(x / 1.0, 1.0))
    gully = -depth * math.exp(-(((z - centre) / 0.12) ** 2))
    # A cirque (a bowl) at the top of the gully.
    cirque = -0.04 * math.exp(-(((x - 0.18) / 0.12) ** 2 + ((z - 0.4) / 0.16) ** 2))
    # Side ridges, higher towards the north and south edges.
    ridges = 0.05 * ((z - 0.4) / 0.4) ** 2 * (1.0 - s)
    rough = 0.004 * math.sin(23.0 * x + 3.0 * z) * math.cos(17.0 * z - 2.0 * x) + 0.002 * math.sin(41.0 * x * z + 1.0)
    return main + gully + cirque + ridges + rough


def alpine_gully():
    heights = [[gully_height((c + 0.5) * GULLY_CS, (r + 0.5) * GULLY_CS) for c in range(GULLY_NX)] for r in range(GULLY_NZ)]
    return asc(heights, GULLY_CS, GULLY_XLL, GULLY_YLL)


def alpine_gully_release():
    """The cirque's release area: an ellipse of 16 points, in easting/northing."""
    north = GULLY_YLL + GULLY_NZ * GULLY_CS
    ring = []
    for k in range(17):
        a = 2.0 * math.pi * (k % 16) / 16
        x, z = 0.17 + 0.09 * math.cos(a), 0.4 + 0.12 * math.sin(a)
        ring.append(f"[{GULLY_XLL + x:.4f}, {north - z:.4f}]")
    return (
        '{"type": "FeatureCollection", "features": [\n'
        '  {"type": "Feature", "properties": {"name": "cirque", "thickness_m": 0.04},\n'
        '   "geometry": {"type": "Polygon", "coordinates": [[' + ", ".join(ring) + "]]}}\n"
        "]}\n"
    )


FILES = {
    "parabolic_slope.asc": parabolic_slope,
    "alpine_gully.asc": alpine_gully,
    "alpine_gully_release.geojson": alpine_gully_release,
    "slope_2d.csv": slope_2d,
}


def main():
    check = "--check" in sys.argv[1:]
    stale = []
    for name, make in FILES.items():
        text = make()
        path = OUT / name
        if check:
            if not path.exists() or path.read_text() != text:
                stale.append(name)
        else:
            OUT.mkdir(parents=True, exist_ok=True)
            path.write_text(text)
            print(f"wrote {path}")
    if stale:
        sys.exit(f"make_terrain.py --check: {', '.join(stale)} differ from what the script writes; run python3 scripts/make_terrain.py")


if __name__ == "__main__":
    main()
