"""The curated public namespaces (wheelsim._namespace): every exported name resolves to its one
definition, importing a namespace imports none of its modules, and names are unambiguous."""

from __future__ import annotations

import importlib
import inspect
import subprocess
import sys

import pytest

from wheelsim._namespace import lazy_exports

NAMESPACES = ["wheelsim", "wheelsim.models", "wheelsim.estimation", "wheelsim.control", "wheelsim.sensors",
              "wheelsim.planning", "wheelsim.identification", "wheelsim.tuning", "wheelsim.sim", "wheelsim.scenario"]


@pytest.mark.parametrize("name", NAMESPACES)
def test_every_exported_name_is_its_modules_own_public_name(name):
    package = importlib.import_module(name)
    assert package.__all__, name
    assert len(set(package.__all__)) == len(package.__all__)
    for attr in package.__all__:
        value = getattr(package, attr)
        assert attr in dir(package)
        if attr == "__version__":
            continue
        home = getattr(value, "__module__", None) if (inspect.isclass(value) or callable(value)) else None
        if isinstance(home, str) and home.startswith("wheelsim."):
            homes = [home]  # classes, functions and numba dispatchers know where they are defined
        else:  # a constant, a layout, a preset: a module that lists it and holds this very object
            homes = [m for m in list(sys.modules) if m.startswith("wheelsim.") and m != name
                     and attr in getattr(sys.modules[m], "__all__", ()) and getattr(sys.modules[m], attr, None) is value]
        assert homes, f"{name}.{attr}: no module of wheelsim lists it in its __all__"
        module = importlib.import_module(homes[0])
        assert getattr(module, attr, None) is value, f"{name}.{attr} is not {homes[0]}.{attr}"
        assert attr in getattr(module, "__all__", ()), f"{name} exports {attr}, which {homes[0]}.__all__ does not list"


@pytest.mark.parametrize("name", ["wheelsim.models", "wheelsim.estimation", "wheelsim.control", "wheelsim.sensors",
                                  "wheelsim.planning", "wheelsim.identification"])
def test_importing_a_namespace_imports_none_of_its_modules(name):
    code = (f"import sys, {name} as p; "
            f"loaded = sorted(m for m in sys.modules if m.startswith('{name}.')); "
            "print(' '.join(loaded)); "
            "assert not loaded, loaded; "
            "first = p.__all__[0]; getattr(p, first); "
            f"assert any(m.startswith('{name}.') for m in sys.modules)")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stdout + done.stderr


def test_unknown_names_and_ambiguous_exports_are_errors():
    import wheelsim.estimation as est

    with pytest.raises(AttributeError, match="has no attribute 'NoSuchObserver'"):
        est.NoSuchObserver  # noqa: B018
    with pytest.raises(ValueError, match="exported by both .a and .b"):
        lazy_exports({"__name__": "pkg"}, {"a": ("x",), "b": ("x",)})


def test_from_import_of_a_namespace_gives_the_module_objects():
    from wheelsim.control import PIController
    from wheelsim.control.pi import PIController as direct
    from wheelsim.estimation import ExtendedStateObserver, transformation_observer
    from wheelsim.estimation.eso import ExtendedStateObserver as eso_direct
    from wheelsim.estimation.interval import transformation_observer as interval_direct

    assert PIController is direct and ExtendedStateObserver is eso_direct and transformation_observer is interval_direct
