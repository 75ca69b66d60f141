"""The module's arrays and reports equal the CLI's files to the last bit."""
import json

import numpy as np

import isoparam
from conftest import assert_bits_equal, read_obj


def strip_times(x):
    """The report without its timings (they differ run to run)."""
    if isinstance(x, dict):
        return {k: strip_times(v) for k, v in x.items()
                if k != "timings" and "seconds" not in k}
    if isinstance(x, list):
        return [strip_times(v) for v in x]
    return x


def same_keys(a, b, path=""):
    assert isinstance(a, dict) == isinstance(b, dict), path
    if isinstance(a, dict):
        assert list(a.keys()) == list(b.keys()), path
        for k in a:
            same_keys(a[k], b[k], path + "/" + k)


def check_flat(r, obj_path):
    v, vt, f = read_obj(obj_path)
    assert_bits_equal(r.positions, v)
    assert_bits_equal(r.uv, vt)
    assert_bits_equal(r.triangles, np.array(f, dtype=np.uint32))


def test_default_example1_equals_cli(cli, scratch):
    cli("flatten", "-o", scratch / "e1.obj", "--report", scratch / "e1.json")
    r = isoparam.flatten(isoparam.synthetic.example1(), iso=isoparam.synthetic.example1_iso)
    check_flat(r, scratch / "e1.obj")
    with open(scratch / "e1.json") as fh:
        report = json.load(fh)
    same_keys(r.report, report)
    assert strip_times(r.report) == strip_times(report)


def sphere_int16(n=40, radius=14.0):
    z, y, x = np.mgrid[0:n, 0:n, 0:n].astype(np.float64)
    c = (n - 1) / 2
    d = np.sqrt((x - c) ** 2 + (y - c) ** 2 + (z - c) ** 2)
    return np.round(100 * (radius - d)).astype(np.int16)


def test_numpy_volume_with_crop_equals_cli_on_its_nrrd(cli, scratch):
    a = sphere_int16()
    vol = isoparam.Volume(a, spacing=(0.5, 0.75, 1.25), origin=(1.0, -2.0, 3.5))
    isoparam.write_nrrd(vol, scratch / "s.nrrd")
    cli("flatten", scratch / "s.nrrd", "--iso", "0.5", "--crop", "0:40,0:40,0:17", "--alpha", "1",
        "--boundary", "square", "-o", scratch / "s.obj", "--report", scratch / "s.json")
    for crop in ("0:40,0:40,0:17", ((0, 40), (0, 40), (0, 17))):
        r = isoparam.flatten(vol, iso=0.5, crop=crop, alpha=1.0, boundary="square")
        check_flat(r, scratch / "s.obj")
    with open(scratch / "s.json") as fh:
        report = json.load(fh)
    rep = strip_times(r.report)
    cli_rep = strip_times(report)
    # The CLI read the NRRD, the module the array: only the description differs.
    assert rep["input"].pop("description").startswith("array int16 40x40x40")
    cli_rep["input"].pop("description")
    assert rep == cli_rep


def test_read_field_equals_cli(cli, scratch):
    a = sphere_int16(32, 11.0)
    isoparam.write_nrrd(isoparam.Volume(a), scratch / "t.nrrd", gzip=False)
    f = isoparam.read_field(scratch / "t.nrrd")
    assert isinstance(f, isoparam.Volume)
    assert_bits_equal(f.array, a)
    cli("flatten", scratch / "t.nrrd", "--iso", "0.5", "--crop", "0:32,0:32,0:14", "-o", scratch / "t.obj")
    r = isoparam.flatten(f, iso=0.5, crop="0:32,0:32,0:14")
    check_flat(r, scratch / "t.obj")


def test_flatten_disks_equals_cli(cli, scratch):
    cli("flatten", "synthetic:sphere:32", "--disks", "auto", "-o", scratch / "d.obj",
        "--report", scratch / "d.json")
    n = 32
    radius = min(0.35 * (n - 1), (n - 1) / 2 - 2)
    d = isoparam.flatten_disks(isoparam.synthetic.sphere(n, radius), 0.0)
    v, vt, f = read_obj(scratch / "d.obj")
    assert_bits_equal(d.positions, v)
    assert_bits_equal(d.uv, vt)
    assert_bits_equal(d.triangles, np.array(f, dtype=np.uint32))
    with open(scratch / "d.json") as fh:
        report = json.load(fh)
    same_keys(d.report, report)
    assert strip_times(d.report) == strip_times(report)
    assert len(d.charts) == 2
    assert d.vertex_offset[-1] == len(v)


def test_write_matches_cli_obj_bytes(cli, scratch):
    cli("flatten", "-o", scratch / "cli.obj")
    r = isoparam.flatten(isoparam.synthetic.example1())
    r.write(str(scratch / "py.obj"))
    assert (scratch / "py.obj").read_bytes() == (scratch / "cli.obj").read_bytes()


def test_resample_equals_cli(cli, scratch):
    r = isoparam.flatten(isoparam.synthetic.example1())
    r.write(str(scratch / "e.obj"))
    render = ["--render", scratch / "cli_render.png"] if isoparam.pictures_built else []
    cli("resample", scratch / "e.obj", "--grid", "24x30", "-o", scratch / "g.obj", "--report",
        scratch / "g.json", *render)
    g = isoparam.resample(r, rows=24, cols=30)
    gv, gvt, gf = read_obj(scratch / "g.obj")
    inside = g.inside.reshape(-1)
    assert_bits_equal(g.positions.reshape(-1, 3)[inside], gv[inside])
    assert_bits_equal(g.quads, np.array(gf, dtype=np.uint32))
    with open(scratch / "g.json") as fh:
        report = json.load(fh)
    for k in ("vertices", "triangles", "grid", "inside", "outside", "quads", "orientation",
              "degenerate_uv_triangles", "multiply_covered", "hausdorff", "rms", "bbox_diagonal"):
        assert g.report[k] == report[k], k
    assert strip_times(g.report["distance"]) == strip_times(report["distance"])
    if isoparam.pictures_built:
        isoparam.write_checkerboard(r, scratch / "py_render.png", checks=12)
        assert (scratch / "py_render.png").read_bytes() == (scratch / "cli_render.png").read_bytes()
