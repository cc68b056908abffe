"""The package's public surface."""

import importlib

import robodyn as rd


def test_every_name_in_all_resolves():
    for name in rd.__all__:
        assert getattr(rd, name) is not None, name


def test_star_import_works():
    namespace: dict = {}
    exec("from robodyn import *", namespace)
    assert set(rd.__all__) <= set(namespace)


def test_all_is_sorted():
    assert list(rd.__all__) == sorted(rd.__all__)


def test_robodyn_error_is_a_value_error():
    assert issubclass(rd.RobodynError, ValueError)
    for name in (
        "URDFError",
        "InertiaError",
        "InputError",
        "UnknownRobotError",
        "SingularInertiaError",
    ):
        assert issubclass(getattr(rd, name), rd.RobodynError)


def test_importing_robodyn_does_not_import_heavy_optional_packages():
    import subprocess
    import sys

    code = (
        "import sys, robodyn as rd; rd.load('ur5'); "
        "print(' '.join(m for m in ('yourdfpy', 'trimesh', 'scipy', 'meshcat', 'sympy') "
        "if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""


def test_version_is_a_string():
    assert isinstance(importlib.import_module("robodyn").__version__, str)
