#!/usr/bin/env python3
"""Generate the grid example survey ONCE, from PROJ (through pyproj), independently of
onesite's code: config/survey/grid_station.toml (UTM 33N, orthometric heights, a constant
geoid undulation), its GSI-8 and GSI-16 observation files, and the site example
config/sites/grid-example/ whose targets are the same marks in a coordinate CSV.

    pip install pyproj        # tested with pyproj 3.7.2 / PROJ 9.5.1
    python3 core/scripts/gen_grid_example.py

The targets are designed in the grid (e, n, H); each is observed from its setup by forming the
vector from the instrument centre (mark + instrument height along the ellipsoid normal) to the
sighted point (mark + reflector height along the station's normal) in the station's
north-east-down frame, from PROJ's ECEF coordinates. tests/survey_cli.rs checks that onesite
reduces the files back to the designed grid coordinates.
"""
import math
import os

import pyproj

N_M = 45.9  # geoid undulation, m
GRID = "EPSG:32633"
to_geo = pyproj.Transformer.from_crs(GRID, "EPSG:4326", always_xy=True)
to_ecef = pyproj.Transformer.from_crs("EPSG:4979", "EPSG:4978", always_xy=True)

STATIONS = {
    "A": ((601234.5678, 5340123.4567, 180.123), 1.600, "B"),
    "C": ((601262.0000, 5340101.0000, 180.450), 1.512, "A"),
}
MARKS = {
    "A": (601234.5678, 5340123.4567, 180.123),
    "B": (601456.1234, 5340333.2222, 181.000),
    "C": (601262.0000, 5340101.0000, 180.450),
}
TARGETS = {
    # id: (e, n, H, setup, reflector height)
    "G01": (601240.000, 5340140.000, 181.500, "A", 0.0),
    "G02": (601244.000, 5340140.500, 182.250, "A", 0.0),
    "G03": (601248.000, 5340141.000, 181.000, "A", 0.0),
    "G04": (601252.000, 5340141.500, 182.750, "A", 0.0),
    "P01": (601225.250, 5340110.125, 179.875, "A", 1.800),
    "G11": (601280.000, 5340095.000, 181.600, "C", 0.0),
    "G12": (601281.000, 5340099.000, 182.400, "C", 0.0),
    "G13": (601279.500, 5340104.000, 181.200, "C", 0.0),
    "P02": (601270.500, 5340085.750, 180.100, "C", 1.500),
}


def sub(a, b):
    return [x - y for x, y in zip(a, b)]


def add(a, b):
    return [x + y for x, y in zip(a, b)]


def mul(m, v):
    return [sum(m[i][k] * v[k] for k in range(3)) for i in range(3)]


def tr(m):
    return [[m[k][i] for k in range(3)] for i in range(3)]


def ecef(e, n, big_h):
    lon, lat = to_geo.transform(e, n)
    x, y, z = to_ecef.transform(lon, lat, big_h + N_M)
    return [x, y, z], lat, lon


def r_n_from_e(lat, lon):
    f, l = math.radians(lat), math.radians(lon)
    return [
        [-math.sin(f) * math.cos(l), -math.sin(f) * math.sin(l), math.cos(f)],
        [-math.sin(l), math.cos(l), 0.0],
        [-math.cos(f) * math.cos(l), -math.cos(f) * math.sin(l), -math.sin(f)],
    ]


def observe(setup):
    (e, n, h), hi, bs = STATIONS[setup]
    st, lat, lon = ecef(e, n, h)
    r = r_n_from_e(lat, lon)
    instr = add(st, mul(tr(r), [0.0, 0.0, -hi]))
    b = mul(r, sub(ecef(*MARKS[bs])[0], instr))
    az_b = math.atan2(b[1], b[0])
    out = []
    for tid, (te, tn, th, s, ht) in TARGETS.items():
        if s != setup:
            continue
        v = sub(mul(r, sub(ecef(te, tn, th)[0], instr)), [0.0, 0.0, ht])
        hz = (math.atan2(v[1], v[0]) - az_b) % (2 * math.pi)
        zen = math.atan2(math.hypot(v[0], v[1]), -v[2])
        out.append((tid, math.degrees(hz), math.degrees(zen), math.sqrt(sum(c * c for c in v)), ht))
    return out


def word(wi, info, value, width):
    data = 16 if width == 24 else 8
    sign = "-" if value < 0 else "+"
    return f"{wi:02d}{info}{sign}{abs(value):0{data}d} "


def ident(i, pid, width):
    data = 16 if width == 24 else 8
    return f"11{i:04d}+{pid:0>{data}} "


def gsi8(obs):
    # Hz in gon (unit 2), V in decimal degrees (3), slope in 1/10 mm (6), reflector in mm (0).
    lines = []
    for i, (tid, hz, zen, s, ht) in enumerate(obs, 1):
        lines.append(
            ident(i, tid, 16)
            + word(21, ".322", round(hz / 0.9 * 1e5), 16)
            + word(22, ".323", round(zen * 1e5), 16)
            + word(31, "..06", round(s * 1e4), 16)
            + word(87, "..10", round(ht * 1e3), 16)
        )
    return "\n".join(lines) + "\n"


def dms(deg):
    d = int(deg)
    m_full = (deg - d) * 60
    m = int(m_full)
    s = round((m_full - m) * 600)  # tenths of a second
    if s == 600:
        s, m = 0, m + 1
    if m == 60:
        m, d = 0, d + 1
    return d * 100000 + m * 1000 + s


def gsi16(obs):
    # Hz sexagesimal (unit 4), V in mil (5), slope in 1/100 mm (8), reflector in 1/10 mm (6).
    lines = []
    for i, (tid, hz, zen, s, ht) in enumerate(obs, 1):
        lines.append(
            "*"
            + ident(i, tid, 24)
            + word(21, ".324", dms(hz), 24)
            + word(22, ".325", round(zen / 360 * 6400 * 1e4), 24)
            + word(31, "..08", round(s * 1e5), 24)
            + word(87, "..16", round(ht * 1e4), 24)
        )
    return "\n".join(lines) + "\n"


def main():
    root = os.path.join(os.path.dirname(__file__), "..", "..", "config")
    survey = os.path.join(root, "survey")
    with open(os.path.join(survey, "grid_obs_a.gsi"), "w") as f:
        f.write(gsi8(observe("A")))
    with open(os.path.join(survey, "grid_obs_c.gsi"), "w") as f:
        f.write(gsi16(observe("C")))
    with open(os.path.join(survey, "grid_design.csv"), "w") as f:
        f.write("# The designed marks of grid_station.toml (EPSG:32633, orthometric H, N = 45.9 m)\n")
        f.write("id,e_m,n_m,H_m\n")
        for tid, (e, n, h, *_rest) in TARGETS.items():
            f.write(f"{tid},{e:.4f},{n:.4f},{h:.4f}\n")
    site = os.path.join(root, "sites", "grid-example")
    with open(os.path.join(site, "targets.csv"), "w") as f:
        f.write("# A total station's coordinate export: UTM 33N, orthometric heights\n")
        f.write('# crs = "EPSG:32633"\n# height = "orthometric"\n# geoid_undulation_m = 45.9\n')
        f.write("id,e_m,n_m,h_m\n")
        for tid, (e, n, h, *_rest) in TARGETS.items():
            if tid.startswith("G"):
                f.write(f"{tid},{e:.4f},{n:.4f},{h:.4f}\n")


if __name__ == "__main__":
    main()
