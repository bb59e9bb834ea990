"""The core never imports matplotlib or ipywidgets (only the plotting and widget modules do), nor toppra
(the notebooks, tests and benchmarks compare with it)."""

import pkgutil
import subprocess
import sys

import scara_lab

GUI_MODULES = {"scara_lab.course.plots", "scara_lab.course.widgets"}


def core_modules():
    names = ["scara_lab"]
    for info in pkgutil.walk_packages(scara_lab.__path__, "scara_lab."):
        if info.name not in GUI_MODULES and info.name != "scara_lab.__main__":
            names.append(info.name)
    return names


def test_core_imports_no_gui_libraries():
    names = core_modules()
    assert "scara_lab.trajectories.virtual_points" in names and "scara_lab.robot.scara" in names
    code = (
        "import importlib, sys\n"
        f"for name in {names!r}:\n"
        "    importlib.import_module(name)\n"
        "bad = sorted(m for m in sys.modules if m.split('.')[0] in ('matplotlib', 'ipywidgets', 'ipympl', 'toppra'))\n"
        "print(','.join(bad))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "", f"the core imported: {out.stdout.strip()}"


def test_public_api_importable_from_package():
    for name in scara_lab.__all__:
        assert hasattr(scara_lab, name), name
