# SPDX-License-Identifier: GPL-3.0-or-later
"""The extension zip with a wheel, as the Windows and macOS zips are made (scripts/build_extensions.py), installed
on this Blender (4.2+): its own file, so that no other copy of _coverbal was loaded into the process before
(pybind11 refuses to register the same types twice)."""
import os
import subprocess
import sys
import tempfile
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import blender_test_support as support  # noqa: E402

import bpy  # noqa: E402

from test_addon_install import (EXTENSIONS, MODULE, InstallFromZip, install_zip, installed_dir,  # noqa: E402
                                installed_module)


class WheelExtension(unittest.TestCase):
    """The Windows and macOS zips' way, played on Linux: the add-on without loose modules, this build's module
    packed as a coverbal_native wheel (scripts/platforms/wheel.py) and listed in the manifest as
    scripts/build_extensions.py lists them. Blender installs the wheel into the extensions' site-packages and the
    add-on's loader finds the module there. (The wheel holds the module only: its libraries come from this
    machine; the Linux zip proper bundles them.)"""

    @classmethod
    def setUpClass(cls):
        if not EXTENSIONS:
            raise unittest.SkipTest("Blender %d.%d installs no wheels (4.2+)" % bpy.app.version[:2])
        if os.environ.get("COVERBAL_ADDON_ZIP"):
            raise unittest.SkipTest("a prebuilt zip was given (COVERBAL_ADDON_ZIP)")
        import importlib.machinery
        module = os.path.join(support.MODULE_DIR, "_coverbal" + importlib.machinery.EXTENSION_SUFFIXES[0])
        if not os.path.exists(module):
            raise unittest.SkipTest("no built module for this Python in %s" % support.MODULE_DIR)
        cls.tmp = tempfile.TemporaryDirectory(prefix="coverbal_wheel_")
        scripts = os.path.join(support.ROOT, "scripts")
        sys.path.insert(0, scripts)
        try:
            import build_extensions
        finally:
            sys.path.remove(scripts)
        wheel = subprocess.run(
            [sys.executable if support.on_bpy_module() else "/usr/bin/python3",
             os.path.join(scripts, "platforms", "wheel.py"), "--module", module,
             "--python", "%d.%d" % sys.version_info[:2], "--tag", "manylinux_2_36_x86_64",
             "--version", build_extensions.manifest_version(), "--out-dir", os.path.join(cls.tmp.name, "wheels")],
            check=True, stdout=subprocess.PIPE, text=True).stdout.strip()
        stage = build_extensions.stage_addon(os.path.join(cls.tmp.name, "stage"), [wheel], ["linux-x64"])
        cls.zip = os.path.join(cls.tmp.name, "coverbal-wheel.zip")
        import zipfile
        with zipfile.ZipFile(cls.zip, "w", zipfile.ZIP_DEFLATED) as z:
            for root, dirs, files in os.walk(stage):
                dirs.sort()
                for f in sorted(files):
                    full = os.path.join(root, f)
                    z.write(full, os.path.relpath(full, os.path.dirname(stage)))

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def setUp(self):
        InstallFromZip.setUp(self)

    def tearDown(self):
        InstallFromZip.tearDown(self)

    def test_the_module_comes_from_the_installed_wheel(self):
        self.assertEqual(install_zip(self.zip), {'FINISHED'})
        self.assertIn(MODULE, bpy.context.preferences.addons)
        installed = installed_dir(self.scripts)
        self.assertFalse(os.path.exists(os.path.join(installed, "native")), "no loose modules in a wheel zip")
        cb = installed_module("core.native").load()
        site = os.path.abspath(bpy.utils.user_resource('EXTENSIONS', path=".local"))
        self.assertTrue(os.path.abspath(cb.__file__).startswith(site), (cb.__file__, site))
        self.assertEqual(os.path.basename(os.path.dirname(cb.__file__)), "coverbal_native")
        bpy.ops.object.armature_add()
        self.assertEqual(bpy.ops.coverbal.auto_bone_map(), {'FINISHED'})
        # The documentation the preferences open is packed in the extension too.
        self.assertEqual(installed_module("blender.preferences").docs_path(),
                         os.path.join(installed, "docs", "addon.md"))
        self.assertTrue(os.path.isfile(os.path.join(installed, "docs", "images", "sidebar_3d_viewport.png")))


if __name__ == "__main__":
    support.run([WheelExtension])
