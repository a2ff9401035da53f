# SPDX-License-Identifier: GPL-3.0-or-later
"""Where things are, relative to this checkout, for every script and test of scripts/: the one way they find the
repository, its shared data and the compiled module.

Scripts run as ``python3 scripts/NAME.py`` (so this folder is on sys.path) and start with ``import repo``;
``cb = repo.load_native()`` then gives ``_coverbal``. Search order for the module: the ``build`` argument (a
CMake build folder), ``$COVERBAL_MODULE_DIR``, then ``<checkout>/build/native`` (what scripts/setup.sh builds).
Shared data: ``$COVERBAL_SHARED_DATA``, else ``../shared/data`` beside the checkout.
"""
import glob
import importlib
import os
import sys

SCRIPTS = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(SCRIPTS)
ADDON = os.path.join(ROOT, "addon")
ASSETS = os.path.join(ROOT, "assets")
DEMO_MODEL = os.path.join(ADDON, "coverbal", "models", "demo.cvb")
DEFAULT_BUILD = os.path.join(ROOT, "build")
# The documentation packed into the add-on as coverbal/docs/ (its preferences open docs/addon.md), by
# scripts/build_addon.sh and scripts/build_extensions.py: paths relative to the checkout.
ADDON_DOCS = ("docs/addon.md", "docs/images")


class NotBuilt(ImportError):
    """The compiled module is not where it was looked for (the message says where and how to build it)."""


def module_dir(build=None):
    """The folder the module is loaded from."""
    if build:
        return os.path.join(os.path.abspath(build), "native")
    return os.environ.get("COVERBAL_MODULE_DIR") or os.path.join(DEFAULT_BUILD, "native")


def load_native(build=None):
    """The ``_coverbal`` module (imported once; a later call returns the same module)."""
    if "_coverbal" in sys.modules:
        return sys.modules["_coverbal"]
    folder = module_dir(build)
    if not glob.glob(os.path.join(folder, "_coverbal*.so")):
        raise NotBuilt("no _coverbal module in %s: build it with scripts/setup.sh (or set COVERBAL_MODULE_DIR)"
                       % folder)
    if folder not in sys.path:
        sys.path.insert(0, folder)
    return importlib.import_module("_coverbal")


def shared_data(*parts):
    """Path under the shared data folder (it may not exist; see shared())."""
    base = os.environ.get("COVERBAL_SHARED_DATA") or os.path.join(os.path.dirname(ROOT), "shared", "data")
    return os.path.join(base, *parts)


def shared(*parts):
    """Path of a shared data file, or None when it is absent (tests skip, saying so)."""
    path = shared_data(*parts)
    return path if os.path.exists(path) else None


def use_addon():
    """Puts the add-on's bpy-free layer (coverbal.core) on sys.path."""
    if ADDON not in sys.path:
        sys.path.insert(0, ADDON)
