# SPDX-License-Identifier: GPL-3.0-or-later
"""Coverbal: speech-driven coverbal gesture animation for armatures (after Chiu & Marsella, AAMAS 2014).

Installs as a legacy add-on (bl_info, Blender 3.4+) and as an extension (blender_manifest.toml, 4.2+).
All imports are relative so the package works under either name (``coverbal`` or ``bl_ext.*.coverbal``).
"""
bl_info = {
    "name": "Coverbal",
    "author": "Coverbal contributors",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "3D Viewport / Video Sequencer > Sidebar > Coverbal",
    "description": "Bake speech-driven hand and arm gestures (and BVH takes) onto any armature",
    "category": "Animation",
    "support": "COMMUNITY",
}

import sys as _sys

# Installing a newer Coverbal over an enabled one and enabling it again makes Blender reload this file only
# (addon_utils.enable reloads a package whose file changed); forget the old version's submodules so that
# register() imports the new ones instead of running the old code.
for _name in [_n for _n in _sys.modules if _n.startswith(__name__ + ".")]:
    del _sys.modules[_name]



def _modules():
    # Imported here, not at module level, so ``coverbal.core`` stays importable without bpy (tests, tools).
    from .blender import operators, panels, preferences, properties, upkeep
    return (properties, operators, panels, preferences, upkeep)


def register():
    for m in _modules():
        m.register()


def unregister():
    for m in reversed(_modules()):
        m.unregister()
