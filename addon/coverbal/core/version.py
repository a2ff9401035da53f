# SPDX-License-Identifier: GPL-3.0-or-later
"""The add-on's version, for reports and bake records, read without importing the package root: from the literal
`bl_info` of the package's __init__.py (the one place it is written; Blender reads it the same way, without running
the module, and blender_manifest.toml must agree: blender_tests/test_addon_install.py)."""
import ast
import os

_cached = None


def version_tuple():
    """(major, minor, patch) of bl_info["version"]."""
    global _cached
    if _cached is None:
        path = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "__init__.py")
        with open(path, encoding="utf-8") as fh:
            tree = ast.parse(fh.read(), path)
        for node in tree.body:
            if isinstance(node, ast.Assign) and any(getattr(t, "id", None) == "bl_info" for t in node.targets):
                _cached = tuple(ast.literal_eval(node.value)["version"])
                break
        else:
            raise RuntimeError("%s has no bl_info" % path)
    return _cached


def version_text():
    """"major.minor.patch"."""
    return "%d.%d.%d" % version_tuple()
