# SPDX-License-Identifier: GPL-3.0-or-later
"""The add-on's entry in Preferences > Add-ons: its version and native module, the documentation that ships with
it, and a bug report (versions, system, the scene's links, the last internal error) copied to the clipboard and
saved as a file.

The project has no public website or tracker yet, so bl_info and the extension manifest name no URL; the
documentation opens from the add-on's own folder (docs/, packed by scripts/build_addon.sh and
build_extensions.py; from a source tree, the tree's docs/)."""
import os
import tempfile

import bpy

from ..core import diagnostics, native, version
from . import jobs, links

ADDON_ID = __package__.rsplit(".", 1)[0]  # 'coverbal', or 'bl_ext.<repository>.coverbal' as an extension
PACKAGE_DIR = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DOCS_NAME = "addon.md"
REPORT_NAME = "coverbal-bug-report.txt"


def docs_path():
    """The add-on's documentation: the copy packed in the add-on, else the source tree's; None if neither exists."""
    for folder in (os.path.join(PACKAGE_DIR, "docs"), os.path.join(os.path.dirname(os.path.dirname(PACKAGE_DIR)),
                                                                   "docs")):
        path = os.path.join(folder, DOCS_NAME)
        if os.path.isfile(path):
            return path
    return None


def report_path():
    """Where the bug report is saved: beside the internal-error log (the system's temporary folder)."""
    return os.path.join(os.path.dirname(jobs.error_log_path()), REPORT_NAME)


def _link_lines(scene):
    out = []
    for link in scene.coverbal.links:
        _, status = links.status(scene, link)
        out.append("%s <- %s, model %s: %s" % (link.armature.name if link.armature else "(no rig)",
                                              link.strip or "(no strip)", link.model_path or "demo (bundled)", status))
    return out


class COVERBAL_OT_open_docs(bpy.types.Operator):
    """Open Coverbal's documentation, which ships with the add-on"""
    bl_idname = "coverbal.open_docs"
    bl_label = "Documentation"

    def execute(self, context):
        path = docs_path()
        if path is None:
            self.report({'ERROR'}, "Coverbal: no documentation found in %s" % os.path.join(PACKAGE_DIR, "docs"))
            return {'CANCELLED'}
        bpy.ops.wm.path_open(filepath=path)
        return {'FINISHED'}


class COVERBAL_OT_bug_report(bpy.types.Operator):
    """Copy a bug report to the clipboard and save it as a file: versions, system, this scene's links and the
    last internal error, for a message to whoever supports your Coverbal"""
    bl_idname = "coverbal.bug_report"
    bl_label = "Copy Bug Report"

    def execute(self, context):
        text = diagnostics.report_text((bpy.app.version_string, bpy.app.build_hash.decode(errors="replace"),
                                        bpy.app.build_date.decode(errors="replace")),
                                       _link_lines(context.scene), jobs.error_log_path())
        context.window_manager.clipboard = text
        path = report_path()
        try:
            # A fresh file beside it, then renamed over it: never a half-written report, never another user's file.
            fd, tmp = tempfile.mkstemp(prefix=REPORT_NAME + ".", dir=os.path.dirname(path))
            try:
                with os.fdopen(fd, "w", encoding="utf-8") as fh:
                    fh.write(text)
                os.replace(tmp, path)
            except BaseException:
                os.unlink(tmp)
                raise
        except OSError as e:
            self.report({'WARNING'}, "Coverbal: bug report copied to the clipboard; it could not be saved to %s: %s"
                        % (path, e))
            return {'FINISHED'}
        self.report({'INFO'}, "Coverbal: bug report copied to the clipboard and saved to %s" % path)
        return {'FINISHED'}


class COVERBAL_AP_preferences(bpy.types.AddonPreferences):
    bl_idname = ADDON_ID

    def draw(self, context):
        layout = self.layout
        ok, reason = native.available()
        col = layout.column(align=True)
        col.label(text="Coverbal %s" % version.version_text(), icon='ARMATURE_DATA')
        col.label(text="Native module: loaded" if ok else "Native module: " + reason, icon='NONE' if ok else 'ERROR')
        row = layout.row()
        row.operator("coverbal.open_docs", icon='HELP')
        row.operator("coverbal.bug_report", icon='COPYDOWN')


CLASSES = (COVERBAL_OT_open_docs, COVERBAL_OT_bug_report, COVERBAL_AP_preferences)

register, unregister = bpy.utils.register_classes_factory(CLASSES)  # in order, and in reverse order
