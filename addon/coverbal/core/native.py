# SPDX-License-Identifier: GPL-3.0-or-later
"""Finds and imports the compiled ``_coverbal`` module.

Search order: the directory in env COVERBAL_MODULE_DIR (development, tests), then ``coverbal/native/``
inside the installed add-on (the Linux zip built by scripts/build_addon.sh, which Blender 3.4 installs too),
then the ``coverbal_native`` package Blender installed from the extension's wheel for this platform and Python
(the Windows and macOS zips, scripts/build_extensions.py). A module built for another Python
(e.g. ``_coverbal.cpython-312-...so`` under Blender's Python 3.11) is refused with a message naming both
versions instead of an obscure ImportError.
"""
import glob
import importlib.machinery
import importlib.util
import os
import re
import sys

ENV_MODULE_DIR = "COVERBAL_MODULE_DIR"
PACKAGE_DIR = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BUNDLED_DIR = os.path.join(PACKAGE_DIR, "native")

_module = None


class NativeModuleError(ImportError):
    """The native module is missing or does not fit this Blender (message is meant for the artist)."""


WHEEL_PACKAGE = "coverbal_native"


def _wheel_dir():
    """Folder of the installed coverbal_native package (an extension's wheel), or None. Found without
    importing it, so a broken or foreign installation cannot run code here."""
    try:
        spec = importlib.util.find_spec(WHEEL_PACKAGE)
    except (ImportError, ValueError):
        return None
    if spec is None or not spec.submodule_search_locations:
        return None
    return list(spec.submodule_search_locations)[0]


def candidate_dirs():
    dirs = []
    env = os.environ.get(ENV_MODULE_DIR)
    if env:
        dirs.append(env)
    dirs.append(BUNDLED_DIR)
    wheel = _wheel_dir()
    if wheel:
        dirs.append(wheel)
    return dirs


def _python_tag(filename):
    """'cpython-311' from '_coverbal.cpython-311-x86_64-linux-gnu.so', '_coverbal.cpython-311-darwin.so' or
    '_coverbal.cp311-win_amd64.pyd', or None."""
    m = re.search(r"\.(?:cpython-|cp)(\d+)", filename)
    return "cpython-" + m.group(1) if m else None


def _running_tag():
    return "cpython-%d%d" % sys.version_info[:2]


def find_module_file(dirs=None):
    """Path of a loadable _coverbal file; raises NativeModuleError explaining what was found instead."""
    suffixes = importlib.machinery.EXTENSION_SUFFIXES
    mismatched = []
    for d in dirs if dirs is not None else candidate_dirs():
        for path in sorted(glob.glob(os.path.join(d, "_coverbal*"))):
            name = os.path.basename(path)
            if any(name == "_coverbal" + s for s in suffixes):
                return path
            if _python_tag(name):
                mismatched.append(name)
    running = "Python %d.%d" % sys.version_info[:2]
    if mismatched:
        tags = sorted({_python_tag(n) for n in mismatched})
        built = ", ".join("Python %s.%s" % (t[8], t[9:]) for t in tags)
        raise NativeModuleError(
            "Coverbal's native module was built for %s but this Blender runs %s (%s). Install the add-on zip "
            "built for this Blender version, or rebuild with that Python." % (built, running, ", ".join(mismatched)))
    raise NativeModuleError(
        "Coverbal's native module (_coverbal) was not found in %s. Install the add-on from the zip built by "
        "scripts/build_addon.sh (Linux) or scripts/build_extensions.py (Windows, macOS) for this platform, or "
        "set %s to the directory holding the _coverbal module."
        % (" or ".join(candidate_dirs() if dirs is None else dirs), ENV_MODULE_DIR))


def _platform_name():
    import platform
    machine = platform.machine().lower()
    arch = {"amd64": "x64", "x86_64": "x64", "arm64": "arm64", "aarch64": "arm64"}.get(machine, machine)
    system = {"win32": "windows", "darwin": "macos"}.get(sys.platform, sys.platform)
    return "%s-%s" % (system, arch)


def load():
    """The imported _coverbal module (cached). Raises NativeModuleError with an actionable message."""
    global _module
    if _module is not None:
        return _module
    if "_coverbal" in sys.modules:
        _module = sys.modules["_coverbal"]
        return _module
    path = find_module_file()
    spec = importlib.util.spec_from_file_location("_coverbal", path)
    try:
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
    except ImportError as e:
        raise NativeModuleError(
            "Coverbal's native module %s could not be loaded into %s: %s. The file may be incomplete or "
            "damaged, or built for another Python or system (%s, CPython %d.%d is needed)."
            % (path, "Python %d.%d" % sys.version_info[:2], e, _platform_name(), *sys.version_info[:2])) from e
    sys.modules["_coverbal"] = module
    _module = module
    return module


def available():
    """(True, '') if the module loads, else (False, reason)."""
    try:
        load()
        return True, ""
    except NativeModuleError as e:
        return False, str(e)
