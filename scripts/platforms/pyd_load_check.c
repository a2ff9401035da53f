/* SPDX-License-Identifier: GPL-3.0-or-later
 * Loads a Python extension module (.pyd) the way CPython on Windows does (LoadLibraryExW with the module's own
 * folder searched for its DLLs) and looks up its PyInit_ function, without running it. Used under Wine with a
 * stub pythonXY.dll (scripts/tests/test_platforms.py): a DLL or symbol the module imports that is missing
 * makes the load fail. Exit 0 and "loaded NAME" on success; 1 and the Windows error otherwise.
 *   pyd_load_check.exe MODULE.pyd PyInit_NAME
 */
#include <windows.h>
#include <stdio.h>

int wmain(int argc, wchar_t** argv) {
  if (argc != 3) {
    fwprintf(stderr, L"usage: pyd_load_check MODULE.pyd PyInit_NAME\n");
    return 2;
  }
  HMODULE m = LoadLibraryExW(argv[1], NULL, LOAD_LIBRARY_SEARCH_DEFAULT_DIRS | LOAD_LIBRARY_SEARCH_DLL_LOAD_DIR);
  if (!m) {
    fwprintf(stderr, L"cannot load %ls: Windows error %lu\n", argv[1], (unsigned long)GetLastError());
    return 1;
  }
  char name[256];
  WideCharToMultiByte(CP_UTF8, 0, argv[2], -1, name, sizeof name, NULL, NULL);
  if (!GetProcAddress(m, name)) {
    fwprintf(stderr, L"%ls has no %ls\n", argv[1], argv[2]);
    return 1;
  }
  wprintf(L"loaded %ls\n", argv[1]);
  return 0;
}
