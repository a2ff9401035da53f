#!/usr/bin/env bash
# What building the _coverbal module for Python X.Y on another platform needs, without that platform's Python:
# its C headers, and on Windows an import library for pythonXY.dll. Into BUILD_DIR/platforms/python/PLATFORM/X.Y:
#   include/          Python's headers: Debian's libpythonX.Y-dev (scripts/python_headers.sh, the release that
#                     ships X.Y) with the pyconfig.h of the platform:
#                       windows-x64  PC/pyconfig.h of Debian's pythonX.Y source package (CPython's own Windows
#                                    configuration; the 3.13 template's free-threading switch left off)
#                       macos-*      Debian's x86_64/aarch64 Linux pyconfig.h. macOS is LP64 like Linux: the
#                                    sizes and the object layout the headers give an extension are the same; the
#                                    HAVE_* feature macros that differ are read only inside CPython itself.
#   api.txt           (windows-x64) every function and data symbol the headers declare (PyAPI_FUNC, PyAPI_DATA)
#                     and Windows' preprocessing keeps (scripts/platforms/python_api.py): "F name" or "D name";
#                     the check of scripts/platforms/check_binaries.py reads it
#   libpythonXY.dll.a (windows-x64) import library of those symbols for pythonXY.dll (zig dlltool)
# macOS modules need no library: they link with -undefined dynamic_lookup and bind to the Python that loads them.
#   scripts/platforms/python_dev.sh PLATFORM X.Y [BUILD_DIR]     (default build dir: build); prints the folder
# SPDX-License-Identifier: GPL-3.0-or-later
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
platform="${1:?usage: python_dev.sh PLATFORM X.Y [BUILD_DIR]}"
version="${2:?usage: python_dev.sh PLATFORM X.Y [BUILD_DIR]}"
build="${3:-$root/build}"
build="$(mkdir -p "$build" && cd "$build" && pwd)"
die() { echo "python_dev: $*" >&2; exit 1; }
case "$platform" in windows-x64|macos-arm64|macos-x64) ;; *) die "unknown platform '$platform'" ;; esac
case "$version" in
  3.11) suite=bookworm ;;
  3.13) suite=trixie ;;
  *) die "no Debian release known to ship Python $version" ;;
esac
top="$build/platforms"
dest="$top/python/$platform/$version"
if [[ -f "$dest/.complete" ]]; then echo "$dest"; exit 0; fi
mkdir -p "$top"
# Debian's headers of X.Y (shared by the platforms).
headers="$("$root/scripts/python_headers.sh" "$version" "$top")" || die "scripts/python_headers.sh $version failed"
inc="$headers/usr/include/python$version"
[[ -f "$inc/Python.h" ]] || die "no Python.h in $inc"
rm -rf "$dest"
mkdir -p "$dest"
cp -r "$inc" "$dest/include"
rm -f "$dest/include/pyconfig.h"  # Debian's is a dispatcher to <multiarch/pythonX.Y/pyconfig.h>

case "$platform" in
  macos-*)
    multiarch="x86_64-linux-gnu"
    [[ -f "$headers/usr/include/$multiarch/python$version/pyconfig.h" ]] ||
      die "no $multiarch pyconfig.h in $headers (libpython$version-dev of this machine's architecture)"
    cp "$headers/usr/include/$multiarch/python$version/pyconfig.h" "$dest/include/pyconfig.h"
    ;;
  windows-x64)
    # PC/pyconfig.h from the source package (fetched once per version, private apt state, no system change).
    src="$top/sources/python$version"
    if [[ ! -f "$src/PC/.coverbal-fetched" ]]; then
      mirror="$("$root/scripts/python_headers.sh" --mirror)" || die "no Debian mirror found"
      keyring=/usr/share/keyrings/debian-archive-keyring.gpg
      state="$top/apt-src-$suite"
      mkdir -p "$state/lists/partial" "$state/cache/archives/partial"
      echo "deb-src [signed-by=$keyring] $mirror $suite main" > "$state/sources.list"
      opts=(-o "Dir::Etc::SourceList=$state/sources.list" -o "Dir::Etc::SourceParts=/nonexistent"
            -o "Dir::State::Lists=$state/lists" -o "Dir::Cache=$state/cache" -o "Dir::State::Status=/dev/null"
            -o "Debug::NoLocking=1" -o "APT::Sandbox::User=$(id -un)")
      apt-get "${opts[@]}" -qq update >&2 || die "apt-get update of the private $suite source index failed"
      dl="$top/sources/python$version.download"
      rm -rf "$dl" && mkdir -p "$dl"
      (cd "$dl" && apt-get "${opts[@]}" -qq source --download-only "python$version" >&2) ||
        die "apt-get source python$version ($suite) failed"
      orig=("$dl"/python"$version"_*.orig.tar.*)
      [[ -f "${orig[0]}" ]] || die "no upstream tarball of python$version in $dl"
      mkdir -p "$src/PC"
      # Only the Windows configuration and the licence are needed from the 20 MB tarball.
      tar -xf "${orig[0]}" -C "$src" --strip-components=1 --wildcards '*/PC/pyconfig.h*' '*/LICENSE' ||
        die "cannot extract PC/pyconfig.h from ${orig[0]}"
      touch "$src/PC/.coverbal-fetched"
      rm -rf "$dl"
    fi
    if [[ -f "$src/PC/pyconfig.h" ]]; then
      cp "$src/PC/pyconfig.h" "$dest/include/pyconfig.h"
    elif [[ -f "$src/PC/pyconfig.h.in" ]]; then
      # 3.13: the build substitutes the free-threading switch; the default (GIL) build leaves it undefined.
      sed 's|^\(#define Py_GIL_DISABLED\)|/* \1 */|; s|@[A-Z_]*@||g' "$src/PC/pyconfig.h.in" > "$dest/include/pyconfig.h"
    else
      die "no PC/pyconfig.h(.in) in $src"
    fi
    cp "$src/LICENSE" "$dest/LICENSE"
    # The declared API as Windows' preprocessing leaves it (no HAVE_FORK, no debug-build counters, ...), and the
    # import library of it.
    bin="$("$here/toolchain.sh" "$build")"
    # Python.h, then every public header it does not include itself (frameobject.h, marshal.h, structmember.h...).
    { echo '#include <Python.h>'
      for h in "$dest"/include/*.h; do
        case "$(basename "$h")" in py_curses.h) ;; *) echo "#include <$(basename "$h")>" ;; esac  # curses: not on Windows
      done; } > "$dest/probe.c"
    "$bin/windows-x64-cc" -E -I "$dest/include" "$dest/probe.c" > "$dest/preprocessed.i" ||
      die "preprocessing Python.h for Windows failed"
    /usr/bin/python3 "$here/python_api.py" "$dest/include" --preprocessed "$dest/preprocessed.i" > "$dest/api.txt" ||
      die "listing the API of $dest/include failed"
    rm -f "$dest/probe.c" "$dest/preprocessed.i"
    nodot="${version/./}"
    {
      echo "LIBRARY python$nodot.dll"
      echo "EXPORTS"
      awk '$1 == "F" {print "  " $2} $1 == "D" {print "  " $2 " DATA"}' "$dest/api.txt"
    } > "$dest/python$nodot.def"
    "$bin/windows-x64-dlltool" -m i386:x86-64 -d "$dest/python$nodot.def" -l "$dest/libpython$nodot.dll.a" ||
      die "zig dlltool could not make the import library of python$nodot.dll"
    ;;
esac
touch "$dest/.complete"
echo "$dest"
