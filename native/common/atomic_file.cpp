// SPDX-License-Identifier: GPL-3.0-or-later
#include "common/atomic_file.h"

#if defined(_WIN32)
#include <windows.h>
#else
#include <fcntl.h>
#include <unistd.h>
#endif

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <random>
#include <sstream>
#include <system_error>

#include "common/error.h"
#include "common/path.h"

namespace coverbal {

// Write to a temporary file beside the target (same folder, so same file system), flush it to disk, then
// rename it over the target: readers see the old file or the new one, never a part.
#if defined(_WIN32)
namespace {
std::string windows_error(DWORD code) { return std::system_category().message(static_cast<int>(code)); }
}  // namespace

void write_file_atomically(const std::string& path, std::string_view contents) {
  std::random_device rd;
  const std::string tmp = path + ".tmp-" + std::to_string(::GetCurrentProcessId()) + "-" + std::to_string(rd());
  const std::wstring wtmp = path_from_utf8(tmp).wstring();
  const std::wstring wpath = path_from_utf8(path).wstring();
  HANDLE h = ::CreateFileW(wtmp.c_str(), GENERIC_WRITE, 0, nullptr, CREATE_NEW, FILE_ATTRIBUTE_NORMAL, nullptr);
  if (h == INVALID_HANDLE_VALUE) throw InputError(path, "cannot create file: " + windows_error(::GetLastError()));
  size_t done = 0;
  while (done < contents.size()) {
    const DWORD chunk = static_cast<DWORD>(std::min<size_t>(contents.size() - done, 1u << 30));
    DWORD n = 0;
    if (!::WriteFile(h, contents.data() + done, chunk, &n, nullptr)) {
      const DWORD err = ::GetLastError();
      ::CloseHandle(h);
      ::DeleteFileW(wtmp.c_str());
      throw InputError(path, "write failed: " + windows_error(err));
    }
    done += n;
  }
  if (!::FlushFileBuffers(h)) {
    const DWORD err = ::GetLastError();
    ::CloseHandle(h);
    ::DeleteFileW(wtmp.c_str());
    throw InputError(path, "write failed: " + windows_error(err));
  }
  ::CloseHandle(h);
  // MOVEFILE_REPLACE_EXISTING: std::rename does not replace an existing file on Windows. A virus scanner or an
  // indexer may hold either file for a moment after it is closed (sharing violation, access denied): retried
  // for about a second before giving up.
  BOOL moved = FALSE;
  DWORD err = 0;
  for (int attempt = 0; attempt < 20; ++attempt) {
    moved = ::MoveFileExW(wtmp.c_str(), wpath.c_str(), MOVEFILE_REPLACE_EXISTING | MOVEFILE_WRITE_THROUGH);
    if (moved) break;
    err = ::GetLastError();
    if (err != ERROR_ACCESS_DENIED && err != ERROR_SHARING_VIOLATION && err != ERROR_LOCK_VIOLATION) break;
    ::Sleep(50);
  }
  if (!moved) {
    ::DeleteFileW(wtmp.c_str());
    throw InputError(path, "cannot replace file: " + windows_error(err));
  }
}
#else
void write_file_atomically(const std::string& path, std::string_view contents) {
  std::random_device rd;
  const std::string tmp = path + ".tmp-" + std::to_string(::getpid()) + "-" + std::to_string(rd());
  int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd < 0) throw InputError(path, std::string("cannot create file: ") + std::strerror(errno));
  size_t done = 0;
  while (done < contents.size()) {
    ssize_t n = ::write(fd, contents.data() + done, contents.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      const int err = errno;
      ::close(fd);
      ::unlink(tmp.c_str());
      throw InputError(path, std::string("write failed: ") + std::strerror(err));
    }
    done += static_cast<size_t>(n);
  }
  if (::fsync(fd) != 0 || ::close(fd) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    throw InputError(path, std::string("write failed: ") + std::strerror(err));
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    throw InputError(path, std::string("cannot replace file: ") + std::strerror(err));
  }
}
#endif

std::string read_file(const std::string& path) {
  std::ifstream in(path_from_utf8(path), std::ios::binary);
  if (!in) throw InputError(path, std::string("cannot open file: ") + std::strerror(errno));
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw InputError(path, "read failed");
  return ss.str();
}

}  // namespace coverbal
