"""The registry from Python: plugins by path, and deformer objects handed over directly,
checked by the same code as a `.py` plugin's."""

import importlib.util

import numpy as np
import pytest

import xface
from conftest import REPO

PLUGINS = REPO / "tests" / "data" / "python-plugins"


def module_of(path):
    spec = importlib.util.spec_from_file_location(f"test_{path.stem}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_built_ins_are_listed():
    names = [d[0] for d in xface.Registry().deformers]
    assert names == ["raised-cosine", "rbf", "ffd"]
    assert all(d[3] == "built-in" for d in xface.Registry().deformers)


def test_an_object_deforms_as_the_same_code_in_a_py_plugin(joy):
    plugin = PLUGINS / "gaussian.py"
    from_file = xface.Registry()
    assert from_file.load(plugin) == ["gaussian-py"]
    given = xface.Registry()
    assert given.add(module_of(plugin).Deformer()) == ["gaussian-py"]
    assert given.deformers[-1][3] == "Python object `gaussian-py`"
    assert from_file.deformers[-1][3] == str(plugin)

    take = xface.read_fap(joy)[50:54]
    by_file = xface.Face.open(deformer="gaussian-py", registry=from_file).deform(take)
    by_object = xface.Face.open(deformer="gaussian-py", registry=given).deform(take)
    np.testing.assert_array_equal(by_object, by_file)
    rest = xface.Face.open(deformer="gaussian-py", registry=given).rest
    assert np.abs(by_object - rest).max() > 0


def test_a_misbehaving_object_is_refused_as_its_module_would_be():
    misbehaving = module_of(PLUGINS / "misbehaving.py")
    from_file = xface.Registry()
    from_file.load(PLUGINS / "misbehaving.py")
    given = xface.Registry()
    given.add([misbehaving.NanWeight, misbehaving.WrongShape])
    for name in ["nan-weight", "wrong-shape"]:
        messages = []
        for registry in (from_file, given):
            with pytest.raises(xface.XfaceError) as raised:
                xface.Face.open(deformer=name, registry=registry)
            messages.append(str(raised.value))
        assert messages[0] == messages[1]
        assert name in messages[0]


def test_an_object_without_bind_is_refused_by_name():
    class NoBind:
        name = "no-bind"

    with pytest.raises(xface.XfaceError, match="deformer `no-bind` has no method `bind"):
        xface.Registry().add([NoBind()])


def test_a_taken_name_registers_nothing():
    registry = xface.Registry()
    gaussian = module_of(PLUGINS / "gaussian.py").Deformer

    class RaisedCosine:
        name = "raised-cosine"

        def bind(self, region, params):
            return np.zeros((len(region.vertices), len(region.influences)))

    with pytest.raises(xface.XfaceError, match="raised-cosine"):
        registry.add([gaussian(), RaisedCosine()])
    assert [d[0] for d in registry.deformers] == ["raised-cosine", "rbf", "ffd"]
