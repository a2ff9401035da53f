#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""Builds Coverbal's add-on zip for every release platform, as Blender expects them:

  coverbal-<version>-linux-x64.zip      scripts/build_addon.sh: the native modules loose in coverbal/native/ with
                                        their shared libraries, so that Blender 3.4 (legacy add-on) and 4.2+
                                        (extension) install the same zip
  coverbal-<version>-windows_x64.zip    Blender's own `extension build --split-platforms` of the add-on with one
  coverbal-<version>-macos_arm64.zip    wheel per platform and Python (coverbal_native-<v>-cp311/cp313-<tag>.whl,
  coverbal-<version>-macos_x64.zip      scripts/platforms/wheel.py) listed in blender_manifest.toml `wheels`;
                                        each zip keeps only its own platform's wheels. Blender 4.2+ only.

The Windows and macOS modules come from scripts/build_platforms.sh (run here if a platform's build is missing).
Blender's builder and validator run from PyPI's bpy (blender_tests/bpy_matrix.py's venv of 4.5 LTS, or 5.2 LTS
where this machine has no Python 3.11):
bpy has no `blender --command`, so its handler (bl_pkg.cli_extension) is called, as the tests do. Every zip
is validated the same way.

usage: build_extensions.py [--build BUILD] [--out-dir DIR] [--bpy-build BUILD] [--skip-linux] [PLATFORM ...]
Prints the zips' paths.
"""
import argparse
import glob
import os
import re
import shutil
import subprocess
import sys
import tempfile

import repo  # noqa: E402  (scripts/repo.py: this checkout's paths)

HERE = repo.SCRIPTS
ROOT = repo.ROOT
sys.path.insert(0, os.path.join(ROOT, "blender_tests"))

# One row per wheel platform: Blender's platform name, the wheel tag, the libraries bundled beside the module
# (relative to the platform's deps prefix of scripts/platforms/deps.sh).
PLATFORMS = {
    # the wheels' scipy_openblas.dll and libsndfile_x64.dll renamed (deps.sh)
    "windows-x64": ("win_amd64", ["bin/coverbal_openblas.dll", "bin/coverbal_sndfile.dll"]),
    "macos-arm64": ("macosx_11_0_arm64", ["lib/libscipy_openblas.dylib", "lib/libsndfile.1.dylib"]),
    "macos-x64": ("macosx_11_0_x86_64", ["lib/libscipy_openblas.dylib", "lib/libsndfile.1.dylib"]),
}
# What the module holds besides Coverbal: (licence folder, source package, what, licence, how), the texts under
# coverbal_native/licenses/NAME/:
# libsndfile beside it (PyPI's soundfile wheel) with the codecs linked into that library, libsamplerate linked in
# statically, OpenBLAS beside it, the header-only libraries compiled into it. GoogleTest builds only the tests and
# is not shipped.
IN_SNDFILE = "inside libsndfile's shared library"
BUNDLED = [
    ("sndfile", "soundfile", "libsndfile", "LGPL-2.1-or-later", "shared library beside the module"),
    ("flac", "flac", "libFLAC", "BSD-3-Clause", IN_SNDFILE),
    ("ogg", "libogg", "libogg", "BSD-3-Clause", IN_SNDFILE),
    ("vorbis", "libvorbis", "libvorbis, libvorbisenc", "BSD-3-Clause", IN_SNDFILE),
    ("opus", "opus", "libopus", "BSD-3-Clause", IN_SNDFILE),
    ("mpg123", "mpg123", "libmpg123", "LGPL-2.1-only", IN_SNDFILE),
    ("lame", "lame", "libmp3lame", "LGPL-2.0-or-later", IN_SNDFILE),
    ("samplerate", "libsamplerate", "libsamplerate", "BSD-2-Clause", "static"),
    ("openblas", "scipy_openblas32", "OpenBLAS (scipy-openblas32) with its Fortran runtime", "BSD-3-Clause; runtime exceptions",
     "shared library beside the module"),
    ("eigen3", "eigen3", "Eigen", "MPL-2.0", "header-only, compiled in"),
    ("nlohmann_json", "nlohmann-json3", "nlohmann/json", "MIT", "header-only, compiled in"),
    ("pybind11", "pybind11", "pybind11", "BSD-3-Clause", "header-only, compiled in"),
]
# Only in some platforms' modules: PortAudio (sound-device input, native/device/) is linked statically into the Windows
# one; macOS' would need Apple's CoreAudio SDK.
BUNDLED_ON = {
    "windows-x64": [("portaudio", "portaudio19", "PortAudio", "MIT", "static")],
}


def bundled(platform):
    """What the platform's module holds besides Coverbal: BUNDLED and its own."""
    return BUNDLED + BUNDLED_ON.get(platform, [])  # the Blender whose extension builder makes the zips (an LTS of blender_pythons.txt)


def log(msg):
    sys.stderr.write("build_extensions: %s\n" % msg)


def manifest_version():
    with open(os.path.join(ROOT, "addon", "coverbal", "blender_manifest.toml")) as f:
        return re.search(r'^version = "([^"]+)"', f.read(), re.M).group(1)


def python_versions():
    """The distinct Pythons of native/python/blender_pythons.txt."""
    out = []
    with open(os.path.join(ROOT, "native", "python", "blender_pythons.txt")) as f:
        for line in f:
            if re.match(r"^\d", line):
                v = line.split()[1]
                if v not in out:
                    out.append(v)
    return out


def builder_python(build):
    """The python of the bpy venv whose bl_pkg builds and validates the zips."""
    import bpy_matrix
    row = bpy_matrix.extension_builder()
    if row is None:
        raise SystemExit("build_extensions: no Python for any of bpy %s on this machine (blender_pythons.txt; "
                         "pyenv provides them)" % ", ".join(bpy_matrix.EXTENSION_BUILDER_SERIES))
    return bpy_matrix.ensure_venv(build, row[2], row[1], log=log)


def run_bl_pkg(python, args):
    """Runs Blender's extension command line (bl_pkg.cli_extension) inside PyPI's bpy; (exit code, output)."""
    code = ("import sys, bpy, bl_pkg\n"
            "try:\n"
            "    rc = bl_pkg.cli_extension(sys.argv[1:])\n"
            "except SystemExit as e:\n"
            "    rc = e.code\n"
            "sys.exit(rc or 0)\n")
    env = dict(os.environ)
    with tempfile.TemporaryDirectory(prefix="coverbal_bl_pkg_") as home:
        # Hermetic: Blender's own settings and extensions stay untouched.
        for key in ("CONFIG", "SCRIPTS", "EXTENSIONS", "DATAFILES"):
            env["BLENDER_USER_" + key] = os.path.join(home, key.lower())
        proc = subprocess.run([python, "-c", code] + args, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                              text=True, errors="replace", env=env, timeout=900)
    return proc.returncode, proc.stdout


def platform_wheels(build, platform, version, out_dir):
    tag, libs = PLATFORMS[platform]
    top = os.path.join(build, "platforms", platform)
    modules = sorted(m for m in glob.glob(os.path.join(top, "build", "native", "_coverbal.*"))
                     if m.endswith((".pyd", ".so")))
    deps = os.path.join(top, "deps")
    wheels = []
    for py in python_versions():
        nodot = py.replace(".", "")
        mine = [m for m in modules if re.search(r"\.(cp|cpython-)%s-" % nodot, os.path.basename(m))]
        if len(mine) != 1:
            raise SystemExit("build_extensions: %s has %d _coverbal modules for Python %s in %s/build/native "
                             "(scripts/build_platforms.sh %s)" % (platform, len(mine), py, top, platform))
        lib_paths = [os.path.join(deps, l) for l in libs]
        for l in lib_paths:
            if not os.path.isfile(l):
                raise SystemExit("build_extensions: %s missing (scripts/platforms/deps.sh %s)" % (l, platform))
        cmd = [sys.executable, os.path.join(HERE, "platforms", "wheel.py"), "--module", mine[0], "--python", py,
               "--tag", tag, "--version", version, "--out-dir", out_dir,
               "--notice", notice_file(build, platform, out_dir)]
        for folder in license_folders(build, platform, out_dir):
            cmd += ["--licenses", folder]
        for l in lib_paths:
            cmd += ["--lib", l]
        wheels.append(subprocess.run(cmd, check=True, stdout=subprocess.PIPE, text=True).stdout.strip())
    return wheels


def pybind11_dir(build):
    found = sorted(glob.glob(os.path.join(build, "platforms", "pybind11-*", "pybind11-*.dist-info")))
    if not found:
        raise SystemExit("build_extensions: no pybind11 in %s/platforms (scripts/build_platforms.sh)" % build)
    return found[-1]


def license_folders(build, platform, scratch):
    """One folder per bundled component, named as in BUNDLED, holding its licence and copyright files (the
    pybind11 one is made in scratch)."""
    licenses = os.path.join(build, "platforms", platform, "deps", "share", "licenses")
    folders = []
    for name, _source, _what, _licence, _how in bundled(platform):
        path = pybind11_dir(build) if name == "pybind11" else os.path.join(licenses, name)
        if not os.path.isdir(path) or not os.listdir(path):
            raise SystemExit("build_extensions: no licence files for %s in %s" % (name, path))
        if name == "pybind11":  # a folder named after the component, holding only the licence
            dest = os.path.join(scratch, "licenses", "pybind11")
            os.makedirs(dest, exist_ok=True)
            shutil.copy2(os.path.join(path, "LICENSE"), os.path.join(dest, "LICENSE"))
            path = dest
        folders.append(path)
    return folders


def notice_file(build, platform, out_dir):
    """NOTICE.txt of a platform's wheel: each bundled component, how, its licence, and its source."""
    versions = os.path.join(build, "platforms", platform, "deps", "share", "coverbal-deps.txt")
    sources = open(versions).read().splitlines() if os.path.exists(versions) else []
    lines = ["Coverbal's compiled core for %s (GPL-3.0-or-later, the add-on's LICENSE) bundles:" % platform, ""]
    pybind11 = os.path.basename(pybind11_dir(build)).replace(".dist-info", "").replace("-", " ")
    for name, package, what, licence, how in bundled(platform):
        source = [l for l in sources if re.search(r"(source %s |PyPI %s-)" % (re.escape(package), re.escape(package)), l)]
        if name == "pybind11":
            source = ["PyPI %s" % pybind11]
        if not source:
            raise SystemExit("build_extensions: %s is not in %s" % (package, versions))
        lines.append("%-14s %s; %s; %s" % (name, what, licence, how))
        lines.append("%-14s from %s" % ("", source[0]))
    lines += ["", "Built with zig (PyPI ziglang; libc++ and compiler-rt linked in statically: Apache-2.0 WITH "
              "LLVM-exception; on Windows the mingw-w64 start-up code: ZPL-2.1 and public domain).",
              "Licence texts: licenses/<name>/. Debian source packages: https://snapshot.debian.org/."]
    path = os.path.join(out_dir, "NOTICE-%s.txt" % platform)
    os.makedirs(out_dir, exist_ok=True)
    with open(path, "w") as f:
        f.write("\n".join(lines) + "\n")
    return path


def stage_addon(stage, wheels, platforms):
    """addon/coverbal without caches or loose native modules, its manifest naming the platforms and wheels."""
    src = os.path.join(ROOT, "addon", "coverbal")
    dest = os.path.join(stage, "coverbal")
    shutil.copytree(src, dest, ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "native"))
    os.makedirs(os.path.join(dest, "wheels"))
    for w in wheels:
        shutil.copy2(w, os.path.join(dest, "wheels"))
    shutil.copy2(os.path.join(ROOT, "LICENSE"), os.path.join(dest, "LICENSE"))
    os.makedirs(os.path.join(dest, "docs"), exist_ok=True)
    for doc in repo.ADDON_DOCS:
        src_doc, dest_doc = os.path.join(ROOT, doc), os.path.join(dest, "docs", os.path.basename(doc))
        if os.path.isdir(src_doc):
            shutil.copytree(src_doc, dest_doc, dirs_exist_ok=True)
        else:
            shutil.copy2(src_doc, dest_doc)
    path = os.path.join(dest, "blender_manifest.toml")
    with open(path) as f:
        text = f.read()
    listed = ",\n".join('  "./wheels/%s"' % os.path.basename(w) for w in sorted(wheels))
    text, n = re.subn(r"^platforms = \[.*\]$", "platforms = [%s]\nwheels = [\n%s,\n]"
                      % (", ".join('"%s"' % p for p in platforms), listed), text, flags=re.M)
    if n != 1:
        raise SystemExit("build_extensions: no `platforms = [...]` line in %s" % path)
    text = re.sub(r"^# The zip holds a compiled CPython extension.*$",
                  "# One compiled _coverbal wheel per platform and Python (scripts/build_extensions.py).", text,
                  flags=re.M)
    with open(path, "w") as f:
        f.write(text)
    return dest


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("--out-dir")
    ap.add_argument("--bpy-build", help="build folder of the bpy venvs (blender_tests/bpy_matrix.py; default: --build)")
    ap.add_argument("--skip-linux", action="store_true", help="only the Windows and macOS zips")
    ap.add_argument("platforms", nargs="*", metavar="PLATFORM", help=", ".join(sorted(PLATFORMS)))
    a = ap.parse_args(argv)
    for p in a.platforms:
        if p not in PLATFORMS:
            ap.error("unknown platform %r (known: %s)" % (p, ", ".join(sorted(PLATFORMS))))
    build = os.path.abspath(a.build)
    out_dir = os.path.abspath(a.out_dir or os.path.join(build, "dist"))
    platforms = a.platforms or sorted(PLATFORMS)
    version = manifest_version()
    os.makedirs(out_dir, exist_ok=True)
    zips = []
    if not a.skip_linux:
        linux = os.path.join(out_dir, "coverbal-%s-linux-x64.zip" % version)
        subprocess.run([os.path.join(HERE, "build_addon.sh"), build, linux], check=True, stdout=subprocess.DEVNULL)
        zips.append(linux)
    missing = [p for p in platforms if not [m for m in glob.glob(os.path.join(build, "platforms", p, "build", "native",
                                                                          "_coverbal.*")) if m.endswith((".pyd", ".so"))]]
    if missing:
        log("building %s (scripts/build_platforms.sh)" % ", ".join(missing))
        subprocess.run([os.path.join(HERE, "build_platforms.sh"), "--build-dir", build] + missing, check=True,
                       stdout=subprocess.DEVNULL)
    python = builder_python(os.path.abspath(a.bpy_build or build))
    with tempfile.TemporaryDirectory(prefix="coverbal_ext_") as tmp:
        wheels = []
        for p in platforms:
            wheels += platform_wheels(build, p, version, os.path.join(tmp, "wheels"))
        source = stage_addon(os.path.join(tmp, "stage"), wheels, platforms)
        built = os.path.join(tmp, "out")
        os.makedirs(built)
        code, text = run_bl_pkg(python, ["build", "--split-platforms", "--source-dir", source,
                                         "--output-dir", built])
        if code != 0:
            raise SystemExit("build_extensions: Blender's extension build failed:\n" + text)
        for z in sorted(glob.glob(os.path.join(built, "*.zip"))):
            code, text = run_bl_pkg(python, ["validate", z])
            if code != 0:
                raise SystemExit("build_extensions: Blender's validator refused %s:\n%s" % (os.path.basename(z), text))
            dest = os.path.join(out_dir, os.path.basename(z))
            os.replace(z, dest) if os.stat(z).st_dev == os.stat(out_dir).st_dev else shutil.move(z, dest)
            zips.append(dest)
    for z in zips:
        print(z)
    return 0


if __name__ == "__main__":
    sys.exit(main())
