#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""Packs one _coverbal module as a wheel for Blender's extension system (blender_manifest.toml `wheels`):
coverbal_native-VERSION-cpXY-cpXY-PLATFORM_TAG.whl holding the package coverbal_native/ with the module, the
shared libraries it needs beside it (Windows finds a .pyd's DLLs in its own folder; macOS modules look in
@loader_path), and the licence of everything bundled under coverbal_native/licenses/. Blender installs the wheel
of its own Python and platform into the extensions' site-packages; the add-on's loader (coverbal/core/native.py)
finds the package there.

The wheel is written reproducibly (sorted entries, fixed timestamps) and atomically.

usage: wheel.py --module FILE --python X.Y --tag PLATFORM_TAG --version V [--lib FILE ...]
                [--licenses DIR ...] [--notice FILE] --out-dir DIR
A --licenses DIR lands as coverbal_native/licenses/<basename of DIR>/...; --notice as coverbal_native/NOTICE.txt.
Prints the wheel's path.
"""
import argparse
import base64
import hashlib
import os
import re
import sys
import tempfile
import zipfile

PACKAGE = "coverbal_native"
EPOCH = (2020, 1, 1, 0, 0, 0)  # zip timestamps: reproducible wheels

INIT = '''"""Coverbal's compiled core for Blender (the _coverbal module beside this file).

The Coverbal add-on loads it with coverbal.core.native; it is not meant to be imported on its own.
"""
import os

MODULE_DIR = os.path.dirname(os.path.abspath(__file__))
'''


def record_line(name, data):
    digest = base64.urlsafe_b64encode(hashlib.sha256(data).digest()).rstrip(b"=").decode()
    return "%s,sha256=%s,%d" % (name, digest, len(data))


def build(module, python, tag, version, libs, licenses, out_dir, notice=None):
    nodot = python.replace(".", "")
    if not re.match(r"^3\d+$", nodot):
        raise SystemExit("wheel: --python must be 3.X, not %r" % python)
    if not os.path.basename(module).startswith("_coverbal."):
        raise SystemExit("wheel: %s is not a _coverbal module" % module)
    py_tag = "cp" + nodot
    name = "%s-%s-%s-%s-%s.whl" % (PACKAGE, version, py_tag, py_tag, tag)
    dist_info = "%s-%s.dist-info" % (PACKAGE, version)
    files = [("%s/__init__.py" % PACKAGE, INIT.encode())]
    for path in [module] + list(libs):
        with open(path, "rb") as f:
            files.append(("%s/%s" % (PACKAGE, os.path.basename(path)), f.read()))
    if notice:
        with open(notice, "rb") as f:
            files.append(("%s/NOTICE.txt" % PACKAGE, f.read()))
    for folder in licenses:
        for root, dirs, names in os.walk(folder):
            dirs.sort()
            for n in sorted(names):
                full = os.path.join(root, n)
                rel = os.path.relpath(full, os.path.dirname(folder.rstrip("/")))
                with open(full, "rb") as f:
                    files.append(("%s/licenses/%s" % (PACKAGE, rel.replace(os.sep, "/")), f.read()))
    metadata = ("Metadata-Version: 2.1\nName: %s\nVersion: %s\n"
                "Summary: Coverbal's compiled core (speech-driven gesture animation) for its Blender add-on\n"
                "License: GPL-3.0-or-later\nRequires-Python: ==%s.*\n" % (PACKAGE, version, python))
    wheel = ("Wheel-Version: 1.0\nGenerator: coverbal scripts/platforms/wheel.py\nRoot-Is-Purelib: false\n"
             "Tag: %s-%s-%s\n" % (py_tag, py_tag, tag))
    files.append(("%s/METADATA" % dist_info, metadata.encode()))
    files.append(("%s/WHEEL" % dist_info, wheel.encode()))
    files.sort(key=lambda f: f[0])
    record = "".join(record_line(n, d) + "\n" for n, d in files) + "%s/RECORD,,\n" % dist_info
    os.makedirs(out_dir, exist_ok=True)
    out = os.path.join(out_dir, name)
    fd, tmp = tempfile.mkstemp(prefix=".wheel-", dir=out_dir)
    os.close(fd)
    try:
        with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
            for n, d in files + [("%s/RECORD" % dist_info, record.encode())]:
                info = zipfile.ZipInfo(n, EPOCH)
                info.compress_type = zipfile.ZIP_DEFLATED
                info.external_attr = (0o755 if n.endswith((".so", ".pyd", ".dll", ".dylib")) else 0o644) << 16
                z.writestr(info, d)
        os.replace(tmp, out)
    except BaseException:
        os.unlink(tmp)
        raise
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--module", required=True)
    ap.add_argument("--python", required=True)
    ap.add_argument("--tag", required=True)
    ap.add_argument("--version", required=True)
    ap.add_argument("--lib", action="append", default=[])
    ap.add_argument("--licenses", action="append", default=[])
    ap.add_argument("--notice")
    ap.add_argument("--out-dir", required=True)
    a = ap.parse_args(argv)
    print(build(a.module, a.python, a.tag, a.version, a.lib, a.licenses, a.out_dir, a.notice))
    return 0


if __name__ == "__main__":
    sys.exit(main())
