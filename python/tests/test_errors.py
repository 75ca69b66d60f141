"""Library errors become Python exceptions of the documented classes, with the library's
messages (the CLI's, but naming the API's options where the CLI names its flags)."""
import numpy as np
import pytest

import isoparam


def cli_message(cli, *args):
    p = cli(*args, check=False)
    assert p.returncode != 0
    line = p.stderr.strip().splitlines()[-1]
    assert line.startswith("isoparam: error: "), line
    return line[len("isoparam: error: "):]


def test_class_hierarchy():
    assert issubclass(isoparam.InvalidInput, ValueError)
    assert issubclass(isoparam.IoError, OSError)
    for cls in (isoparam.InvalidInput, isoparam.IoError, isoparam.TopologyError,
                isoparam.Cancelled, isoparam.AlphaEvaluationFailed):
        assert issubclass(cls, isoparam.Error), cls
        assert cls.__module__ == "isoparam" and cls.__doc__
    # The budget error is a MemoryError too.
    assert issubclass(isoparam.ResourceError, isoparam.Error)
    assert issubclass(isoparam.ResourceError, MemoryError)
    assert isoparam.ResourceError.__module__ == "isoparam" and isoparam.ResourceError.__doc__


def test_io_error_for_a_missing_file(scratch):
    with pytest.raises(isoparam.IoError) as e:
        isoparam.read_field(scratch / "missing.nrrd")
    assert isinstance(e.value, OSError)
    assert "missing.nrrd" in str(e.value)


def test_invalid_input_for_bad_content_has_the_cli_message(cli, scratch):
    bad = scratch / "bad.nrrd"
    bad.write_bytes(b"NRRD0004\ntype: float\ndimension: 3\nsizes: 4 4\nencoding: raw\n\n")
    with pytest.raises(isoparam.InvalidInput) as e:
        isoparam.read_field(bad)
    assert str(e.value) == cli_message(cli, "info", bad)
    with pytest.raises(isoparam.InvalidInput, match="supported"):
        isoparam.read_field(scratch / "volume.xyz")


def test_topology_error_for_a_closed_surface(cli):
    f = isoparam.synthetic.sphere(32, 10.0)
    with pytest.raises(isoparam.TopologyError) as e:
        isoparam.flatten(f, iso=0.0)
    assert "euler" in str(e.value) or "genus" in str(e.value) or "boundary" in str(e.value)
    # The library's message, naming its option; the CLI says the same with its flag.
    assert "FlattenOptions::crop" in str(e.value)
    assert str(e.value).replace("FlattenOptions::crop", "--crop x0:x1,y0:y1,z0:z1") == \
        cli_message(cli, "flatten", "synthetic:sphere:32:10", "-o", "/dev/null/x.obj")


def test_invalid_options():
    f = isoparam.synthetic.example1()
    with pytest.raises(isoparam.InvalidInput, match="iso"):
        isoparam.flatten(f, iso=float("nan"))
    with pytest.raises(isoparam.InvalidInput, match="boundary must be 'disk' or 'square'"):
        isoparam.flatten(f, boundary="circle")
    with pytest.raises(isoparam.InvalidInput, match="crop must be None"):
        isoparam.flatten(f, crop=((0, 1), (0, 1)))
    with pytest.raises(isoparam.InvalidInput):
        isoparam.flatten(f, crop="0:10,0:10")
    with pytest.raises(isoparam.InvalidInput, match="alpha"):
        isoparam.flatten(f, alpha=float("inf"))
    with pytest.raises(isoparam.InvalidInput):
        isoparam.flatten(f, solver="gauss")
    with pytest.raises(isoparam.InvalidInput, match="multigrid_krylov must be 'gcr' or 'bicgstab'"):
        isoparam.flatten(f, solver="multigrid", multigrid_krylov="cg")
    with pytest.raises(isoparam.InvalidInput, match="max_iterations"):
        isoparam.flatten(f, max_iterations="many")
    with pytest.raises(isoparam.InvalidInput):
        isoparam.flatten(f, iso=5.0)  # no surface
    with pytest.raises(isoparam.InvalidInput, match="component"):
        isoparam.flatten(f, component=3)
    with pytest.raises(isoparam.InvalidInput, match="expected an isoparam.Field"):
        isoparam.flatten(np.zeros((4, 4, 4), np.float32))
    with pytest.raises(TypeError):
        isoparam.flatten(f, alpha_=1.0)


def test_cancelled_and_alpha_failure():
    with pytest.raises(isoparam.Cancelled):
        isoparam.flatten(isoparam.synthetic.example1(), progress=lambda s, f: False)
    assert issubclass(isoparam.AlphaEvaluationFailed, RuntimeError)


def test_resource_error_when_the_budget_is_too_small(cli):
    f = isoparam.synthetic.example1(64)
    with pytest.raises(isoparam.ResourceError) as e:
        isoparam.flatten(f, max_bytes=1 << 20)
    assert isinstance(e.value, MemoryError)
    message = str(e.value)
    assert "FlattenOptions::max_bytes" in message and "MiB" in message, message
    # The CLI refuses the same run with the same words, naming its flag.
    as_cli = message.replace("FlattenOptions::max_bytes", "--max-bytes")
    as_cli = as_cli.replace("FlattenOptions::crop", "--crop x0:x1,y0:y1,z0:z1")
    assert as_cli == \
        cli_message(cli, "flatten", "synthetic:example1:64", "--max-bytes", "1M", "-o", "/dev/null/x.obj")
    # Within the budget: the same result as without one.
    small = isoparam.synthetic.example1(32)
    a = isoparam.flatten(small, max_bytes=1 << 31)
    b = isoparam.flatten(small)
    assert np.array_equal(a.uv, b.uv)
    with pytest.raises(isoparam.InvalidInput, match="max_bytes"):
        isoparam.flatten(small, max_bytes=-1)


def test_resource_error_for_the_disks_chain():
    sphere = isoparam.synthetic.sphere(32, 11.0)
    with pytest.raises(isoparam.ResourceError, match="DisksOptions::max_bytes"):
        isoparam.flatten_disks(sphere, 0.0, max_bytes=1 << 16)
    a = isoparam.flatten_disks(sphere, 0.0, max_bytes=1 << 31)
    b = isoparam.flatten_disks(sphere, 0.0)
    assert np.array_equal(a.uv, b.uv)
