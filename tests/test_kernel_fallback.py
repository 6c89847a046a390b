"""The package installs and works without the compiled kernel."""

import os
import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def test_env_forces_python_kernel(monkeypatch):
    from pinospine.kernel import _loader as _compiled

    monkeypatch.setattr(_compiled, "_state", {})
    monkeypatch.setenv("PINOSPINE_KERNEL", "python")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # an explicit choice does not warn
        assert _compiled.load() is None
    assert _compiled.reason() == "PINOSPINE_KERNEL=python"


def test_missing_module_warns_once(monkeypatch):
    from pinospine.kernel import _loader as _compiled

    monkeypatch.setattr(_compiled, "_state", {})
    monkeypatch.delenv("PINOSPINE_KERNEL", raising=False)
    import pinospine

    monkeypatch.setitem(sys.modules, "pinospine._kernel", None)  # import fails
    monkeypatch.delattr(pinospine, "_kernel", raising=False)  # even if another test imported it
    with pytest.warns(RuntimeWarning, match="pure-Python kernel"):
        assert _compiled.load() is None
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert _compiled.load() is None  # cached, no second warning


def _configure(tmp_path, env_extra, *args):
    cmake = shutil.which("cmake")
    if cmake is None:
        pytest.skip("cmake not installed")
    env = dict(os.environ, **env_extra)
    r = subprocess.run([cmake, "-S", str(ROOT), "-B", str(tmp_path / "b"),
                        f"-DPython_EXECUTABLE={sys.executable}", *args],
                       capture_output=True, text=True, env=env, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    return " ".join((r.stdout + r.stderr).split()), (tmp_path / "b")  # CMake wraps lines


def test_cmake_skips_kernel_without_compiler(tmp_path):
    out, build = _configure(tmp_path, {}, "-DCMAKE_CXX_COMPILER=/nonexistent/c++")
    assert "compiled kernel is NOT built" in out
    assert not list(build.glob("**/*_kernel*.dir"))


def test_cmake_skips_kernel_on_request(tmp_path):
    out, build = _configure(tmp_path, {"PINOSPINE_NO_KERNEL": "1"})
    assert "disabled by PINOSPINE_NO_KERNEL" in out
    assert not list(build.glob("**/*_kernel*.dir"))


@pytest.mark.skipif(os.environ.get("PINOSPINE_SLOW_TESTS") != "1",
                    reason="set PINOSPINE_SLOW_TESTS=1 (creates a venv, pip install from PyPI)")
def test_pip_install_without_compiler(tmp_path):
    src = tmp_path / "src_copy"  # hermetic: no stale build/ directory from earlier builds
    shutil.copytree(ROOT, src, ignore=shutil.ignore_patterns("build", ".venv*", ".git", "scratch",
                                                             "__pycache__"))
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    py = venv / "bin" / "python"
    env = dict(os.environ, CMAKE_ARGS="-DCMAKE_CXX_COMPILER=/nonexistent/c++")
    r = subprocess.run([str(py), "-m", "pip", "install", "-v", str(src)], env=env,
                       capture_output=True, text=True, timeout=1800)
    assert r.returncode == 0, r.stdout[-5000:] + r.stderr[-5000:]
    assert "compiled kernel is NOT built" in " ".join((r.stdout + r.stderr).split())
    check = subprocess.run(
        [str(py), "-c",
         "import warnings, pinospine.kernel._loader as c, pinospine.kernel.spec as s\n"
         "with warnings.catch_warnings(record=True) as w:\n"
         "    warnings.simplefilter('always'); assert c.load() is None\n"
         "assert 'pure-Python' in str(w[0].message); print(c.reason())"],
        capture_output=True, text=True, cwd=tmp_path)
    assert check.returncode == 0, check.stderr
