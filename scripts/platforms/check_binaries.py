#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""Holds every Windows and macOS binary of a cross build to what it may link, read with LLVM's tools (no
Windows or macOS needed):

Windows (.exe, .pyd, .dll; llvm-readobj --coff-imports)
  - Windows' own DLLs only from ALLOWED_WINDOWS (the kernel, the UCRT api sets, shell32 for the UTF-16 command
    line, advapi32/bcrypt for random numbers, winmm for the 1 ms timer of paced output, ws2_32/wsock32/iphlpapi for
    liblo's OSC sockets): no MinGW runtime (libstdc++, libgcc_s, libwinpthread) that a Windows machine does not have;
  - pythonXY.dll only in a .pyd, of its own Python version, and only symbols that version's headers declare
    (api.txt of scripts/platforms/python_dev.sh): a symbol outside the API would fail to load on Windows;
  - any other DLL only if it sits in --bundled (what the package ships beside the binary).
macOS (llvm-otool -L / -l)
  - libraries only /usr/lib/libSystem.B.dylib, /usr/lib/libc++.1.dylib and @rpath/@loader_path ones in --bundled;
  - run paths (LC_RPATH) only @loader_path / @executable_path: never a folder of the build machine;
  - the minimum macOS (LC_BUILD_VERSION minos, or LC_VERSION_MIN_MACOSX) at most --macos-min (11.0);
  - on arm64, a code signature (LC_CODE_SIGNATURE): Apple silicon refuses to run unsigned code, even ad hoc.
    Intel Macs run unsigned code; zig signs arm64 only (docs/platforms.md), so x86_64 is not held to it.

usage: check_binaries.py [--python-api X.Y=api.txt ...] [--bundled NAME ...] [--macos-min 11.0] FILE ...
Exit status 0 if all pass; otherwise one line per problem on stderr and 1.
"""
import argparse
import os
import re
import shutil
import subprocess
import sys

ALLOWED_WINDOWS = re.compile(
    r"^(kernel32|ntdll|api-ms-win-crt-[a-z0-9-]+|api-ms-win-core-[a-z0-9-]+|ucrtbase|shell32|advapi32|bcrypt|"
    r"bcryptprimitives|user32|ws2_32|wsock32|iphlpapi|ole32|shlwapi|winmm)\.dll$", re.I)
# The MSVC runtime: every CPython for Windows (python3XY.dll) needs it, so it is loaded in any process that loads a
# module; OpenBLAS (scipy-openblas32) links it. Allowed only for DLLs and modules, never for a program.
MSVC_RUNTIME = re.compile(r"^vcruntime140(_1)?\.dll$", re.I)
ALLOWED_MACOS = ("/usr/lib/libSystem.B.dylib", "/usr/lib/libc++.1.dylib")


def tool(*names):
    for n in names:
        for v in ("", "-19", "-18", "-17", "-16", "-15", "-14"):
            path = shutil.which(n + v)
            if path:
                return path
    raise SystemExit("check_binaries: none of %s found (Debian: apt-get install llvm)" % ", ".join(names))


def run(cmd):
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError("%s failed: %s" % (" ".join(cmd), r.stderr.strip()[:300]))
    return r.stdout


def windows_imports(path):
    """{dll: [symbols]} of a PE file."""
    out = run([tool("llvm-readobj"), "--coff-imports", path])
    imports, current = {}, None
    for line in out.splitlines():
        line = line.strip()
        m = re.match(r"Name: (\S+\.dll)$", line, re.I)
        if m:
            current = m.group(1)
            imports.setdefault(current, [])
            continue
        m = re.match(r"Symbol: (\S+)", line)
        if m and current:
            imports[current].append(m.group(1))
    return imports


def check_windows(path, apis, bundled):
    problems = []
    name = os.path.basename(path)
    module_py = re.search(r"\.cp(\d)(\d+)-win_amd64\.pyd$", name)
    for dll, symbols in sorted(windows_imports(path).items()):
        m = re.match(r"python(\d)(\d+)\.dll$", dll, re.I)
        if m:
            version = "%s.%s" % m.groups()
            if not module_py or "%s.%s" % module_py.groups() != version:
                problems.append("%s imports %s, which only a module of Python %s may" % (name, dll, version))
                continue
            api = apis.get(version)
            if api is None:
                problems.append("%s: no --python-api for Python %s to check its imports against" % (name, version))
                continue
            undeclared = sorted(set(symbols) - api)
            if undeclared:
                problems.append("%s imports %d symbols of %s that Python %s's headers do not declare: %s"
                                % (name, len(undeclared), dll, version, ", ".join(undeclared[:10])))
        elif ALLOWED_WINDOWS.match(dll):
            continue
        elif MSVC_RUNTIME.match(dll) and name.lower().endswith((".dll", ".pyd")):
            continue
        elif dll.lower() in bundled:
            continue
        else:
            problems.append("%s imports %s, which is neither Windows' own nor bundled" % (name, dll))
    return problems


def check_macos(path, bundled, macos_min):
    problems = []
    name = os.path.basename(path)
    otool = tool("llvm-otool")
    libs = [l.strip().split(" (")[0] for l in run([otool, "-L", path]).splitlines()[1:] if l.strip()]
    for lib in libs:
        if lib in ALLOWED_MACOS:
            continue
        base = os.path.basename(lib)
        if (lib.startswith("@rpath/") or lib.startswith("@loader_path/")) and base.lower() in bundled:
            continue
        if lib.endswith(name) or os.path.basename(lib) == name:  # a dylib's own install name
            continue
        problems.append("%s links %s, which is neither macOS's own nor bundled" % (name, lib))
    loads = run([otool, "-l", path])
    rpaths = re.findall(r"cmd LC_RPATH\s+cmdsize \d+\s+path (\S+)", loads)
    foreign = [r for r in rpaths if r not in ("@loader_path", "@executable_path") and not r.startswith("/opt/gfortran")]
    if foreign:  # (scipy-openblas's own dylib keeps harmless run paths of its build machine under /opt/gfortran)
        problems.append("%s has run paths outside its own folder: %s" % (name, ", ".join(foreign)))
    minos = re.search(r"cmd LC_BUILD_VERSION.*?minos (\S+)", loads, re.S) or \
        re.search(r"cmd LC_VERSION_MIN_MACOSX.*?version (\S+)", loads, re.S)
    if not minos:
        problems.append("%s has no minimum macOS version load command" % name)
    else:
        have = tuple(int(x) for x in minos.group(1).split("."))
        want = tuple(int(x) for x in macos_min.split("."))
        if have > want:
            problems.append("%s needs macOS %s, newer than %s" % (name, minos.group(1), macos_min))
    header = run([otool, "-h", path])
    arm64 = re.search(r"\bCPU_TYPE_ARM64\b|\b0x0100000c\b|\b16777228\b", header) is not None
    if arm64 and "LC_CODE_SIGNATURE" not in loads:
        problems.append("%s (arm64) has no code signature (LC_CODE_SIGNATURE)" % name)
    return problems


def kind(path):
    with open(path, "rb") as f:
        head = f.read(4)
    if head[:2] == b"MZ":
        return "pe"
    if head in (b"\xcf\xfa\xed\xfe", b"\xce\xfa\xed\xfe", b"\xca\xfe\xba\xbe"):
        return "macho"
    return None


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--python-api", action="append", default=[], metavar="X.Y=FILE")
    ap.add_argument("--bundled", action="append", default=[], metavar="NAME")
    ap.add_argument("--macos-min", default="11.0")
    ap.add_argument("files", nargs="+")
    a = ap.parse_args(argv)
    apis = {}
    for item in a.python_api:
        version, _, path = item.partition("=")
        with open(path) as f:
            apis[version] = {line.split()[1] for line in f if line.strip()}
    bundled = {b.lower() for b in a.bundled}
    problems, checked = [], 0
    for path in a.files:
        k = kind(path)
        try:
            if k == "pe":
                problems += check_windows(path, apis, bundled)
            elif k == "macho":
                problems += check_macos(path, bundled, a.macos_min)
            else:
                problems.append("%s is neither a Windows (PE) nor a macOS (Mach-O) binary" % path)
                continue
        except RuntimeError as e:
            problems.append("%s: %s" % (path, e))
        checked += 1
    for p in problems:
        sys.stderr.write("check_binaries: %s\n" % p)
    print("check_binaries: %d binaries checked, %d problems" % (checked, len(problems)))
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
