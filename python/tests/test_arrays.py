"""Arrays in and out: dtypes, axis orders and layouts, no copies, and clear errors for bad arrays."""
import numpy as np
import pytest

import isoparam
from conftest import assert_bits_equal


def field_array(n=24, dtype=np.float32):
    """Example 1 sampled as a[z, y, x] in the given dtype (scaled for the integer types)."""
    a = isoparam.synthetic.example1(n).sample()
    if dtype == np.float32:
        return a
    scale = {np.uint8: 100.0, np.int16: 1000.0, np.uint16: 1000.0}[dtype]
    offset = {np.uint8: 120.0, np.int16: 0.0, np.uint16: 2000.0}[dtype]
    return np.round(a * scale + offset).astype(dtype)


def iso_of(dtype):
    return {np.float32: 0.0, np.int16: 0.5, np.uint8: 120.5, np.uint16: 2000.5}[dtype]


@pytest.mark.parametrize("dtype", [np.uint8, np.int16, np.uint16, np.float32])
def test_each_voxel_type_flattens(dtype):
    a = field_array(24, dtype)
    v = isoparam.Volume(a)
    assert v.dtype == np.dtype(dtype).name
    assert v.dims == (24, 24, 24) and v.shape == a.shape
    assert v.range == (float(a.min()), float(a.max()))
    r = isoparam.flatten(v, iso=iso_of(dtype))
    assert r.positions.shape[1] == 3 and r.uv.shape == (len(r.positions), 2)
    assert r.report["topology"]["selected"]["euler"] == 1


def test_axis_order_maps_z_y_x_to_the_lattice():
    a = np.zeros((4, 5, 6), dtype=np.float32)  # a[z, y, x]
    a[3, 1, 2] = 7.0
    v = isoparam.Volume(a, spacing=(1, 2, 3), origin=(0.5, 0, 0))
    assert v.dims == (6, 5, 4)
    assert v.sample(((2, 3), (1, 2), (3, 4)))[0, 0, 0] == 7.0
    assert v.spacing == (1.0, 2.0, 3.0)
    w = isoparam.Volume(np.ascontiguousarray(a.transpose(2, 1, 0)), axes="xyz")  # a[x, y, z]
    assert w.dims == (6, 5, 4)
    assert_bits_equal(w.sample(), v.sample())
    with pytest.raises(isoparam.InvalidInput, match="axes must be 'zyx'"):
        isoparam.Volume(a, axes="yxz")


def test_every_layout_gives_the_same_surface_without_a_copy():
    a = field_array(24)
    ref = isoparam.flatten(isoparam.Volume(a))
    layouts = {
        "fortran zyx": np.asfortranarray(a),
        "fortran xyz": (np.asfortranarray(a.transpose(2, 1, 0)), "xyz"),
        "reversed strides": a[::-1, ::-1, ::-1][::-1, ::-1, ::-1],
        "slice": np.pad(a, ((0, 0), (0, 0), (0, 3)))[:, :, :24],
    }
    for name, item in layouts.items():
        arr, axes = item if isinstance(item, tuple) else (item, "zyx")
        v = isoparam.Volume(arr, axes=axes)
        assert v.array is arr, name
        r = isoparam.flatten(v)
        assert_bits_equal(r.positions, ref.positions)
        assert_bits_equal(r.uv, ref.uv)


def test_volume_shares_the_array_and_keeps_it_alive():
    a = field_array(20)
    address = a.__array_interface__["data"][0]
    v = isoparam.Volume(a)
    del a
    assert v.array.__array_interface__["data"][0] == address
    assert isoparam.flatten(v).report["topology"]["selected"]["euler"] == 1


def test_read_volume_array_shares_the_library_buffer(scratch):
    a = field_array(16, np.int16)
    isoparam.write_nrrd(isoparam.Volume(a), scratch / "v.nrrd")
    f = isoparam.read_field(scratch / "v.nrrd")
    x, y = f.array, f.array
    assert x.__array_interface__["data"][0] == y.__array_interface__["data"][0]
    assert not x.flags.writeable and not x.flags.owndata
    assert_bits_equal(x, a)


def test_result_arrays_share_the_result_buffers():
    r = isoparam.flatten(isoparam.synthetic.example1())
    for name in ("positions", "triangles", "uv", "boundary"):
        p, q = getattr(r, name), getattr(r, name)
        assert p.__array_interface__["data"][0] == q.__array_interface__["data"][0], name
        assert not p.flags.owndata and not p.flags.writeable, name
        assert type(p.base).__name__ == "PyCapsule", name
    # Tags are a decoded copy per access (a tag is one 64-bit word in C++), read-only too.
    p, q = r.tags, r.tags
    assert p.__array_interface__["data"][0] != q.__array_interface__["data"][0]
    assert not p.flags.writeable and np.array_equal(p, q)
    assert r.positions.dtype == np.float64 and r.positions.shape[1] == 3
    assert r.triangles.dtype == np.uint32 and r.triangles.shape[1] == 3
    assert r.uv.dtype == np.float64 and r.uv.shape[1] == 2
    assert r.tags.dtype == np.int32 and r.tags.shape == (len(r.positions), 4)
    assert r.boundary.dtype == np.uint32
    # An array outlives its result.
    uv = r.uv
    copy = uv.copy()
    del r
    assert_bits_equal(uv, copy)


def test_tags_are_lattice_edges():
    s = isoparam.extract(isoparam.synthetic.example1(), 0.0)
    t = s.tags
    assert set(np.unique(t[:, 3])) <= {0, 1, 2, 3}
    p = s.positions
    edge = t[:, 3] < 3
    for axis in range(3):
        on = edge & (t[:, 3] != axis)  # the other two coordinates are integers
        assert np.array_equal(p[on, axis], t[on, axis].astype(np.float64))


def test_bad_arrays_raise_clear_errors():
    a = field_array(16)
    with pytest.raises(isoparam.InvalidInput, match="float64 is not supported.*float32"):
        isoparam.Volume(a.astype(np.float64))
    with pytest.raises(isoparam.InvalidInput, match="int32 is not supported"):
        isoparam.Volume(a.astype(np.int32))
    with pytest.raises(isoparam.InvalidInput, match="3 dimensions"):
        isoparam.Volume(a[0])
    with pytest.raises(isoparam.InvalidInput, match="big-endian"):
        isoparam.Volume(a.astype(">f4"))
    b = a.copy()
    b[3, 2, 1] = np.nan
    with pytest.raises(isoparam.InvalidInput, match=r"voxel \(x, y, z\) = \(1, 2, 3\) is NaN"):
        isoparam.Volume(b)
    b[5, 2, 0] = np.inf  # later in x-fastest order, earlier in Fortran memory order
    for layout in (b, np.asfortranarray(b), b[::-1][::-1]):
        with pytest.raises(isoparam.InvalidInput, match=r"\(1, 2, 3\) is NaN or infinite"):
            isoparam.Volume(layout)
    with pytest.raises(isoparam.InvalidInput, match="spacing must be three numbers"):
        isoparam.Volume(a, spacing=(1, 2))
    with pytest.raises(isoparam.InvalidInput, match="spacing"):
        isoparam.Volume(a, spacing=(1, 0, 1))
    with pytest.raises(isoparam.InvalidInput, match="empty"):
        isoparam.Volume(np.zeros((0, 4, 4), np.float32))
    with pytest.raises(ValueError):  # InvalidInput is a ValueError
        isoparam.Volume(a.astype(np.complex64))


def test_bad_mesh_arrays_raise_clear_errors():
    r = isoparam.flatten(isoparam.synthetic.example1())
    p, t, uv = r.positions, r.triangles, r.uv
    q, qr = isoparam.quality(p, t, uv), isoparam.quality(r)
    assert q.keys() == qr.keys()
    for k in q:
        if isinstance(q[k], np.ndarray):
            assert np.array_equal(q[k], qr[k]), k
        else:
            assert q[k] == qr[k], k
    for k in r.report["quality"]:
        assert k in q, k
    with pytest.raises(isoparam.InvalidInput, match="C-contiguous"):
        isoparam.quality(p, t, np.asfortranarray(uv))
    with pytest.raises(isoparam.InvalidInput, match="uv must be a float64"):
        isoparam.quality(p, t, uv.astype(np.float32))
    with pytest.raises(isoparam.InvalidInput, match=r"shape \(V, 2\)"):
        isoparam.quality(p, t, uv[:, :1].copy())
    with pytest.raises(isoparam.InvalidInput, match="rows for a mesh of"):
        isoparam.quality(p, t, uv[:-1].copy())
    with pytest.raises(isoparam.InvalidInput, match="positions must have shape"):
        isoparam.quality(p[:, :2], t, uv)
    with pytest.raises(isoparam.InvalidInput, match="triangles must be an integer"):
        isoparam.quality(p, t.astype(np.float64), uv)
    bad = t.astype(np.int64)
    bad[5, 1] = len(p)
    with pytest.raises(isoparam.InvalidInput, match=r"triangles\[5\] refers to vertex"):
        isoparam.quality(p, bad, uv)
    pn = p.copy()
    pn[7, 2] = np.inf
    with pytest.raises(isoparam.InvalidInput, match=r"positions\[7\] is not finite"):
        isoparam.quality(pn, t, uv)
