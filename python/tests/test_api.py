"""The stable contract, defaults equal to the library's, docstrings and the type stub."""
import ast
import struct
import inspect
import os

import numpy as np
import pytest

import isoparam
from conftest import data_file


def test_contract_on_a_real_scan():
    f = isoparam.read_field(data_file("mricron_ch2_brainmask_181x217x181.nrrd"))
    assert isinstance(f, isoparam.Volume) and f.dims == (181, 217, 181)
    a = np.ascontiguousarray(f.array)  # a[z, y, x], C order
    v = isoparam.Volume(a, spacing=f.spacing, origin=f.origin)
    # The top of the brain: its largest component there is a disk.
    for crop in ("80:100,100:120,148:181", ((80, 100), (100, 120), (148, 181))):
        r = isoparam.flatten(v, iso=0.5, crop=crop, alpha=0.5, boundary="disk", component=0)
        assert r.positions.dtype == np.float64 and r.positions.shape[1] == 3
        assert r.triangles.dtype == np.uint32 and r.triangles.shape[1] == 3
        assert r.uv.dtype == np.float64 and r.uv.shape == (len(r.positions), 2)
        assert r.tags.dtype == np.int32 and r.tags.shape == (len(r.positions), 4)
        assert isinstance(r.report, dict) and r.report["input"]["crop"] == "80:100,100:120,148:181"


def test_flatten_defaults_are_the_librarys():
    sig = inspect.signature(isoparam.flatten)
    lib = isoparam._core._flatten_defaults()
    params = {k: p.default for k, p in sig.parameters.items() if k not in ("field", "progress")}
    assert params.keys() == lib.keys()
    for k, v in lib.items():
        assert params[k] == v, k
    disks = isoparam._core._disks_defaults()
    dsig = inspect.signature(isoparam.flatten_disks).parameters
    for k, v in disks.items():
        assert dsig[k].default == v, k


def test_stub_matches_the_module():
    stub = os.path.join(os.path.dirname(isoparam.__file__), "__init__.pyi")
    tree = ast.parse(open(stub).read())
    funcs = {n.name: n for n in tree.body if isinstance(n, ast.FunctionDef)}
    classes = {n.name for n in tree.body if isinstance(n, ast.ClassDef)}
    for name in isoparam.__all__:
        obj = getattr(isoparam, name)
        if inspect.isfunction(obj):
            assert name in funcs, name
            node = funcs[name]
            stub_args = [a.arg for a in node.args.args + node.args.kwonlyargs]
            real = list(inspect.signature(obj).parameters)
            assert stub_args == real, name
            defaults = node.args.kw_defaults
            kw = [a.arg for a in node.args.kwonlyargs]
            for arg, d in zip(kw, defaults):
                if d is not None:
                    assert ast.literal_eval(d) == inspect.signature(obj).parameters[arg].default, (name, arg)
        elif inspect.isclass(obj):
            assert name in classes, name


def test_every_public_name_has_a_docstring():
    assert isoparam.Volume.__module__ == "isoparam" and isoparam.FlattenResult.__module__ == "isoparam"
    for name in isoparam.__all__:
        obj = getattr(isoparam, name)
        assert (obj.__doc__ or "").strip(), name
        if inspect.isclass(obj) and not issubclass(obj, BaseException):
            for attr, member in vars(obj).items():
                if attr.startswith("_"):
                    continue
                assert (getattr(member, "__doc__", "") or "").strip(), f"{name}.{attr}"
    for name in ("example1", "mold", "sphere", "torus", "double_torus", "gyroid"):
        assert getattr(isoparam.synthetic, name).__doc__


def test_extract_surface_and_topology():
    s = isoparam.extract(isoparam.synthetic.torus(40, 10, 4), 0.0)
    t = s.topology()
    assert t["euler"] == 0 and len(t["components"]) == 1 and t["boundary_loops"] == 0
    assert s.stats["edge_vertices"] == len(s)
    c = s.component(0)
    assert len(c) == len(s)
    cropped = isoparam.extract(isoparam.synthetic.sphere(32, 10), 0.0, crop="0:32,0:32,0:16")
    assert cropped.topology()["components"][0]["euler"] == 1


def test_synthetic_fields_and_read_write_formats(scratch):
    for f in (isoparam.synthetic.example1(), isoparam.synthetic.mold(16, 60, 80),
              isoparam.synthetic.sphere(24, 8), isoparam.synthetic.torus(32, 8, 3),
              isoparam.synthetic.double_torus(24), isoparam.synthetic.gyroid(24, 1.0)):
        assert isinstance(f, isoparam.Field) and f.describe()
    a = (np.arange(4 * 5 * 6, dtype=np.uint16) * 7).reshape(4, 5, 6)
    v = isoparam.Volume(a, spacing=(0.5, 1.0, 2.0), origin=(1.0, 2.0, 3.0))
    for name, kw in (("a.nrrd", {}), ("b.nhdr", {"detached": True}), ("c.nrrd", {"gzip": False})):
        isoparam.write_nrrd(v, scratch / name, **kw)
        back = isoparam.read_field(scratch / name)
        assert back.spacing == v.spacing and back.origin == v.origin and back.dtype == "uint16"
        assert np.array_equal(back.array, a)
    (scratch / "r.raw").write_bytes(a.tobytes())
    raw = isoparam.read_raw(scratch / "r.raw", (6, 5, 4), "uint16", spacing=(0.5, 1, 2))
    assert np.array_equal(raw.array, a) and raw.spacing == (0.5, 1.0, 2.0)
    with pytest.raises(isoparam.InvalidInput):
        isoparam.read_raw(scratch / "r.raw", (6, 5, 5), "uint16")


def write_nifti(path, a, spacing):
    """A minimal NIfTI-1 single file (n+1) of the uint8 array a[z, y, x]."""
    h = bytearray(352)
    struct.pack_into("<i", h, 0, 348)
    struct.pack_into("<8h", h, 40, 3, a.shape[2], a.shape[1], a.shape[0], 1, 1, 1, 1)
    struct.pack_into("<hh", h, 70, 2, 8)  # DT_UNSIGNED_CHAR, 8 bits
    struct.pack_into("<8f", h, 76, 1.0, *spacing, 1.0, 1.0, 1.0, 1.0)
    struct.pack_into("<f", h, 108, 352.0)
    h[344:348] = b"n+1\0"
    with open(path, "wb") as fh:
        fh.write(bytes(h) + np.ascontiguousarray(a).tobytes())


def test_nifti_and_vdb_read(scratch):
    a = (np.arange(5 * 6 * 7) % 251).astype(np.uint8).reshape(5, 6, 7)
    write_nifti(scratch / "v.nii", a, (0.5, 1.5, 2.0))
    f = isoparam.read_field(scratch / "v.nii")
    assert f.dims == (7, 6, 5) and f.spacing == (0.5, 1.5, 2.0)
    assert np.array_equal(f.array, a)
    s = isoparam.synthetic.sphere(24, 8.0)
    isoparam.write_vdb(s, scratch / "s.vdb", background=-3.0)
    g = isoparam.read_field(scratch / "s.vdb")
    assert type(g) is isoparam.Field and "vdb" in g.describe().lower()
    # The sparse field gives the same surface as the procedural one where the grid is active.
    assert isoparam.extract(g, 0.0).topology()["euler"] == 2


def test_quality_resample_alpha_and_pictures(scratch):
    r = isoparam.flatten(isoparam.synthetic.example1())
    q = isoparam.quality(r)
    assert q["flipped"] == r.report["quality"]["flipped"] == 0
    assert q["flipped_triangles"].dtype == np.uint32
    g = isoparam.resample(r, rows=20, cols=20, domain="disk")
    assert g.positions.shape == (20, 20, 3) and g.inside.dtype == bool
    assert np.isnan(g.positions[~g.inside]).all() and np.isfinite(g.positions[g.inside]).all()
    assert g.report["inside"] == int(g.inside.sum())
    g.write(str(scratch / "g.obj"))
    g.write_geometry_image(str(scratch / "g.tiff"))
    g.write_points(str(scratch / "g.txt"))
    a = isoparam.alpha_search(r, criterion="stretch", lo=0.0, hi=1.0, scan_points=3,
                              max_evaluations=8)
    assert 0.0 <= a.best_alpha <= 1.0 and len(a.alphas) == len(a.objectives) <= 8
    assert a.report["objective"] == "stretch"
    pictures = [
        lambda: a.write_plot(str(scratch / "alpha.svg")),
        lambda: isoparam.write_domain_picture(r, scratch / "d.svg"),
        lambda: isoparam.write_domain_picture(r, scratch / "d.png"),
        lambda: isoparam.write_checkerboard(r, scratch / "c.png"),
        lambda: isoparam.write_domain_checkerboard(r, scratch / "dc.png"),
        lambda: isoparam.write_quality_histograms(r, scratch / "h"),
    ]
    if not isoparam.pictures_built:  # built with ISOPARAM_BUILD_VIZ=OFF: each says so
        for draw in pictures:
            with pytest.raises(NotImplementedError, match="ISOPARAM_BUILD_VIZ"):
                draw()
        assert not any(scratch.glob("*.png")) and not any(scratch.glob("*.svg"))
        return
    for draw in pictures:
        paths = draw()
    for p in ["d.png", "c.png", "dc.png"]:
        assert (scratch / p).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", p
    for p in ["d.svg", "alpha.svg", *paths]:
        assert "<svg" in open(os.path.join(scratch, p)).read(), p
    with pytest.raises(isoparam.IoError):
        isoparam.write_checkerboard(r, scratch / "no" / "such" / "c.png")


def test_example_script_on_the_skull(tmp_path):
    import subprocess
    import sys
    skull = data_file("cgal_skull_64.nrrd")
    script = os.path.join(os.path.dirname(__file__), "..", "examples", "flatten_scan.py")
    p = subprocess.run([sys.executable, script, skull, "2.9", str(tmp_path / "s_")],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert "component 0" in p.stdout
    for name in ("s_checker.png", "s_charts.png"):
        if isoparam.pictures_built:
            assert (tmp_path / name).read_bytes()[:4] == b"\x89PNG"
        else:
            assert not (tmp_path / name).exists() and "no pictures" in p.stdout
    v, vt, f = __import__("conftest").read_obj(tmp_path / "s_charts.obj")
    assert len(v) == len(vt) > 1000


def test_flatten_disks_closes_a_handle():
    torus = isoparam.synthetic.torus(32, 7.0, 4.5)
    d = isoparam.flatten_disks(torus, isoparam.synthetic.torus_iso, close_handles=True,
                               handles_radius=3, handles_budget=0.2, handles_max_set=0)
    step = d.report["steps"][0]
    assert step["action"] == "close_handles"
    assert step["handles_closed"] == 1 and step["carved_voxels"] == 0
    assert d.report["topology"]["largest_components"][0]["genus"] == 0
    assert len(d.charts) == 2
