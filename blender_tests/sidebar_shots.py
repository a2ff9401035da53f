# SPDX-License-Identifier: GPL-3.0-or-later
"""Which texts a windowed Blender really cut short in a sidebar, found from two pictures of it.

Blender shortens a text that does not fit its widget with an ellipsis (U+2026), in the middle of labels and at
the end of buttons and fields. Rendering the same sidebar twice, once with the UI font as it is and once with a
copy whose ellipsis glyph is blank (same advance, no ink), leaves exactly one difference between the two
pictures: the ellipses Blender drew. So the measure is the widgets' real widths, margins, icons, split columns
and list rows at the region's real width and UI scale, and it names no text: it finds where one was cut.

make_probe_fonts() runs anywhere fontTools is (Debian: python3-fonttools, python3-brotli for woff2); the rest
needs a windowed Blender (RegionCapture reads the sidebar's framebuffer) and numpy.
"""
import os

ELLIPSIS = 0x2026
UI_FONTS = ("Inter.woff2", "DejaVuSans.woff2")  # Blender 4.0+ draws its UI in Inter, 2.93-3.6 in DejaVu Sans


def ui_font_path(fonts_dir):
    for name in UI_FONTS:
        path = os.path.join(fonts_dir, name)
        if os.path.isfile(path):
            return path
    raise FileNotFoundError("no UI font (%s) in %s" % (" or ".join(UI_FONTS), fonts_dir))


def make_probe_fonts(source, folder):
    """(plain, blank): the UI font `source` saved as TrueType, once unchanged and once with an empty ellipsis."""
    from fontTools.pens.ttGlyphPen import TTGlyphPen
    from fontTools.ttLib import TTFont
    plain, blank = os.path.join(folder, "ui_plain.ttf"), os.path.join(folder, "ui_blank_ellipsis.ttf")
    font = TTFont(source)
    font.flavor = None
    font.save(plain)
    font = TTFont(source)
    font.flavor = None
    glyph = font.getBestCmap().get(ELLIPSIS)
    if glyph is None or "glyf" not in font:
        raise ValueError("%s: no TrueType ellipsis glyph to blank" % source)
    font["glyf"][glyph] = TTGlyphPen(None).glyph()
    if "gvar" in font:  # a variable font: the blank glyph has no points to vary
        font["gvar"].variations[glyph] = []
    font.save(blank)
    return plain, blank


class RegionCapture:
    """The picture a sidebar (the UI region of a 3D viewport or a sequencer) drew, read from its own framebuffer
    at the end of its draw (a POST_PIXEL handler): the region alone, as Blender drew it, on 3.4 as on 4.x (where
    screen.screenshot_area gives a black picture under Xvfb)."""
    SPACES = {'VIEW_3D': "SpaceView3D", 'SEQUENCE_EDITOR': "SpaceSequenceEditor"}

    def __init__(self, bpy):
        self.bpy = bpy
        self.wanted = set()
        self.pictures = {}
        self.handles = []
        for kind, space in self.SPACES.items():
            cls = getattr(bpy.types, space)
            self.handles.append((cls, cls.draw_handler_add(self._grab, (kind,), 'UI', 'POST_PIXEL')))

    def _grab(self, kind):
        if kind not in self.wanted:
            return
        import gpu
        import numpy as np
        region = self.bpy.context.region
        w, h = region.width, region.height
        buf = gpu.state.active_framebuffer_get().read_color(0, 0, w, h, 4, 0, 'FLOAT')
        buf.dimensions = w * h * 4
        self.pictures[kind] = np.array(buf, dtype=np.float32).reshape(h, w, 4)[::-1].copy()  # rows from the top
        self.wanted.discard(kind)

    def request(self, kind):
        """The next draw of a `kind` sidebar is kept (take() returns it)."""
        self.pictures.pop(kind, None)
        self.wanted.add(kind)

    def take(self, kind):
        """[rows from the top][x][RGBA] floats of the draw asked for by request(); KeyError if none happened."""
        return self.pictures.pop(kind)

    def remove(self):
        for cls, handle in self.handles:
            cls.draw_handler_remove(handle, 'UI')
        self.handles = []


def ellipses(plain, blank, tolerance=1.5 / 255):
    """Where the two pictures differ, as boxes (top, bottom, left, right) in pixels from the region's top left:
    one box per run of rows that differ, i.e. per line of the sidebar with at least one cut text."""
    import numpy as np
    if plain.shape != blank.shape:
        raise ValueError("the two screenshots differ in size: %s and %s" % (plain.shape, blank.shape))
    diff = np.abs(plain[..., :3] - blank[..., :3]).max(axis=2) > tolerance
    rows = np.nonzero(diff.any(axis=1))[0]
    boxes = []
    for y in rows:
        if boxes and y <= boxes[-1][1] + 2:  # an ellipsis is a few pixels tall: rows 2 apart are one line
            boxes[-1][1] = int(y)
        else:
            boxes.append([int(y), int(y)])
    out = []
    for top, bottom in boxes:
        cols = np.nonzero(diff[top:bottom + 1].any(axis=0))[0]
        out.append((top, bottom, int(cols.min()), int(cols.max())))
    return out


def empty_bottom_rows(pixels, rows=24, edge=6):
    """True if each column of the `rows` rows above the region's bottom edge (its last `edge` rows: the area's
    border) is one flat colour (the panel background, the tab strip's): its content ended above them instead of
    running past the bottom."""
    import numpy as np
    bottom = pixels[-rows - edge:-edge, :, :3]
    return bool(np.abs(bottom - bottom[:1]).max() < 1.5 / 255)


def content_rows(pixels, edge=6, margin=8):
    """How many rows from the top hold the region's content: up to the last row that differs from the flat
    background above the bottom edge, plus `margin`."""
    import numpy as np
    background = pixels[-edge - 1, :, :3]
    differs = np.nonzero(np.abs(pixels[:-edge, :, :3] - background).max(axis=(1, 2)) > 1.5 / 255)[0]
    return min(int(differs[-1]) + 1 + margin, pixels.shape[0]) if len(differs) else 0


def save_png(bpy, pixels, path, marks=()):
    """Writes `pixels` ([rows from the top][x][RGBA]) as a PNG, cut below the content; each box of `marks`
    outlined in red."""
    import numpy as np
    px = pixels[:max(content_rows(pixels), max((m[1] + 4 for m in marks), default=0))].copy()
    for top, bottom, left, right in marks:
        t, b, l, r = max(top - 3, 0), min(bottom + 3, px.shape[0] - 1), max(left - 3, 0), min(right + 3, px.shape[1] - 1)
        px[t, l:r + 1] = px[b, l:r + 1] = (1, 0, 0, 1)
        px[t:b + 1, l] = px[t:b + 1, r] = (1, 0, 0, 1)
    h, w = px.shape[:2]
    image = bpy.data.images.new(os.path.basename(path), w, h, alpha=True)
    try:
        image.pixels.foreach_set(np.ascontiguousarray(px[::-1]).ravel())
        image.filepath_raw = path
        image.file_format = 'PNG'
        image.save()
    finally:
        bpy.data.images.remove(image)
