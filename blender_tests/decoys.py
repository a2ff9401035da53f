# SPDX-License-Identifier: GPL-3.0-or-later
"""A fake machine user who already installed Coverbal, to prove the Blender tests never look at the user's
own Blender (blender_tests/run.py uses it for every run unless --no-decoys).

plant(home, version) fills a fake HOME with decoys where Blender <version> looks for a user's things:
  ~/.config/blender/<v>/scripts/addons/coverbal/          a legacy add-on named coverbal (3.x-4.1 and later)
  ~/.config/blender/<v>/extensions/user_default/coverbal/  an extension with id coverbal (4.2+)
  ~/.config/blender/<v>/scripts/startup/coverbal_decoy.py a startup script (runs at every launch)
  ~/.local/lib/python3.<m>/site-packages/{coverbal,_coverbal} what `pip install --user` would leave
Each decoy, when imported or run, appends a line to a file in <home>/markers/ (outside the decoys) and the
add-ons then raise ImportError. probe_env(home) is the environment of a Blender run *as that user* (what the
tests would get without hermetic_env): probing with it shows the decoys are where Blender looks, so a clean
suite run means something. snapshot(home) fingerprints the decoy folders to show nothing was written there.
"""
import hashlib
import os

ADDON_INIT = '''\
# Decoy planted by blender_tests/decoys.py. Being imported means a test Blender used the machine user's
# add-ons instead of its own temporary user folders.
bl_info = {{"name": "Coverbal (decoy)", "version": (0, 0, 1), "blender": (3, 0, 0), "category": "Animation"}}
with open({marker!r}, "a") as _fh:
    _fh.write("imported " + __file__ + " in " + __import__("os").environ.get("COVERBAL_HERMETIC_ROOT", "?") + "\\n")
raise ImportError("decoy %s imported: the test Blender is not hermetic" % __file__)
'''

STARTUP = '''\
# Decoy planted by blender_tests/decoys.py: run means a test Blender ran the machine user's startup scripts.
with open({marker!r}, "a") as _fh:
    _fh.write("ran " + __file__ + " in " + __import__("os").environ.get("COVERBAL_HERMETIC_ROOT", "?") + "\\n")


def register():
    pass


def unregister():
    pass
'''

MANIFEST = '''\
schema_version = "1.0.0"
id = "coverbal"
version = "0.0.1"
name = "Coverbal (decoy)"
tagline = "Decoy planted by the tests"
maintainer = "tests"
type = "add-on"
blender_version_min = "4.2.0"
license = ["SPDX:GPL-3.0-or-later"]
'''


def marker_dir(home):
    return os.path.join(home, "markers")


def decoy_roots(home, version, python="3.11"):
    """The folders the decoys live in (compared before and after a run)."""
    base = os.path.join(home, ".config", "blender", version)
    return [os.path.join(base, "scripts"), os.path.join(base, "extensions"),
            os.path.join(home, ".local", "lib", "python" + python, "site-packages")]


def plant(home, version, python="3.11"):
    """Plants the decoys for Blender `version` ('3.4') whose Python is `python` ('3.11'); returns their files."""
    os.makedirs(marker_dir(home), exist_ok=True)
    base = os.path.join(home, ".config", "blender", version)
    site = os.path.join(home, ".local", "lib", "python" + python, "site-packages")

    def marker(name):
        return os.path.join(marker_dir(home), name + ".txt")

    files = {
        os.path.join(base, "scripts", "addons", "coverbal", "__init__.py"): ADDON_INIT.format(marker=marker("addon")),
        os.path.join(base, "extensions", "user_default", "coverbal", "__init__.py"):
            ADDON_INIT.format(marker=marker("extension")),
        os.path.join(base, "extensions", "user_default", "coverbal", "blender_manifest.toml"): MANIFEST,
        os.path.join(base, "scripts", "startup", "coverbal_decoy.py"): STARTUP.format(marker=marker("startup")),
        os.path.join(site, "coverbal", "__init__.py"): ADDON_INIT.format(marker=marker("site_package")),
        os.path.join(site, "_coverbal.py"): ADDON_INIT.format(marker=marker("site_module")),
    }
    for path, text in files.items():
        os.makedirs(os.path.dirname(path), exist_ok=True)
        with open(path, "w") as fh:
            fh.write(text)
    return sorted(files)


def markers(home):
    """{marker file: its lines} of every decoy that was imported or run."""
    out = {}
    d = marker_dir(home)
    for name in sorted(os.listdir(d)) if os.path.isdir(d) else []:
        with open(os.path.join(d, name)) as fh:
            out[name] = fh.read().splitlines()
    return out


def clear_markers(home):
    for name in os.listdir(marker_dir(home)):
        os.remove(os.path.join(marker_dir(home), name))


def snapshot(roots):
    """{path: (size, mtime_ns, sha256)} of every file and {path: 'dir'} of every folder below roots."""
    out = {}
    for root in roots:
        for folder, dirs, files in os.walk(root):
            out[folder] = "dir"
            for name in files:
                path = os.path.join(folder, name)
                st = os.stat(path)
                with open(path, "rb") as fh:
                    digest = hashlib.sha256(fh.read()).hexdigest()
                out[path] = (st.st_size, st.st_mtime_ns, digest)
    return out


def changes(before, after):
    """Human-readable differences between two snapshots."""
    lines = []
    for path in sorted(set(before) | set(after)):
        if path not in after:
            lines.append("removed " + path)
        elif path not in before:
            lines.append("added " + path)
        elif before[path] != after[path]:
            lines.append("changed " + path)
    return lines


def probe_env(base, home):
    """The environment of a Blender started by that user: HOME is theirs, no user-folder overrides."""
    env = dict(base)
    env["HOME"] = home
    for var in list(env):
        if var.startswith(("BLENDER_USER_", "XDG_")) or var in ("PYTHONNOUSERSITE", "COVERBAL_HERMETIC_ROOT"):
            del env[var]
    return env


# Run in the probing Blender: which coverbal add-ons it would see, and whether the startup decoy ran.
PROBE_SCRIPT = '''\
import addon_utils, os, sys
for mod in addon_utils.modules(refresh=True):
    if mod.__name__ == "coverbal":
        print("COVERBAL_DECOY_PROBE addon " + mod.__file__)
for p in sys.path:
    if os.path.isdir(os.path.join(p, "coverbal")) and "site-packages" in p:
        print("COVERBAL_DECOY_PROBE site " + p)
'''
