# SPDX-License-Identifier: GPL-3.0-or-later
"""Installing the add-on zip (scripts/build_addon.sh) the way an artist does, enabling and disabling it,
the bundled shared libraries, the native-module mismatch message, the extension manifest and Blender's own
extension validator.

The zip is built from the modules beside COVERBAL_MODULE_DIR (<build>/native: one per Python of
native/python/blender_pythons.txt) and installed as the artist's Blender installs it: on 4.2+ Preferences >
Get Extensions > Install from Disk (extensions.package_install_files into the "user_default" repository,
enabled on install); on 3.x Preferences > Add-ons > Install (a legacy add-on in a temporary script directory),
then ticked. The user's Blender configuration is untouched. This
Blender runs with its own user folders (blender_tests/run.py, blender_test_support.hermetic_env), also when the
machine user has Coverbal installed (run.py plants such a decoy): HermeticRun checks that. UpgradeOverOlderInstall
is the artist's real case: an older Coverbal installed and enabled in their preferences, the new zip installed
over it, in Blenders started one after the other on the same (temporary) user folders.
The installed module must resolve every library it needs apart from glibc from the zip's native/lib/:
checked with ldd and with /proc/self/maps of a fresh Python importing it (Debian's Blender itself already
has most of these libraries loaded, and the dynamic loader reuses a loaded soname).
"""
import glob
import os
import re
import shutil
import subprocess
import sys
import tempfile
import tomllib
import types
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import blender_test_support as support  # noqa: E402

import addon_utils  # noqa: E402
import bpy  # noqa: E402

BUILD_SCRIPT = os.path.join(support.ROOT, "scripts", "build_addon.sh")
EXTENSIONS = bpy.app.version >= (4, 2, 0)  # installed as an extension, as Install from Disk does there
EXTENSION_REPO = "user_default"
MODULE = "bl_ext.%s.coverbal" % EXTENSION_REPO if EXTENSIONS else "coverbal"
# The libraries named in the issue, at least these must travel in the zip.
REQUIRED_LIBS = {"libsndfile.so.1", "libfftw3.so.3", "libsamplerate.so.0", "libopenblas.so.0"}
GLIBC = re.compile(r"^(linux-vdso|ld-linux|libc|libm|libmvec|libpthread|libdl|librt|libresolv|libutil)[.-]")


def mapped_libraries():
    """Paths of the shared objects mapped into this process."""
    with open("/proc/self/maps") as fh:
        return {line.split()[-1] for line in fh if ".so" in line}


class _Anything:
    """A stand-in for UILayout in --background: every attribute is a callable returning another stand-in."""

    def __getattr__(self, name):
        return lambda *a, **k: _Anything()

    def __setattr__(self, name, value):
        pass


def installed_dir(scripts=None):
    """Where the zip lands: the user extension repository (4.2+) or <scripts>/addons (3.x)."""
    if EXTENSIONS:
        return os.path.join(bpy.utils.user_resource('EXTENSIONS'), EXTENSION_REPO, "coverbal")
    return os.path.join(scripts, "addons", "coverbal")


def install_zip(path):
    """Installs the zip the way the artist's Blender does; returns the operator's result."""
    if EXTENSIONS:
        return bpy.ops.extensions.package_install_files(filepath=path, repo=EXTENSION_REPO, enable_on_install=True)
    return bpy.ops.preferences.addon_install(filepath=path, target='PREFS', overwrite=True)


def installed_module(name):
    """The installed add-on's submodule `name` (e.g. 'core.native'), under either package name."""
    import importlib
    return importlib.import_module(MODULE + "." + name)


def build_zip(folder):
    """The add-on zip of this build (scripts/build_addon.sh) in folder; SkipTest without a built module.
    COVERBAL_ADDON_ZIP names a zip built elsewhere instead (the Windows and macOS runs of
    .github/workflows/platforms.yml install the zip scripts/build_extensions.py made for them)."""
    given = os.environ.get("COVERBAL_ADDON_ZIP")
    if given:
        path = os.path.join(folder, os.path.basename(given))
        shutil.copy2(given, path)
        return path
    if not glob.glob(os.path.join(support.MODULE_DIR, "_coverbal*.so")):
        raise unittest.SkipTest("no built module in %s" % support.MODULE_DIR)
    path = os.path.join(folder, "coverbal.zip")
    build_dir = os.path.dirname(os.path.abspath(support.MODULE_DIR))
    subprocess.run(["bash", BUILD_SCRIPT, build_dir, path], check=True, stdout=subprocess.PIPE)
    return path


class HermeticRun(unittest.TestCase):
    """This Blender reads and writes only the run's own user folders, whatever the machine user installed."""

    def setUp(self):
        self.root = os.environ.get(support.HERMETIC_ROOT_VAR)
        if not self.root:
            self.skipTest("not started through blender_tests/run.py (no %s)" % support.HERMETIC_ROOT_VAR)

    def inside(self, path):
        return os.path.abspath(path).startswith(os.path.abspath(self.root) + os.sep)

    def test_user_folders_are_the_runs_own(self):
        for kind in ("CONFIG", "SCRIPTS", "DATAFILES"):
            self.assertTrue(self.inside(bpy.utils.user_resource(kind)), (kind, bpy.utils.user_resource(kind)))
        if bpy.app.version >= (4, 2, 0):
            self.assertTrue(self.inside(bpy.utils.user_resource('EXTENSIONS')))
        self.assertTrue(self.inside(os.path.expanduser("~")))
        for path in bpy.utils.script_paths():
            self.assertTrue(self.inside(path) or not path.startswith(os.path.expanduser("~")), path)

    def test_no_other_coverbal_is_visible(self):
        """No add-on or extension named coverbal anywhere Blender looks (the machine user's decoy included)."""
        found = [m.__file__ for m in addon_utils.modules(refresh=True) if m.__name__.split(".")[-1] == "coverbal"]
        self.assertEqual(found, [])
        self.assertFalse([p for p in sys.path if "site-packages" in p and os.path.isdir(os.path.join(p, "coverbal"))
                          and not self.inside(p)])


class InstallFromZip(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory(prefix="coverbal_install_")
        cls.zip = build_zip(cls.tmp.name)

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def setUp(self):
        bpy.ops.wm.read_factory_settings(use_empty=True)
        # The source tree on sys.path (from blender_test_support) must not shadow the installed copy.
        self.saved_path = list(sys.path)
        sys.path[:] = [p for p in sys.path if os.path.abspath(p) not in (os.path.abspath(support.ADDON_DIR),
                                                                      os.path.abspath(support.MODULE_DIR))]
        self.saved_env = os.environ.pop("COVERBAL_MODULE_DIR", None)
        for name in [m for m in sys.modules if m == "coverbal" or m.startswith("coverbal.") or m == "_coverbal"]:
            del sys.modules[name]
        self.scripts = os.path.join(self.tmp.name, "scripts")
        if not EXTENSIONS:
            bpy.context.preferences.filepaths.script_directory = self.scripts
            bpy.utils.refresh_script_paths()

    def tearDown(self):
        addon_utils.disable(MODULE, default_set=True)
        sys.path[:] = self.saved_path
        if self.saved_env is not None:
            os.environ["COVERBAL_MODULE_DIR"] = self.saved_env

    def test_zip_contents(self):
        import zipfile
        with zipfile.ZipFile(self.zip) as z:
            names = set(z.namelist())
        self.assertIn("coverbal/__init__.py", names)
        self.assertIn("coverbal/blender_manifest.toml", names)
        self.assertIn("coverbal/LICENSE", names)
        # The documentation the preferences open, with the pictures it shows.
        self.assertIn("coverbal/docs/addon.md", names)
        self.assertIn("coverbal/docs/images/sidebar_3d_viewport.png", names)
        # One module per Python the supported Blenders embed (native/python/blender_pythons.txt), this one's too.
        native = sorted(n for n in names if n.startswith("coverbal/native/_coverbal"))
        tags = sorted(re.search(r"\.(cpython-\d+)-", n).group(1) for n in native)
        pythons = sorted({python for _, python, _, _ in support.blender_pythons()})
        self.assertEqual(tags, sorted("cpython-" + p.replace(".", "") for p in pythons), native)
        self.assertIn("cpython-%d%d" % sys.version_info[:2], tags)
        self.assertFalse([n for n in names if "__pycache__" in n or n.endswith(".pyc")])
        libs = {n.rsplit("/", 1)[1] for n in names if re.match(r"coverbal/native/lib/[^/]+\.so", n)}
        self.assertLessEqual(REQUIRED_LIBS, libs)
        self.assertFalse([n for n in libs if GLIBC.match(n)], "glibc must not be bundled")
        # Every bundled library is listed in the NOTICE with its package, whose copyright file is in the zip.
        with zipfile.ZipFile(self.zip) as z:
            notice = z.read("coverbal/native/lib/NOTICE.txt").decode()
        listed = {}
        for line in notice.splitlines():
            fields = line.split()
            if fields and fields[0] in libs:
                listed[fields[0]] = fields[1]
        self.assertEqual(set(listed), libs)
        for lib, package in listed.items():
            self.assertIn("coverbal/native/lib/licenses/%s.copyright" % package, names, lib)
        self.assertIn("coverbal/native/lib/licenses/common-licenses/LGPL-2.1", names)  # libsndfile's

    def test_install_enable_use_disable(self):
        result = install_zip(self.zip)
        self.assertEqual(result, {'FINISHED'})
        if EXTENSIONS:  # Install from Disk enables it
            self.assertIn(MODULE, bpy.context.preferences.addons)
            module = sys.modules[MODULE]
        else:
            module = addon_utils.enable(MODULE, default_set=True)
        self.assertIsNotNone(module, "add-on failed to enable")
        installed = installed_dir(self.scripts)
        self.assertEqual(os.path.dirname(module.__file__), installed)
        # An extension's bl_info is dropped at load and rebuilt from the manifest (addon_utils.module_bl_info).
        self.assertEqual(addon_utils.module_bl_info(module)["blender"], (4, 2, 0) if EXTENSIONS else (3, 4, 0))
        native = installed_module("core.native")
        before = mapped_libraries()
        cb = native.load()
        self.assertTrue(cb.__file__.startswith(os.path.join(installed, "native")), cb.__file__)
        # In this process: a bundled library is either the zip's copy or one Blender had loaded already.
        bundled = set(os.listdir(os.path.join(installed, "native", "lib")))
        for path in mapped_libraries() - before:
            if os.path.basename(path) in bundled or any(path.split("/")[-1].startswith(b + ".") for b in bundled):
                self.assertTrue(path.startswith(os.path.join(installed, "native", "lib")), path)
        self.check_libraries_resolve_from_zip(os.path.join(installed, "native"), cb.__file__)
        for op in ("bake_bvh", "bake_gestures", "bake_all", "link_strip", "auto_bone_map"):
            self.assertTrue(hasattr(bpy.ops.coverbal, op), op)
        self.assertTrue(hasattr(bpy.types.Scene, "coverbal"))
        # Operators work from the installed copy: an armature gets its bone map.
        bpy.ops.object.armature_add()
        self.assertEqual(bpy.ops.coverbal.auto_bone_map(), {'FINISHED'})
        # Panels draw without errors (UILayout replaced by a stand-in: no window in --background).
        panels = installed_module("blender.panels")
        for cls in (panels.COVERBAL_PT_view3d, panels.COVERBAL_PT_sequencer):
            cls.draw(types.SimpleNamespace(layout=_Anything()), bpy.context)
        # The preferences entry belongs to the installed package's name and opens the documentation packed in it.
        preferences = installed_module("blender.preferences")
        self.assertEqual(preferences.ADDON_ID, MODULE)
        self.assertIsNotNone(bpy.context.preferences.addons[MODULE].preferences)
        self.assertEqual(preferences.docs_path(), os.path.join(installed, "docs", "addon.md"))
        preferences.COVERBAL_AP_preferences.draw(types.SimpleNamespace(layout=_Anything()), bpy.context)
        addon_utils.disable(MODULE, default_set=True)
        self.assertFalse(hasattr(bpy.types.Scene, "coverbal"))
        self.assertFalse(hasattr(bpy.types, "COVERBAL_PT_view3d"))


    def check_libraries_resolve_from_zip(self, native_dir, module_file):
        lib_dir = os.path.join(native_dir, "lib")
        bundled = {n for n in os.listdir(lib_dir) if ".so" in n}
        env = {k: v for k, v in os.environ.items() if k != "LD_LIBRARY_PATH"}
        # ldd: every dependency apart from glibc resolves inside the installed add-on.
        out = subprocess.run(["ldd", module_file], check=True, stdout=subprocess.PIPE, text=True, env=env).stdout
        resolved = {}
        for line in out.splitlines():
            fields = line.split()
            if len(fields) >= 3 and fields[1] == "=>":
                resolved[fields[0]] = fields[2]
        self.assertLessEqual(REQUIRED_LIBS, set(resolved))
        for soname, path in resolved.items():
            if not GLIBC.match(soname):
                self.assertEqual(path, os.path.join(lib_dir, soname), "%s resolves outside the zip" % soname)
        # A fresh CPython of the same version imports it: what the loader really maps comes from the zip.
        python = sys.executable if support.on_bpy_module() else "/usr/bin/python3"  # Blender's own is not CPython
        tag = "cpython-%d%d" % sys.version_info[:2]
        version = subprocess.run([python, "-c", "import sys; print('cpython-%d%d' % sys.version_info[:2])"],
                                 stdout=subprocess.PIPE, text=True).stdout.strip() if os.path.exists(python) else ""
        if version != tag:
            print("skipped the fresh-process check: %s is not %s" % (python, tag))
            return
        show_maps = "print('\\n'.join({l.split()[-1] for l in open('/proc/self/maps') if '.so' in l}))"
        code = "import sys; sys.path.insert(0, %r); import _coverbal; " % native_dir + show_maps
        maps = subprocess.run([python, "-c", code], check=True, stdout=subprocess.PIPE, text=True, env=env,
                              cwd=self.tmp.name).stdout.split()
        # A library the bare interpreter already maps is reused by the loader (same soname): Debian 13's
        # python3.13 has libz.so.1 loaded before any import.
        own = {os.path.basename(p).split(".so")[0] for p in subprocess.run(
            [python, "-c", show_maps], check=True, text=True, env=env, stdout=subprocess.PIPE).stdout.split()}
        for lib in sorted(n for n in bundled if n.split(".so")[0] not in own):
            self.assertIn(os.path.join(lib_dir, lib), maps, "%s not loaded from the zip" % lib)
            stem = lib.split(".so")[0] + ".so"
            self.assertFalse([p for p in maps if os.path.basename(p).startswith(stem) and not p.startswith(lib_dir)],
                             "a system copy of %s is loaded too" % lib)


OLD_MARK = "OLD_BUILD_MARK = True  # only in the older version\n"


def older_zip(new_zip, path):
    """The new zip made into an 'older version': version 0.0.1 (bl_info and manifest), a marker in its operators
    module and a file the new version no longer has."""
    import zipfile
    with zipfile.ZipFile(new_zip) as src, zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as dst:
        for item in src.infolist():
            data = src.read(item.filename)
            if item.filename == "coverbal/__init__.py":
                data, n = re.subn(rb'"version": \(\d+, \d+, \d+\)', b'"version": (0, 0, 1)', data)
                assert n == 1
            elif item.filename == "coverbal/blender_manifest.toml":
                data, n = re.subn(rb'^version = "[0-9.]+"', b'version = "0.0.1"', data, flags=re.M)
                assert n == 1
            elif item.filename == "coverbal/blender/operators.py":
                data += b"\n" + OLD_MARK.encode()
            dst.writestr(item, data)
        dst.writestr("coverbal/stale_module.py", "# only in the older version\n")
    return path


class UpgradeOverOlderInstall(unittest.TestCase):
    """An artist enabled an older Coverbal in their preferences, then installs the new zip over it (Preferences >
    Add-ons > Install; 4.2+: Install from Disk, which upgrades the enabled extension) and toggles it off and on,
    or restarts Blender: the new code runs, the old files are gone. Each session is a separate Blender on the
    same user folders (a temporary set: hermetic_env)."""

    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory(prefix="coverbal_upgrade_")
        cls.new_zip = build_zip(cls.tmp.name)
        cls.old_zip = older_zip(cls.new_zip, os.path.join(cls.tmp.name, "coverbal-0.0.1.zip"))
        cls.env = support.hermetic_env(os.path.join(cls.tmp.name, "artist"), keep_coverbal=False)

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def session(self, code):
        """Runs code in a Blender started as the artist does (with their preferences); returns its RESULT lines."""
        prologue = ("import sys, os, bpy, addon_utils\n"
                    "MODULE = %r\n"
                    "def install(path):\n"
                    "    if %r:\n"
                    "        return bpy.ops.extensions.package_install_files(filepath=path, repo=%r,"
                    " enable_on_install=True)\n"
                    "    return bpy.ops.preferences.addon_install(filepath=path, overwrite=True)\n"
                    "def result(key, value): print('RESULT %%s=%%r' %% (key, value), flush=True)\n"
                    "def running():\n"
                    "    mod = sys.modules.get(MODULE)\n"
                    "    ops = sys.modules.get(MODULE + '.blender.operators')\n"
                    "    return (tuple(addon_utils.module_bl_info(mod)['version']) if mod else None,"
                    " hasattr(ops, 'OLD_BUILD_MARK'),"
                    " os.path.dirname(mod.__file__) if mod else None)\n") % (MODULE, EXTENSIONS, EXTENSION_REPO)
        script = os.path.join(self.tmp.name, "session.py")
        with open(script, "w") as fh:
            fh.write(prologue + code)
        proc = subprocess.run([bpy.app.binary_path, "--background", "--python-exit-code", "1", "--python", script],
                              env=self.env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                              errors="replace", timeout=300, cwd=self.tmp.name)
        self.assertEqual(proc.returncode, 0, proc.stdout[-3000:])
        self.assertNotIn("Traceback", proc.stdout, proc.stdout[-3000:])
        import ast
        return {m.group(1): ast.literal_eval(m.group(2))
                for m in re.finditer(r"^RESULT (\w+)=(.*)$", proc.stdout, re.M)}

    def test_upgrade(self):
        if not support.reads_preferences_at_start():
            self.skipTest("this Blender cannot start with the user's preferences (PyPI's bpy 4.2 crashes reading "
                          "them): test_install_over_enabled_older_version covers the upgrade in one session")
        from coverbal import bl_info
        new = tuple(bl_info["version"])
        if EXTENSIONS:
            addons = os.path.join(self.env["BLENDER_USER_EXTENSIONS"], EXTENSION_REPO)
        else:
            addons = os.path.join(self.env["BLENDER_USER_SCRIPTS"], "addons")
        # 1. The older version, installed and enabled, saved in the preferences.
        r = self.session("install(%r)\n"
                         "addon_utils.enable(MODULE, default_set=True)\n"
                         "result('running', running())\n"
                         "bpy.ops.wm.save_userpref()\n" % self.old_zip)
        self.assertEqual(r["running"], ((0, 0, 1), True, os.path.join(addons, "coverbal")))
        self.assertTrue(os.path.exists(os.path.join(addons, "coverbal", "stale_module.py")))
        # 2. Next day: Blender starts with it enabled; the new zip is installed over it, the add-on toggled.
        r = self.session("result('at_start', running())\n"
                         "install(%r)\n"
                         "addon_utils.disable(MODULE, default_set=True)\n"
                         "result('enabled', addon_utils.enable(MODULE, default_set=True) is not None)\n"
                         "result('running', running())\n"
                         "bpy.ops.object.armature_add()\n"
                         "result('auto_bone_map', bpy.ops.coverbal.auto_bone_map())\n"
                         "bpy.ops.wm.save_userpref()\n" % self.new_zip)
        self.assertEqual(r["at_start"], ((0, 0, 1), True, os.path.join(addons, "coverbal")))
        self.assertTrue(r["enabled"])
        self.assertEqual(r["running"], (new, False, os.path.join(addons, "coverbal")))
        self.assertEqual(r["auto_bone_map"], {'FINISHED'})
        self.assertFalse(os.path.exists(os.path.join(addons, "coverbal", "stale_module.py")))
        self.assertEqual([n for n in os.listdir(addons) if "coverbal" in n.lower()], ["coverbal"])
        # 3. After a restart only the new version loads, enabled from the preferences.
        r = self.session("result('at_start', running())\n"
                         "result('found', [m.__file__ for m in addon_utils.modules() if m.__name__ == MODULE])\n"
                         "result('has_ops', hasattr(bpy.ops.coverbal, 'bake_gestures'))\n")
        self.assertEqual(r["at_start"], (new, False, os.path.join(addons, "coverbal")))
        self.assertEqual(r["found"], [os.path.join(addons, "coverbal", "__init__.py")])
        self.assertTrue(r["has_ops"])


    def test_install_over_enabled_older_version(self):
        """The same upgrade within one Blender session: the older version installed and enabled, the new zip
        installed over it and the add-on toggled."""
        from coverbal import bl_info
        new = tuple(bl_info["version"])
        env = self.env
        self.env = support.hermetic_env(os.path.join(self.tmp.name, "one_session"), keep_coverbal=False)
        try:
            root = (self.env["BLENDER_USER_EXTENSIONS"] if EXTENSIONS else self.env["BLENDER_USER_SCRIPTS"])
            installed = os.path.join(root, EXTENSION_REPO if EXTENSIONS else "addons", "coverbal")
            r = self.session("install(%r)\n"
                             "addon_utils.enable(MODULE, default_set=True)\n"
                             "result('old', running())\n"
                             "install(%r)\n"
                             "addon_utils.disable(MODULE, default_set=True)\n"
                             "result('enabled', addon_utils.enable(MODULE, default_set=True) is not None)\n"
                             "result('new', running())\n"
                             "bpy.ops.object.armature_add()\n"
                             "result('auto_bone_map', bpy.ops.coverbal.auto_bone_map())\n"
                             % (self.old_zip, self.new_zip))
        finally:
            self.env = env
        self.assertEqual(r["old"], ((0, 0, 1), True, installed))
        self.assertTrue(r["enabled"])
        self.assertEqual(r["new"], (new, False, installed))
        self.assertEqual(r["auto_bone_map"], {'FINISHED'})
        self.assertFalse(os.path.exists(os.path.join(installed, "stale_module.py")))


class NativeModuleMessages(unittest.TestCase):
    def test_python_mismatch_is_explained(self):
        from coverbal.core import native
        with tempfile.TemporaryDirectory() as d:
            open(os.path.join(d, "_coverbal.cpython-312-x86_64-linux-gnu.so"), "wb").close()
            with self.assertRaises(native.NativeModuleError) as ctx:
                native.find_module_file([d])
        msg = str(ctx.exception)
        self.assertIn("Python 3.12", msg)
        self.assertIn("Python %d.%d" % sys.version_info[:2], msg)

    def test_missing_module_is_explained(self):
        from coverbal.core import native
        with tempfile.TemporaryDirectory() as d:
            with self.assertRaises(native.NativeModuleError) as ctx:
                native.find_module_file([d])
        self.assertIn("COVERBAL_MODULE_DIR", str(ctx.exception))

    def test_broken_module_file_is_explained(self):
        from coverbal.core import native
        import importlib.machinery
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "_coverbal" + importlib.machinery.EXTENSION_SUFFIXES[0])
            with open(path, "wb") as fh:
                fh.write(b"not an ELF file")
            self.assertEqual(native.find_module_file([d]), path)
            saved = (native._module, sys.modules.pop("_coverbal", None), native.candidate_dirs)
            native._module = None
            native.candidate_dirs = lambda: [d]
            try:
                with self.assertRaises(native.NativeModuleError) as ctx:
                    native.load()
                self.assertIn("could not be loaded", str(ctx.exception))
            finally:
                native._module, module, native.candidate_dirs = saved
                if module is not None:
                    sys.modules["_coverbal"] = module


class ExtensionValidator(unittest.TestCase):
    """Blender's own extension validator passes the zip: `blender --command extension validate ZIP` (4.2+); on
    PyPI's bpy module, which has no --command, the same handler that command calls (bl_pkg.cli_extension)."""

    def test_blender_validates_the_zip(self):
        if not EXTENSIONS:
            self.skipTest("Blender %d.%d has no extension validator (4.2+)" % bpy.app.version[:2])
        with tempfile.TemporaryDirectory(prefix="coverbal_validate_") as tmp:
            path = build_zip(tmp)
            if support.on_bpy_module():
                import contextlib
                import io
                import bl_pkg
                out = io.StringIO()
                with contextlib.redirect_stdout(out), contextlib.redirect_stderr(out):
                    try:
                        code = bl_pkg.cli_extension(["validate", path])
                    except SystemExit as e:
                        code = e.code
                text = out.getvalue()
            else:
                proc = subprocess.run([bpy.app.binary_path, "--factory-startup", "--command", "extension",
                                       "validate", path], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                      text=True, errors="replace", timeout=300)
                code, text = proc.returncode, proc.stdout
        print(text)
        self.assertEqual(code, 0, text)
        self.assertIn("Success", text)


class Manifest(unittest.TestCase):
    def test_manifest_matches_bl_info(self):
        path = os.path.join(support.ADDON_DIR, "coverbal", "blender_manifest.toml")
        with open(path, "rb") as fh:
            manifest = tomllib.load(fh)
        import coverbal
        self.assertEqual(manifest["id"], "coverbal")
        self.assertEqual(manifest["type"], "add-on")
        self.assertEqual(manifest["schema_version"], "1.0.0")
        self.assertEqual(tuple(int(v) for v in manifest["version"].split(".")), coverbal.bl_info["version"])
        self.assertEqual(manifest["blender_version_min"], "4.2.0")
        self.assertEqual(manifest["license"], ["SPDX:GPL-3.0-or-later"])
        self.assertEqual(manifest["platforms"], ["linux-x64"])

    def test_manifest_follows_the_extension_rules(self):
        """What Blender's extension validator (bl_pkg blender_ext.py, strict mode) checks, as far as it
        applies: short texts of at most 64 characters without final punctuation, known permission keys,
        add-on tags from the platform's list, three-number Blender versions."""
        path = os.path.join(support.ADDON_DIR, "coverbal", "blender_manifest.toml")
        with open(path, "rb") as fh:
            manifest = tomllib.load(fh)
        for key in ("schema_version", "id", "version", "name", "tagline", "maintainer", "type", "license",
                    "blender_version_min"):
            self.assertIn(key, manifest)
        terse = [("tagline", manifest["tagline"])] + [("permissions." + k, v)
                                                     for k, v in manifest.get("permissions", {}).items()]
        for what, text in terse:
            self.assertLessEqual(len(text), 64, what)
            self.assertTrue(text[-1].isalnum() or text[-1] in ")]}", what)
            self.assertEqual(text, text.strip(), what)
        self.assertLessEqual(set(manifest.get("permissions", {})), {"files", "network", "clipboard", "camera",
                                                                    "microphone"})
        tags = {"3D View", "Add Curve", "Add Mesh", "Animation", "Bake", "Camera", "Compositing", "Development",
                "Game Engine", "Geometry Nodes", "Grease Pencil", "Import-Export", "Lighting", "Material",
                "Modeling", "Mesh", "Node", "Object", "Paint", "Pipeline", "Physics", "Render", "Rigging", "Scene",
                "Sculpt", "Sequencer", "System", "Text Editor", "Tracking", "User Interface", "UV"}
        self.assertLessEqual(set(manifest["tags"]), tags)
        self.assertRegex(manifest["blender_version_min"], r"^\d+\.\d+\.\d+$")
        self.assertTrue(manifest["id"].isidentifier() and "__" not in manifest["id"])


if __name__ == "__main__":
    support.run([HermeticRun, InstallFromZip, UpgradeOverOlderInstall, NativeModuleMessages, ExtensionValidator,
                 Manifest])
