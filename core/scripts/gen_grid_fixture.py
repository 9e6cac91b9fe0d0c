#!/usr/bin/env python3
"""Generate core/tests/fixtures/grid.json ONCE, from PROJ (through pyproj), as an independent
reference for onesite-core's projected grids (core/src/crs).

    pip install pyproj        # tested with pyproj 3.7.2 / PROJ 9.5.1
    python3 core/scripts/gen_grid_fixture.py > core/tests/fixtures/grid.json

Each case names the grid as onesite's files do (`crs`, optionally `helmert`), and PROJ's own
pipeline for it, built here from the parameters (not from onesite's strings):
  forward   -- datum geodetic (lon, lat) -> grid (e, n): the projection alone;
  to_wgs84  -- datum geodetic + ellipsoidal height -> WGS-84 geodetic + height, through
               geocentric coordinates and PROJ's `helmert` (position vector or coordinate
               frame convention, as stated), or nothing for WGS-84 / GRS80 grids.
Points cover both hemispheres, the central meridian, zone edges and beyond (3.5 deg out),
the equator on the south false northing, high latitudes and the antimeridian.
The random draws use a fixed seed, so re-running gives the same file for the same PROJ.
"""
import json
import random

import pyproj

WGS84_GEOD = "+proj=longlat +ellps=WGS84"


def utm(zone, south):
    return f"+proj=utm +zone={zone}{' +south' if south else ''} +ellps=WGS84"


CASES = [
    # (onesite crs, onesite helmert or None, PROJ projection, PROJ ellps,
    #  PROJ helmert params or None, central meridian, list of latitude bands)
    ("EPSG:32633", None, utm(33, False), "WGS84", None, 15.0, [(0.0, 84.0)]),
    ("EPSG:32631", None, utm(31, False), "WGS84", None, 3.0, [(0.0, 72.0)]),
    ("EPSG:32755", None, utm(55, True), "WGS84", None, 147.0, [(-80.0, 0.0)]),
    ("EPSG:32719", None, utm(19, True), "WGS84", None, -69.0, [(-56.0, 0.0)]),
    ("EPSG:32601", None, utm(1, False), "WGS84", None, -177.0, [(0.0, 70.0)]),
    ("EPSG:32760", None, utm(60, True), "WGS84", None, 177.0, [(-70.0, 0.0)]),
    ("EPSG:25832", None, "+proj=utm +zone=32 +ellps=GRS80", "GRS80", None, 9.0, [(35.0, 72.0)]),
    (
        "EPSG:2193",
        None,
        "+proj=tmerc +lat_0=0 +lon_0=173 +k=0.9996 +x_0=1600000 +y_0=10000000 +ellps=GRS80",
        "GRS80",
        None,
        173.0,
        [(-48.0, -34.0)],
    ),
    (
        "EPSG:31467",
        None,
        "+proj=tmerc +lat_0=0 +lon_0=9 +k=1 +x_0=3500000 +y_0=0 +ellps=bessel",
        "bessel",
        ("position_vector", [598.1, 73.7, 418.2, 0.202, 0.045, -2.455, 6.7]),
        9.0,
        [(47.0, 55.0)],
    ),
    (
        "EPSG:27700",
        None,
        "+proj=tmerc +lat_0=49 +lon_0=-2 +k=0.9996012717 +x_0=400000 +y_0=-100000 +ellps=airy",
        "airy",
        ("position_vector", [446.448, -125.157, 542.060, 0.1502, 0.2470, 0.8421, -20.4894]),
        -2.0,
        [(49.5, 60.0)],
    ),
    # A user-defined transverse Mercator (south-west false origin, a scale factor) with a
    # Helmert given in the coordinate-frame convention.
    (
        "+proj=tmerc +lat_0=-30 +lon_0=25 +k=0.9999 +x_0=250000 +y_0=300000 +ellps=intl +units=m",
        ("coordinate_frame", [-104.1, -49.1, -9.9, 0.971, -2.917, 0.714, -11.68]),
        "+proj=tmerc +lat_0=-30 +lon_0=25 +k=0.9999 +x_0=250000 +y_0=300000 +ellps=intl",
        "intl",
        ("coordinate_frame", [-104.1, -49.1, -9.9, 0.971, -2.917, 0.714, -11.68]),
        25.0,
        [(-34.0, -26.0)],
    ),
    # The same shift in the position-vector convention, on a GRS80 ellipsoid.
    (
        "+proj=tmerc +lat_0=0 +lon_0=21 +k=1 +x_0=7500000 +y_0=0 +ellps=GRS80 +units=m",
        ("position_vector", [0.5, -1.2, 2.0, 0.01, -0.02, 0.03, 0.4]),
        "+proj=tmerc +lat_0=0 +lon_0=21 +k=1 +x_0=7500000 +y_0=0 +ellps=GRS80",
        "GRS80",
        ("position_vector", [0.5, -1.2, 2.0, 0.01, -0.02, 0.03, 0.4]),
        21.0,
        [(40.0, 60.0)],
    ),
]


def to_wgs84_pipeline(ellps, helmert):
    if helmert is None:
        return None
    conv, (x, y, z, rx, ry, rz, s) = helmert
    return pyproj.Transformer.from_pipeline(
        "+proj=pipeline "
        f"+step +proj=cart +ellps={ellps} "
        f"+step +proj=helmert +x={x!r} +y={y!r} +z={z!r} +rx={rx!r} +ry={ry!r} +rz={rz!r} "
        f"+s={s!r} +convention={conv} "
        "+step +inv +proj=cart +ellps=WGS84"
    )


def main():
    rng = random.Random(20261216)
    cases = []
    for crs, our_helmert, proj, ellps, helmert, cm, bands in CASES:
        fwd = pyproj.Transformer.from_pipeline(
            f"+proj=pipeline +step +proj=unitconvert +xy_in=deg +xy_out=rad +step {proj}"
        )
        shift = to_wgs84_pipeline(ellps, helmert)
        lat_lo, lat_hi = bands[0]
        pts = []
        # Central meridian, zone edges (3 deg), beyond them (3.5 deg), random inside.
        for dlon in (0.0, -3.0, 3.0, -3.5, 3.5):
            for lat in (lat_lo, 0.5 * (lat_lo + lat_hi), lat_hi):
                pts.append((lat, cm + dlon))
        for _ in range(12):
            pts.append((rng.uniform(lat_lo, lat_hi), cm + rng.uniform(-3.0, 3.0)))
        points = []
        for lat, lon in pts:
            if lon > 180.0:
                lon -= 360.0
            if lon < -180.0:
                lon += 360.0
            h = rng.uniform(-50.0, 3000.0)
            e, n = fwd.transform(lon, lat)
            if shift is None:
                wlon, wlat, wh = lon, lat, h
            else:
                wlon, wlat, wh = shift.transform(lon, lat, h)
            points.append(
                {
                    "datum_lat_deg": lat,
                    "datum_lon_deg": lon,
                    "e_m": e,
                    "n_m": n,
                    "h_datum_m": h,
                    "lat_deg": wlat,
                    "lon_deg": wlon,
                    "h_m": wh,
                }
            )
        case = {"crs": crs, "proj_reference": proj, "points": points}
        if our_helmert is not None:
            conv, p = our_helmert
            case["helmert"] = {"convention": conv, "params": p}
        cases.append(case)
    out = {
        "source": f"pyproj {pyproj.__version__}, PROJ {pyproj.proj_version_str}; "
        "generated by core/scripts/gen_grid_fixture.py",
        "cases": cases,
    }
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
