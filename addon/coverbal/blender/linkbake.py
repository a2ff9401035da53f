# SPDX-License-Identifier: GPL-3.0-or-later
"""The steps of baking a speech link, without operators: the generation request of a link, its plan (audio checked,
edited track read), the generated motion applied as an action, and Bake All's steps over many links. Used by
the link operators (ops_links.py) and by batch baking (batch.py: coverbal bake runs them in each file)."""
import re
import time


import bpy

from ..core import models, native, pipeline, retarget, timing
from . import annotations, audio, bake, compat, links
from ..core.jobs import JobCancelled
from .ops_common import USER_ERRORS, report_warnings

def strip_request(scene, link):
    """GenerationRequest for a link (its model path resolved: the demo model when empty), or raises a USER_ERRORS
    exception saying what is wrong. Brings the link's stored strip identity and name up to date."""
    if link.armature is None:
        raise bake.BakeError("link has no armature")
    if link.armature.type != 'ARMATURE':
        raise bake.BakeError("'%s' is not an armature" % link.armature.name)
    strip = links.sync(scene, link)
    if strip is None:
        raise pipeline.SourceError("sound strip '%s' not found in scene '%s'" % (link.strip, scene.name))
    problem = links.sound_problem(strip)
    if problem:
        raise pipeline.SourceError("strip '%s': %s" % (strip.name, problem))
    muted = _muted(scene, strip)
    if muted is not None:
        raise pipeline.SourceError("strip '%s' is muted%s: unmute it to bake its speech" % (strip.name, muted))
    path = links.sound_path(strip)
    check_audio_readable(path)
    t = timing.StripTiming(float(strip.frame_start), int(strip.frame_final_start), int(strip.frame_final_end),
                           timing.scene_fps(scene.render.fps, scene.render.fps_base),
                           compat.strip_sound_offset(strip))
    model = models.resolve_model_path(bpy.path.abspath(link.model_path) if link.model_path else "")
    return pipeline.GenerationRequest(strip.name, path, t, model, seed=int(link.seed),
                                      beat_timing=bool(link.beat_timing), gesture_amount=float(link.gesture_amount))


def _muted(scene, strip):
    """None if the strip plays, else '' (the strip is muted) or ' (its channel N is muted)': a muted strip is
    silent in Blender, so it is not baked either."""
    if strip.mute:
        return ""
    ed = scene.sequence_editor
    channels = getattr(ed, "channels", None) if ed is not None else None  # 3.3+
    if channels is not None and 0 <= strip.channel < len(channels) and channels[strip.channel].mute:
        return " (its channel %d is muted)" % strip.channel
    return None


def scene_retarget_options(scene):
    """The scene-wide retarget settings (Face Forward, Root Motion) every link's bake uses."""
    return retarget.RetargetOptions(face_forward=scene.coverbal.face_forward, root_motion=scene.coverbal.root_motion,
                                    plant_legs=scene.coverbal.plant_legs)


def check_audio_readable(path):
    """Blender's reader (ffmpeg) is the widest; if it cannot open the file nothing can. Where this Blender has no
    `aud` module (Debian 13's Blender, PyPI's bpy 4.2) the native reader (libsndfile) decides, naming the file."""
    try:
        import aud
    except ImportError:
        try:
            native.load().audio_file_info(path)
        except ValueError as e:  # InputError: names the file and the problem
            raise pipeline.SourceError("cannot read audio file (this Blender %s has no 'aud' module, so "
                                       "Coverbal's own reader was used): %s" % (bpy.app.version_string, e)) from e
        return
    try:
        aud.Sound(path).specs
    except aud.error as e:
        raise pipeline.SourceError("cannot read audio file %s: %s" % (path, e)) from e


def decode_request_audio(request):
    """Fills request.samples with the strip's audible samples. Decoding uses Blender's aud (every format ffmpeg
    reads; the native reader where there is no aud), on the main thread. Raises a USER_ERRORS exception."""
    samples, rate = audio.decode_audio(request.audio_path, native.load().FeatureConfig().analysis_rate)
    first, end = request.timing.sample_range(rate, len(samples))
    request.samples = samples[first:end]
    request.sample_rate = rate
    request.audio_warnings = pipeline.audio_file_warnings(request.audio_path)


EDITED_TRACK_ITEMS = [
    ('ASK', "Ask", "In the sidebar: ask first. From scripts: keep the edits (and warn)"),
    ('KEEP', "Keep My Edits", "Keep the edited gesture track and rebuild the motion from it (as Resynthesize)"),
    ('REPLACE', "Replace", "Run the speech model again and replace the edited gesture track"),
]


class LinkPlan:
    """One link's bake, prepared on the main thread: the request (audio decoded), what to do with the gesture
    track (labels None: generate a new one from the speech; else resynthesize from these labels)."""

    def __init__(self, link, request, options, mode, labels=None, kept_edit=False):
        self.uid = link.uid
        self.armature = link.armature.name
        self.request = request
        self.options = options
        self.mode = mode
        self.labels = labels
        self.kept_edit = kept_edit

    def work(self, progress):
        if self.labels is None:
            return pipeline.generate_for_strip(self.request, progress)
        return pipeline.resynthesize_for_strip(self.request, self.labels, progress)


def plan_link(context, link, edited_track='REPLACE', resynthesize=False):
    """Validates a link and prepares its bake (raises a USER_ERRORS exception): Resynthesize, or Bake Gestures,
    which keeps an edited track (resynthesizes from it) unless edited_track is REPLACE."""
    scene = context.scene
    native.load()
    request = strip_request(scene, link)
    kept = False
    labels = None
    if not resynthesize and edited_track != 'REPLACE' and links.track_edited(scene, link):
        resynthesize = kept = True
    if resynthesize:
        if not links.has_track(scene, link):
            raise pipeline.SourceError("strip '%s' has no gesture track yet (for %s); press Bake Gestures first"
                                       % (request.strip_name, link.armature.name))
        labels = links.read_track(scene, link, request.timing.frame_final_start, request.timing.frame_count)
    if labels is None or request.beat_timing:  # the timing comes from the speech: decode it as a bake does
        decode_request_audio(request)
    return LinkPlan(link, request, scene_retarget_options(scene), scene.coverbal.bake_mode, labels, kept)


def _adopt_action(obj, link, strip):
    """The action this link baked onto obj before, renamed '<armature>: <strip>' and re-tagged if needed: found
    by the link's source key, by the legacy key (the strip's name), or, on a copy of an armature (Shift+D), the
    copy of the original's action the copy carries (so it is reused, not left as an orphan). None if new."""
    key = links.source_key(link)
    action = bake.find_own_action(key, obj.name) or bake.find_own_action("strip:" + strip.name, obj.name)
    if action is None:
        ad = obj.animation_data
        candidates = [ad.action] if ad is not None and ad.action is not None else []
        if ad is not None:
            candidates += [s.action for t in ad.nla_tracks if t.name == bake.NLA_TRACK_NAME for s in t.strips]
        for candidate in candidates:
            if candidate is None or candidate.get(bake.ACTION_SOURCE_KEY) not in (key, "strip:" + strip.name):
                continue
            owner = bpy.data.objects.get(candidate.get(bake.ACTION_ARMATURE_KEY, ""))
            owner_ad = owner.animation_data if owner is not None and owner != obj else None
            shared = owner_ad is not None and (owner_ad.action == candidate or any(
                s.action == candidate for t in owner_ad.nla_tracks for s in t.strips))
            if not shared:
                action = candidate
                break
    if action is not None:
        action[bake.ACTION_SOURCE_KEY] = key
        action[bake.ACTION_ARMATURE_KEY] = obj.name
        name = links.action_name(obj, strip.name)
        if not re.fullmatch(re.escape(name) + r"(\.\d{3})?", action.name):  # keep a .001 Blender gave it
            action.name = name
    return action


def _fit_scene_range(scene, strip):
    """Extends the scene's frame range to cover the strip; returns True if it changed."""
    first, last = int(strip.frame_final_start), int(strip.frame_final_end) - 1
    changed = False
    if scene.frame_end < last:
        scene.frame_end = last
        changed = True
    if scene.frame_start > first:
        scene.frame_start = max(0, first)
        changed = True
    return changed


def apply_plan(op, context, plan, motion):
    """Main thread, after the job: bakes the motion, writes the gesture track (after generation), records the
    link's state. Returns the action; raises a USER_ERRORS exception."""
    scene = context.scene
    _, link = links.find_link(scene, plan.uid)
    if link is None or link.armature is None:
        raise bake.BakeError("the link of %s was removed during the bake" % plan.armature)
    strip = links.find_strip(scene, link)
    if strip is None:
        raise pipeline.SourceError("sound strip '%s' was removed during the bake" % plan.request.strip_name)
    obj = link.armature
    _adopt_action(obj, link, strip)
    first = plan.request.timing.frame_final_start
    action, result = bake.bake_motion(obj, motion, first, links.action_name(obj, strip.name), links.source_key(link),
                                      plan.mode, plan.options)
    if plan.labels is None:
        if motion.gesture_labels is not None:
            links.write_track(scene, link, strip, motion.gesture_labels, first, motion.label_names)
    else:
        links.ensure_track_channel(scene, link, strip)  # names the channel after the (maybe renamed) armature
    link.motion_signature = annotations.channel_signature(scene, links.track_channel(scene, link))
    links.mark_baked(scene, link, strip)
    if scene.coverbal.fit_scene_range and _fit_scene_range(scene, strip):
        op.report({'INFO'}, "Coverbal: scene range set to %d-%d to cover '%s'" % (scene.frame_start, scene.frame_end,
                                                                                  strip.name))
    for w in plan.request.audio_warnings:  # e.g. a sound file shorter than its header says
        op.report({'WARNING'}, "Coverbal: " + w)
    report_warnings(op, result.warnings, result.notes)
    return action


def edited_warning(plan):
    return ("Coverbal: the gesture track of %s on '%s' was edited: kept the edits and rebuilt the motion from them "
            "(Replace runs the speech model again)" % (plan.armature, plan.request.strip_name))


# ---- Bake All's steps (also what coverbal bake runs in each file: blender/batch.py) --------------------

class LinkOutcome:
    """One link through Bake All: its plan, the generated motion or the error, then the baked action."""

    def __init__(self, plan, motion=None, error=None, seconds=0.0):
        self.plan, self.motion, self.error, self.seconds = plan, motion, error, seconds
        self.action = None


def plan_links(context, all_links, edited_track, on_error):
    """Bake All's first step, on the main thread: a plan per link (audio decoded); on_error(link, error) for
    each link that cannot be baked (a USER_ERRORS exception)."""
    plans = []
    for link in all_links:
        try:
            plans.append(plan_link(context, link, edited_track))
        except USER_ERRORS as e:
            on_error(link, e)
    return plans


def generate_plans(plans, progress):
    """Bake All's job (no bpy: runs on the worker thread): the plans generated one after the other, progress
    scaled over them. Returns a LinkOutcome per plan; raises JobCancelled when progress says stop."""
    out = []
    count = len(plans)
    for i, plan in enumerate(plans):
        stage = "%s (%d of %d)" % (plan.armature, i + 1, count)

        def scaled(fraction, text="", i=i, stage=stage):
            return progress((i + fraction) / count, "%s: %s" % (stage, text) if text else stage)
        start = time.perf_counter()
        try:
            out.append(LinkOutcome(plan, plan.work(scaled), seconds=time.perf_counter() - start))
        except USER_ERRORS as e:
            if not progress((i + 1.0) / count, stage):
                raise JobCancelled() from e
            out.append(LinkOutcome(plan, error=e, seconds=time.perf_counter() - start))
    return out


def apply_generated(op, context, outcomes, edited_track):
    """Bake All's last step, on the main thread: bakes each generated motion (op.report gets the warnings);
    sets outcome.action, or outcome.error for a link that fails here. Returns the outcomes."""
    for outcome in outcomes:
        if outcome.error is not None:
            continue
        start = time.perf_counter()
        try:
            outcome.action = apply_plan(op, context, outcome.plan, outcome.motion)
            if outcome.plan.kept_edit and edited_track == 'ASK':
                op.report({'WARNING'}, edited_warning(outcome.plan))
        except USER_ERRORS as e:
            outcome.error = e
        outcome.seconds += time.perf_counter() - start
    return outcomes
