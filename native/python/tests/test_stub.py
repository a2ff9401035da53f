# SPDX-License-Identifier: GPL-3.0-or-later
"""The committed type stub (native/python/_coverbal.pyi) describes the built module: a stub generated afresh
from the module by pybind11-stubgen has the same names, classes, members and parameters (names, order,
defaults). Types are not compared: their spelling depends on the pybind11 version a machine builds with.
scripts/update_stub.sh regenerates the committed stub."""
import ast
import os
import subprocess
import sys

import pytest

import _coverbal

STUB = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "_coverbal.pyi")


def signature(node):
    """(kind, name, parameters) of a function: parameter names in order, '=' marking a default, '*'/'**'."""
    a = node.args
    params = [p.arg for p in a.posonlyargs + a.args]
    with_default = len(a.defaults)
    params = params[:len(params) - with_default] + [p + "=" for p in params[len(params) - with_default:]]
    if a.vararg:
        params.append("*" + a.vararg.arg)
    params += [p.arg + ("=" if d is not None else "") for p, d in zip(a.kwonlyargs, a.kw_defaults)]
    if a.kwarg:
        params.append("**" + a.kwarg.arg)
    overload = any(isinstance(d, ast.Name) and d.id == "overload" or
                   isinstance(d, ast.Attribute) and d.attr == "overload" for d in node.decorator_list)
    return ("overload " if overload else "") + node.name, tuple(params)


def shape(tree):
    """Everything a caller sees, as a sorted list of (scope, name, parameters)."""
    out = []

    def walk(body, scope):
        for node in body:
            if isinstance(node, ast.ClassDef):
                out.append((scope, "class " + node.name, tuple(ast.unparse(b) for b in node.bases)))
                walk(node.body, scope + node.name + ".")
            elif isinstance(node, ast.FunctionDef):
                name, params = signature(node)
                out.append((scope, name, params))
            elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
                out.append((scope, "attribute " + node.target.id, ()))
            elif isinstance(node, ast.Assign):
                for t in node.targets:
                    if isinstance(t, ast.Name):
                        out.append((scope, "attribute " + t.id, ()))
    walk(tree.body, "")
    return sorted(out)


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    try:
        import pybind11_stubgen  # noqa: F401
    except ImportError:
        pytest.fail("pybind11-stubgen is needed for this test (scripts/requirements-test.txt; scripts/test.sh "
                    "installs it into build/venv-tools)")
    out = tmp_path_factory.mktemp("stub")
    folder = os.path.dirname(_coverbal.__file__)
    env = dict(os.environ, PYTHONPATH=folder + os.pathsep + os.environ.get("PYTHONPATH", ""))
    subprocess.run([sys.executable, "-m", "pybind11_stubgen", "_coverbal", "--numpy-array-wrap-with-annotated",
                    "-o", str(out)], check=True, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    with open(out / "_coverbal.pyi") as fh:
        return ast.parse(fh.read())


def test_committed_stub_matches_the_module(generated):
    with open(STUB) as fh:
        committed = shape(ast.parse(fh.read()))
    fresh = shape(generated)
    missing = sorted(set(fresh) - set(committed))
    stale = sorted(set(committed) - set(fresh))
    assert not missing and not stale, (
        "native/python/_coverbal.pyi is out of date (run scripts/update_stub.sh):\n  not in the stub: %s\n"
        "  in the stub only: %s" % (missing, stale))


def test_stub_covers_every_public_name():
    with open(STUB) as fh:
        tree = ast.parse(fh.read())
    names = {n.name for n in tree.body if isinstance(n, (ast.ClassDef, ast.FunctionDef))}
    names |= {t.id for n in tree.body if isinstance(n, ast.Assign) for t in n.targets if isinstance(t, ast.Name)}
    names |= {n.target.id for n in tree.body if isinstance(n, ast.AnnAssign) and isinstance(n.target, ast.Name)}
    public = {n for n in dir(_coverbal) if not n.startswith("_")}
    assert public <= names, "public names without a stub entry: %s" % sorted(public - names)


def test_the_shape_comparison_sees_a_changed_parameter():
    a = ast.parse("def f(x, y=1) -> None: ...\nclass C:\n    def g(self, z) -> int: ...\n")
    b = ast.parse("def f(x, y) -> None: ...\nclass C:\n    def g(self, w) -> int: ...\n")
    assert shape(a) != shape(b)
    assert shape(a) == shape(ast.parse("def f(x: int, y: str = 'a') -> str: ...\nclass C:\n"
                                       "    def g(self, z: float) -> str: ...\n"))
