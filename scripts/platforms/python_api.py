#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""Lists the symbols a CPython include folder declares for extensions: every PyAPI_FUNC(type) name(...) as
"F name" and every PyAPI_DATA(type) name as "D name", one per line, sorted; only the API's own names (Py*, _Py*). The Windows import library of
pythonXY.dll is made from this list (scripts/platforms/python_dev.sh), and check_binaries.py holds a .pyd's
imports from pythonXY.dll to it. Comments and macro definitions are removed first; declarations may span lines.

With --preprocessed FILE (the output of the target compiler's -E on `#include <Python.h>`), only the symbols
that survive that platform's preprocessing count: a declaration inside `#ifdef HAVE_FORK`, `Py_REF_DEBUG` and the
like is in the headers but not in that platform's pythonXY.dll. In the preprocessed text every one of them is
marked dllimport (Py_IMPORTED_SYMBOL), which is what is looked for.

usage: python_api.py INCLUDE_DIR [--preprocessed FILE]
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


# In preprocessed text: __attribute__((dllimport)) (or __declspec(dllimport)), then a declaration up to its first
# '(' (a function) or ';' / '[' / '=' (data); the symbol is the last identifier before that.
IMPORTED = re.compile(r"(?:__attribute__\s*\(\(\s*dllimport\s*\)\)|__declspec\s*\(\s*dllimport\s*\))([^;(\[=]*)")


def imported(preprocessed_path):
    with open(preprocessed_path, encoding="utf-8", errors="replace") as f:
        text = re.sub(r"^#.*$", " ", f.read(), flags=re.M)  # line markers
    names = set()
    for decl in IMPORTED.findall(text):
        words = re.findall(r"[A-Za-z_]\w*", decl)
        if words:
            names.add(words[-1])
    return names


def main(argv):
    args = argv[1:]
    preprocessed = None
    if len(args) == 3 and args[1] == "--preprocessed":
        preprocessed = args[2]
        args = args[:1]
    if len(args) != 1 or not os.path.isdir(args[0]):
        sys.stderr.write("usage: python_api.py INCLUDE_DIR [--preprocessed FILE]\n")
        return 2
    symbols = declared(args[0])
    if preprocessed:
        kept = imported(preprocessed)
        if len(kept) < 500:
            sys.stderr.write("python_api: only %d dllimport declarations in %s\n" % (len(kept), preprocessed))
            return 1
        symbols = {name: kind for name, kind in symbols.items() if name in kept}
    if len(symbols) < 500:
        sys.stderr.write("python_api: only %d declarations in %s: not a CPython include folder?\n"
                         % (len(symbols), args[0]))
        return 1
    for name in sorted(symbols):
        print(symbols[name], name)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
