"""The package as a user installs it: a built wheel, in a virtualenv, run outside the checkout
(a module of its own, so that the longest test runs beside the other command-line tests)."""

import subprocess
import sys
from pathlib import Path

import pytest


@pytest.mark.sumo
def test_reproduce_works_from_a_wheel_installed_outside_the_checkout(tmp_path):
    """Built wheel (not editable) in a venv that reuses the installed dependencies, run from
    a folder outside the checkout: the shipped sweep files come from the package.

    The venv sees the dependencies of the interpreter running the tests, whether that is a
    virtualenv's or the system's: its site-packages folders are added by a ``.pth`` file (a
    venv made with ``system_site_packages`` would see the base interpreter's, not an outer
    virtualenv's). Folders added so are not scanned for ``.pth`` files, so the checkout's own
    editable install stays invisible and the wheel's copy is the one imported."""
    import site
    import sysconfig
    import venv
    from importlib import metadata

    root = Path(__file__).resolve().parents[2]
    wheels = tmp_path / "wheels"
    build = [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(wheels), str(root)]
    if int(metadata.version("setuptools").split(".")[0]) >= 77:  # the test extra's: no isolated build env needed
        build.insert(4, "--no-build-isolation")
    subprocess.run(build, check=True, capture_output=True)
    env_dir = tmp_path / "venv"
    venv.EnvBuilder(with_pip=False).create(env_dir)  # the running pip installs into it (--python)
    python = env_dir / "bin" / "python"
    inner = subprocess.run([python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                           capture_output=True, text=True, check=True).stdout.strip()  # fmt: skip
    outer = {sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"], *site.getsitepackages()}
    (Path(inner) / "outer_dependencies.pth").write_text("".join(f"{d}\n" for d in sorted(outer) if Path(d).is_dir()))
    wheel = next(wheels.glob("sumo_hov-*.whl"))
    subprocess.run([sys.executable, "-m", "pip", "--python", str(python), "install", "--no-deps", "-q", str(wheel)],
                   check=True, capture_output=True)  # fmt: skip
    work = tmp_path / "elsewhere"
    work.mkdir()
    where = subprocess.run([python, "-c", "import sumo_hov; print(sumo_hov.__file__)"], cwd=work,
                           capture_output=True, text=True, check=True).stdout  # fmt: skip
    assert str(env_dir) in where
    run = subprocess.run([python, "-m", "sumo_hov", "reproduce", "fig3", "--quick", "--seeds", "1", "--jobs", "2",
                          "--out", "out"], cwd=work, capture_output=True, text=True)  # fmt: skip
    assert run.returncode == 0, run.stderr[-2000:]
    assert (work / "out" / "fig3-quick" / "figures" / "fig3.png").is_file()
