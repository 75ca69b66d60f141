"""Reads a scan, flattens its largest component into disks and writes the checkerboard render.

usage: flatten_scan.py SCAN ISO [OUT_PREFIX]
"""
import sys

import isoparam


def main(argv):
    if len(argv) < 3:
        print(__doc__.strip().splitlines()[-1], file=sys.stderr)
        return 2
    path, iso = argv[1], float(argv[2])
    out = argv[3] if len(argv) > 3 else ""
    field = isoparam.read_field(path)
    # The largest component, cut into disks (closed pieces in two, handles by a cut graph).
    disks = isoparam.flatten_disks(field, iso, components="largest")
    for chart in disks.charts:
        print(f"{chart.name}: {len(chart.positions)} vertices, {chart.flipped} flipped")
    if isoparam.pictures_built:
        isoparam.write_checkerboard(disks, out + "checker.png", checks=16)  # the surface, textured
        isoparam.write_domain_picture(disks, out + "charts.png")  # the packed charts
    else:
        print("no pictures: this isoparam was built without them (ISOPARAM_BUILD_VIZ=OFF)")
    disks.write(out + "charts.obj")  # one vt per v
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
