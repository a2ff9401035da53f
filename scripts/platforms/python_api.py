#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""Lists the symbols a CPython include folder declares for extensions: every PyAPI_FUNC(type) name(...) as
"F name" and every PyAPI_DATA(type) name as "D name", one per line, sorted; only the API's own names (Py*, _Py*). The Windows import library of
pythonXY.dll is made from this list (scripts/platforms/python_dev.sh), and check_binaries.py holds a .pyd's
imports from pythonXY.dll to it. Comments and macro definitions are removed first; declarations may span lines.

usage: python_api.py INCLUDE_DIR
"""
import os
import re
import sys

COMMENT = re.compile(r"/\*.*?\*/|//[^\n]*", re.S)
API_NAME = re.compile(r"^_?Py")  # the C API's own names
DEFINE = re.compile(r"^[ \t]*#[ \t]*define\b(?:[^\n]*\\\n)*[^\n]*", re.M)  # macro definitions, continued lines too
# PyAPI_FUNC(type) name   /   PyAPI_DATA(type) name  ; the type may hold one level of parentheses.
DECL = re.compile(r"\bPyAPI_(FUNC|DATA)\s*\(((?:[^()]|\([^()]*\))*)\)\s*(\w+)")


def declared(include_dir):
    out = {}
    for folder, _dirs, files in os.walk(include_dir):
        for name in files:
            if not name.endswith(".h"):
                continue
            with open(os.path.join(folder, name), encoding="utf-8", errors="replace") as f:
                text = DEFINE.sub(" ", COMMENT.sub(" ", f.read()))
            for kind, _type, symbol in DECL.findall(text):
                if not API_NAME.match(symbol):
                    continue  # e.g. the pthread stubs of WASI builds: declared, never in pythonXY.dll
                out[symbol] = "F" if kind == "FUNC" else "D"
    return out


def main(argv):
    if len(argv) != 2 or not os.path.isdir(argv[1]):
        sys.stderr.write("usage: python_api.py INCLUDE_DIR\n")
        return 2
    symbols = declared(argv[1])
    if len(symbols) < 500:
        sys.stderr.write("python_api: only %d declarations in %s: not a CPython include folder?\n"
                         % (len(symbols), argv[1]))
        return 1
    for name in sorted(symbols):
        print(symbols[name], name)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
