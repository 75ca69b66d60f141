"""Shared fixtures of the Python tests: the CLI, scratch folders, the real volumes, and a
reader of the CLI's OBJ files (numbers in shortest round-trip form, so float() gives the
same doubles)."""
import os
import subprocess
import sys

import numpy as np
import pytest

import isoparam


def _env(name):
    value = os.environ.get(name)
    if not value:
        pytest.skip(f"{name} is not set (run the tests through ctest)")
    return value


@pytest.fixture(scope="session")
def cli():
    path = _env("ISOPARAM_CLI")

    def run(*args, check=True):
        p = subprocess.run([path, *map(str, args)], capture_output=True, text=True)
        if check and p.returncode != 0:
            raise AssertionError(f"isoparam {' '.join(map(str, args))} -> {p.returncode}\n{p.stderr}")
        return p

    return run


@pytest.fixture
def scratch(tmp_path):
    return tmp_path


@pytest.fixture(scope="session")
def data_dir():
    d = os.environ.get("ISOPARAM_SHARED_DATA", "")
    return d


def data_file(name):
    d = os.environ.get("ISOPARAM_SHARED_DATA", "")
    path = os.path.join(d, name)
    if not d or not os.path.exists(path):
        pytest.skip(f"real volume {name} not found in ISOPARAM_SHARED_DATA")
    return path


def read_obj(path):
    """v, vt and f of an OBJ as written by isoparam (1-based, f a/a b/b c/c or a b c)."""
    v, vt, f = [], [], []
    with open(path) as fh:
        for line in fh:
            if line.startswith("v "):
                v.append([float(x) for x in line.split()[1:4]])
            elif line.startswith("vt "):
                vt.append([float(x) for x in line.split()[1:3]])
            elif line.startswith("f "):
                f.append([int(c.split("/")[0]) - 1 for c in line.split()[1:]])
    return (np.array(v, dtype=np.float64).reshape(-1, 3), np.array(vt, dtype=np.float64).reshape(-1, 2),
            f)


def assert_bits_equal(a, b):
    a = np.ascontiguousarray(a)
    b = np.ascontiguousarray(b)
    assert a.shape == b.shape, (a.shape, b.shape)
    assert a.dtype == b.dtype
    assert a.tobytes() == b.tobytes()
