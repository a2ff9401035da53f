# SPDX-License-Identifier: GPL-3.0-or-later
"""Shared set-up for tests that run inside `blender --background`: find the module and data, run unittest;
and the one policy for every Blender the tests start (hermetic_env). Importable without bpy (run.py uses it)."""
import os
import sys
import unittest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
MODULE_DIR = os.environ.get("COVERBAL_MODULE_DIR", os.path.join(ROOT, "build", "native"))
SHARED_DATA = os.environ.get("COVERBAL_SHARED_DATA", os.path.join(os.path.dirname(ROOT), "shared", "data"))
ADDON_DIR = os.environ.get("COVERBAL_ADDON_DIR", os.path.join(ROOT, "addon"))
# The supported Blenders, the Python each embeds and its PyPI bpy release (the one list of "which Pythons").
BLENDER_PYTHONS = os.path.join(ROOT, "native", "python", "blender_pythons.txt")
BPY_MODULE_VAR = "COVERBAL_BPY_MODULE"  # set by bpy_blender.py: this "Blender" is PyPI's bpy module

for path in (MODULE_DIR, ADDON_DIR):
    if path not in sys.path:
        sys.path.insert(0, path)


# Where Blender reads and writes a user's own settings, add-ons and extensions (the BLENDER_USER_* variables;
# RESOURCES and EXTENSIONS exist from 4.2), and what it falls back to without them (HOME and the XDG folders:
# ~/.config/blender/<version>/..., plus the caches, thumbnails and PulseAudio state it creates there).
BLENDER_USER_FOLDERS = {
    "BLENDER_USER_RESOURCES": "",
    "BLENDER_USER_CONFIG": "config",
    "BLENDER_USER_SCRIPTS": "scripts",
    "BLENDER_USER_DATAFILES": "datafiles",
    "BLENDER_USER_EXTENSIONS": "extensions",
}
HOME_FOLDERS = {
    "HOME": "",
    "XDG_CONFIG_HOME": ".config",
    "XDG_CACHE_HOME": ".cache",
    "XDG_DATA_HOME": os.path.join(".local", "share"),
    "XDG_STATE_HOME": os.path.join(".local", "state"),
}
HERMETIC_ROOT_VAR = "COVERBAL_HERMETIC_ROOT"  # set for the Blender (and its children) so tests can check it
COVERBAL_VARS = ("COVERBAL_MODULE_DIR", "COVERBAL_ADDON_DIR")


def hermetic_env(root, base=None, keep_coverbal=True):
    """The environment for a Blender that must never read or write the machine user's Blender: its user
    resources (config, scripts/add-ons, datafiles, extensions) and its HOME live in fresh folders below root.

    base: the environment to start from (default os.environ); keep_coverbal=False also drops the variables
    that point Blender at the source tree (COVERBAL_MODULE_DIR, COVERBAL_ADDON_DIR), for a Blender that must
    use an installed copy of the add-on. PYTHONNOUSERSITE keeps ~/.local/lib/python3.x out of sys.path too."""
    env = dict(os.environ if base is None else base)
    root = os.path.abspath(root)
    user = os.path.join(root, "blender_user")
    home = os.path.join(root, "home")
    for var, sub in BLENDER_USER_FOLDERS.items():
        env[var] = os.path.join(user, sub) if sub else user
    for var, sub in HOME_FOLDERS.items():
        env[var] = os.path.join(home, sub) if sub else home
    for path in list(env[v] for v in BLENDER_USER_FOLDERS) + list(env[v] for v in HOME_FOLDERS):
        os.makedirs(path, exist_ok=True)
    env["PYTHONNOUSERSITE"] = "1"
    env.pop("PYTHONPATH", None)
    env.pop("PYTHONHOME", None)
    env[HERMETIC_ROOT_VAR] = root
    if not keep_coverbal:
        for var in COVERBAL_VARS:
            env.pop(var, None)
    return env


def blender_pythons(path=BLENDER_PYTHONS):
    """[(blender 'X.Y', python 'X.Y', bpy release or None, note)] of native/python/blender_pythons.txt."""
    import re
    rows = []
    with open(path) as fh:
        for line in fh:
            if not re.match(r"^\d", line):
                continue
            parts = line.split(None, 3)
            blender, python, bpy = parts[:3]
            rows.append((blender, python, None if bpy == "-" else bpy, parts[3].strip() if len(parts) > 3 else ""))
    return rows


def on_bpy_module():
    """True inside PyPI's bpy module run by blender_tests/bpy_blender.py (no window, no `blender` binary)."""
    return os.environ.get(BPY_MODULE_VAR) == "1"


def require_audaspace():
    """unittest.SkipTest where this Blender has no audaspace (no sound strips, no `aud`): PyPI's bpy 4.2 is
    built without it (bpy.app.build_options.audaspace False; Blender 4.2 itself has it)."""
    import bpy
    if not getattr(bpy.app.build_options, "audaspace", True):
        raise unittest.SkipTest("this Blender %s was built without audaspace: no sound strips (PyPI's bpy 4.2)"
                                % bpy.app.version_string)


def reads_preferences_at_start():
    """False where a Blender started without --factory-startup cannot load the user's preferences: PyPI's
    bpy 4.2 crashes in wm.read_userpref (blender_tests/bpy_blender.py, COVERBAL_BPY_READS_PREFERENCES)."""
    return not on_bpy_module() or os.environ.get("COVERBAL_BPY_READS_PREFERENCES") != "0"


def new_sound_strip(scene, name, path, channel=1, frame_start=1):
    """A sound strip made as the artist makes one (the add-on's compat.new_sound_strip); unittest.SkipTest
    where this Blender cannot make sound strips at all (require_audaspace)."""
    require_audaspace()
    from coverbal.blender import compat
    return compat.new_sound_strip(scene, name, path, channel, frame_start)


def shared(relative):
    """Path of a shared data file, or None when ../shared/data is absent."""
    path = os.path.join(SHARED_DATA, relative)
    return path if os.path.exists(path) else None


def run(test_case_classes):
    """Runs the given TestCase classes; exits Blender with 1 on any failure."""
    suite = unittest.TestSuite()
    loader = unittest.TestLoader()
    for cls in test_case_classes:
        suite.addTests(loader.loadTestsFromTestCase(cls))
    result = unittest.TextTestRunner(stream=sys.stdout, verbosity=2).run(suite)
    sys.stdout.flush()
    if not result.wasSuccessful():
        sys.exit(1)


def microphone_playing(name, speech, folder, silent=None):
    """(samples played [N] int16, None) once an ALSA capture device `name` plays `speech` (16-bit at 16 kHz, then
    10 s of silence), and one named `silent` (if given) plays 10 s of zeros (a muted microphone), defined in HOME's
    .asoundrc; (None, why) where none can be made. Only in a HOME of this run's own (blender_tests/run.py): never the
    user's .asoundrc."""
    import numpy as np
    from coverbal.core import native
    cb = native.load()
    if not cb.SOUND_INPUT_BUILT:
        return None, "this module was built without PortAudio (no sound-device input)"
    home, root = os.environ.get("HOME", ""), os.environ.get(HERMETIC_ROOT_VAR, "")
    if not root or not os.path.realpath(home).startswith(os.path.realpath(root) + os.sep):
        return None, ("not run by blender_tests/run.py in a HOME of its own: the device is made in HOME's .asoundrc, "
                      "which must not be the user's")
    samples, _ = cb.read_audio(speech, 16000.0)
    played = np.clip(np.round(samples * 32768), -32768, 32767).astype("<i2")
    devices = {name: played.tobytes() + bytes(2 * 16000 * 10)}
    if silent:
        devices[silent] = bytes(2 * 16000 * 10)
    with open(os.path.join(home, ".asoundrc"), "w") as f:
        for device, data in devices.items():
            raw = os.path.join(folder, device + ".raw")
            with open(raw, "wb") as r:
                r.write(data)
            f.write('pcm.%s {\n  type file\n  slave.pcm "null"\n  file "/dev/null"\n  infile "%s"\n  format "raw"\n'
                    '}\n' % (device, raw))
    try:
        names = [d["name"] for d in cb.input_devices()]
    except RuntimeError as e:  # PortAudio not installed or unable to start
        return None, "no sound devices here: %s" % e
    if name not in names or (silent and silent not in names):
        return None, "no ALSA capture device could be made here (PortAudio lists %s)" % names
    return played, None
