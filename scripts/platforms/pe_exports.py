#!/usr/bin/env python3
"""Reads a Windows DLL (PE32 or PE32+) with no tool but Python's standard library.

    pe_exports.py def DLL [LIBRARY_NAME]   prints a module-definition (.def) file of the DLL's named exports,
                                           symbols outside executable sections marked DATA; zig dlltool turns it
                                           into a MinGW import library (scripts/platforms/deps.sh)
    pe_exports.py imports DLL              prints the DLLs it imports, one a line

SPDX-License-Identifier: GPL-3.0-or-later
"""
import os
import struct
import sys

IMAGE_SCN_MEM_EXECUTE = 0x20000000


class PE:
    def __init__(self, path):
        with open(path, "rb") as f:
            self.data = f.read()
        d = self.data
        if d[:2] != b"MZ":
            raise ValueError(f"{path}: not a PE file (no MZ header)")
        pe = struct.unpack_from("<I", d, 0x3C)[0]
        if d[pe:pe + 4] != b"PE\0\0":
            raise ValueError(f"{path}: not a PE file (no PE signature)")
        coff = pe + 4
        nsections, = struct.unpack_from("<H", d, coff + 2)
        opt_size, = struct.unpack_from("<H", d, coff + 16)
        opt = coff + 20
        magic, = struct.unpack_from("<H", d, opt)
        if magic == 0x20B:  # PE32+
            ndirs_at, dirs_at = opt + 108, opt + 112
        elif magic == 0x10B:  # PE32
            ndirs_at, dirs_at = opt + 92, opt + 96
        else:
            raise ValueError(f"{path}: unknown optional header magic {magic:#x}")
        ndirs, = struct.unpack_from("<I", d, ndirs_at)
        self.dirs = [struct.unpack_from("<II", d, dirs_at + 8 * i) for i in range(ndirs)]
        self.sections = []
        at = opt + opt_size
        for i in range(nsections):
            _, vsize, va, rawsize, rawptr = struct.unpack_from("<8sIIII", d, at + 40 * i)
            flags, = struct.unpack_from("<I", d, at + 40 * i + 36)
            self.sections.append((va, max(vsize, rawsize), rawptr, flags))

    def section(self, rva):
        for va, size, rawptr, flags in self.sections:
            if va <= rva < va + size:
                return va, rawptr, flags
        raise ValueError(f"RVA {rva:#x} lies in no section")

    def offset(self, rva):
        va, rawptr, _ = self.section(rva)
        return rva - va + rawptr

    def cstring(self, rva):
        at = self.offset(rva)
        return self.data[at:self.data.index(b"\0", at)].decode("ascii")

    def exports(self):
        """(name, is_data) for each named export."""
        if not self.dirs or self.dirs[0][0] == 0:
            return []
        exp_rva, exp_size = self.dirs[0]
        at = self.offset(exp_rva)
        _, _, _, _, _, _, nfuncs, nnames, funcs, names, ordinals = struct.unpack_from("<IIHHIIIIIII", self.data, at)
        out = []
        for i in range(nnames):
            name = self.cstring(struct.unpack_from("<I", self.data, self.offset(names) + 4 * i)[0])
            ordinal, = struct.unpack_from("<H", self.data, self.offset(ordinals) + 2 * i)
            rva, = struct.unpack_from("<I", self.data, self.offset(funcs) + 4 * ordinal)
            forwarded = exp_rva <= rva < exp_rva + exp_size
            is_data = not forwarded and not (self.section(rva)[2] & IMAGE_SCN_MEM_EXECUTE)
            out.append((name, is_data))
        return out

    def imports(self):
        if len(self.dirs) < 2 or self.dirs[1][0] == 0:
            return []
        at = self.offset(self.dirs[1][0])
        out = []
        while True:
            lookup, _, _, name, thunks = struct.unpack_from("<IIIII", self.data, at)
            if not (lookup or name or thunks):
                return out
            out.append(self.cstring(name))
            at += 20


def main(argv):
    if len(argv) < 3 or argv[1] not in ("def", "imports"):
        print(__doc__.strip().split("\n\n")[1], file=sys.stderr)
        return 2
    try:
        pe = PE(argv[2])
        if argv[1] == "def":
            print(f"LIBRARY {argv[3] if len(argv) > 3 else os.path.basename(argv[2])}")
            print("EXPORTS")
            for name, is_data in pe.exports():
                print(f"  {name} DATA" if is_data else f"  {name}")
        else:
            for name in pe.imports():
                print(name)
    except (OSError, ValueError, struct.error) as e:
        print(f"pe_exports: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
