"""`cmake --install` puts the package where Debian's python3 finds it, with its stub."""
import os
import subprocess
import site
import sys

import pytest


def test_installed_package_imports(tmp_path):
    build = os.environ.get("ISOPARAM_BUILD_DIR")
    rel = os.environ.get("ISOPARAM_PYTHON_INSTALL_DIR")
    if not build or not rel:
        pytest.skip("run through ctest")
    prefix = tmp_path / "prefix"
    subprocess.run(["cmake", "--install", build, "--component", "python", "--prefix", str(prefix)],
                   check=True, capture_output=True)
    pkg = prefix / rel / "isoparam"
    names = sorted(os.listdir(pkg))
    assert "__init__.py" in names and "__init__.pyi" in names and "py.typed" in names
    assert any(n.startswith("_core") and n.endswith(".so") for n in names), names
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["PYTHONPATH"] = str(prefix / rel)
    code = ("import isoparam, os; r = isoparam.flatten(isoparam.synthetic.example1()); "
            "print(os.path.dirname(isoparam.__file__), r.uv.shape[0])")
    p = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                       cwd=str(tmp_path))
    assert p.returncode == 0, p.stderr
    where, n = p.stdout.split()
    assert os.path.samefile(where, pkg) and int(n) > 0
    # Debian's python3 looks in <prefix>/lib/python3.X/dist-packages (for /usr and /usr/local
    # both on its sys.path): the site folders it would use for this prefix include it.

    assert str(prefix / rel) in site.getsitepackages([str(prefix)])
