"""Many calls leak neither references nor memory."""
import gc
import sys

import isoparam


def rss_bytes():
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[1]) * 4096


def test_reference_counts_do_not_grow():
    a = isoparam.synthetic.example1(20).sample()
    base = sys.getrefcount(a)
    v = isoparam.Volume(a)
    assert sys.getrefcount(a) == base + 2  # the Volume's field and its .array
    for _ in range(20):
        r = isoparam.flatten(v, progress=lambda s, f: True)
        _ = r.positions, r.uv, r.triangles, r.tags, r.report
        del r, _
    assert sys.getrefcount(a) == base + 2
    cb = lambda s, f: True  # noqa: E731
    cb_base = sys.getrefcount(cb)
    for _ in range(10):
        isoparam.extract(v, 0.0, progress=cb)
    assert sys.getrefcount(cb) == cb_base
    del v
    gc.collect()
    assert sys.getrefcount(a) == base


def test_memory_does_not_grow_over_many_calls():
    f = isoparam.synthetic.example1(40)
    a = f.sample()

    def batch():
        for _ in range(25):
            v = isoparam.Volume(a)
            r = isoparam.flatten(v)
            _ = (r.positions.sum(), r.uv.sum(), r.report)
            g = isoparam.resample(r, rows=16, cols=16, distance=False)
            _ = g.positions
            try:
                isoparam.flatten(isoparam.synthetic.sphere(24, 8.0))
            except isoparam.TopologyError:
                pass

    batch()
    gc.collect()
    objects = len(gc.get_objects())
    before = rss_bytes()
    batch()
    gc.collect()
    assert len(gc.get_objects()) <= objects + 50
    assert rss_bytes() - before < 8 * 1024 * 1024, (rss_bytes() - before)
