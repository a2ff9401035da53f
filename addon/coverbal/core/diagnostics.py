# SPDX-License-Identifier: GPL-3.0-or-later
"""What a bug report needs, gathered in one text: the add-on's and the native module's versions and where they were
loaded from, Blender's version and build, the system, the scene's links, and the last internal error the add-on
logged (its traceback). bpy-free: the Blender layer passes in what only Blender knows.

The project has no public tracker yet, so the report is not sent anywhere: the add-on's preferences copy it to the
clipboard and save it as a file, for the artist to attach to a message to whoever supports their Coverbal.
"""
import os
import platform
import sys

from . import native, version

LOG_ENTRY_MARK = "---- "  # how report_internal_error starts each entry of its log
MAX_LOG_CHARS = 6000      # the last entry, at most this long (its end: where the error was raised)


def last_log_entry(path):
    """The last entry of the add-on's internal-error log at `path`, or '' if it has none (or cannot be read)."""
    try:
        with open(path, encoding="utf-8", errors="replace") as fh:
            text = fh.read()
    except OSError:
        return ""
    start = text.rfind("\n" + LOG_ENTRY_MARK)
    entry = text[start + 1:] if start >= 0 else text if text.startswith(LOG_ENTRY_MARK) else ""
    entry = entry.rstrip("\n")
    if len(entry) > MAX_LOG_CHARS:
        entry = "[... %d characters left out ...]\n" % (len(entry) - MAX_LOG_CHARS) + entry[-MAX_LOG_CHARS:]
    return entry


def report_text(blender, links=(), error_log=None):
    """The report as text.

    blender: (version string, build hash, build date) of the running Blender;
    links: for each speech link, a one-line description (character, strip, model, status);
    error_log: the path of the internal-error log (its last entry is included)."""
    ok, reason = native.available()
    if ok:
        module = native.load()
        native_line = "%s (%s)" % (getattr(module, "__version__", "?"), getattr(module, "__file__", "?"))
    else:
        native_line = "not loaded: " + reason
    lines = [
        "Coverbal bug report",
        "Coverbal: %s (%s)" % (version.version_text(), os.path.dirname(os.path.dirname(os.path.abspath(__file__)))),
        "Native module: " + native_line,
        "Blender: %s, build %s of %s" % tuple(blender),
        "Python: %s (%s)" % (platform.python_version(), sys.executable),
        "System: %s, %s" % (platform.platform(), platform.machine()),
        "Speech links: %d" % len(links),
    ]
    lines += ["  " + link for link in links]
    entry = last_log_entry(error_log) if error_log else ""
    lines.append("Last internal error: " + ("(none logged in %s)" % error_log if not entry else error_log))
    if entry:
        lines.append(entry)
    return "\n".join(lines) + "\n"
