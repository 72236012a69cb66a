"""The operator vebs.generate_blendshapes, its settings on the scene, and the 3D view sidebar panel
"libvebs"."""
import threading
import time

import bpy
import numpy as np

from . import _library, blendio, job as jobs, similarity

MODES = [("CLOSING_RELATIVE", "Closing relative", "Only the closing part of a gap's change is scaled to the "
          "target's thinner gap; opening and sliding pass through, so lips open fully (the default)"),
         ("SOURCE_RELATIVE", "Source relative", "A gap changes like the source's gap, scaled down where the "
          "target is thinner (openings are scaled too)"),
         ("GRADIENT", "Gradient", "The paper's term: edges follow the mean deformation gradient at their ends "
          "(prevents penetration but holds lips together)")]
ALIGN = [("TRANSFORMS", "Transforms", "The objects' world matrices place the target: a similarity between "
          "them (scale, rotation, translation) is removed, anything else is refused"),
         ("VERTICES", "Vertices", "Fit the target onto the template in world space by a similarity "
          "estimated from all vertices (same topology) or the markers (weighted Umeyama)")]

#: The last run, for scripts and tests: "message" (what the info area said), "error", "cancelled",
#: "keys" and "kept" (names written and left as they were), "report" (vebs.Generator's report with
#: "pairs", the skin / mouth-socket summary), "progress_calls", "to_frame" (target local -> template
#: local, None for the identity).
LAST = {}


def option_properties():
    """The transfer options as Blender property definitions (fresh ones per class): the operator's
    and the scene settings' annotations share them."""
    P = bpy.props
    return {
        "use_virtual_edges": P.BoolProperty(name="Virtual edges", default=True,
                                            description="Keep thin double layers (cheek and mouth socket, eyelids "
                                                        "and eye sockets) from passing through each other"),
        "mode": P.EnumProperty(name="Mode", items=MODES, default="CLOSING_RELATIVE",
                               description="The virtual-edge target mode"),
        "alpha": P.FloatProperty(name="Alpha", default=1.0, min=0.0, soft_max=100.0,
                                 description="Weight of the virtual-edge term"),
        "eps": P.FloatProperty(name="Eps", default=1e-3, min=0.0, precision=5,
                               description="Weight of the anchor term"),
        "tau_d": P.FloatProperty(name="Tau d", default=0.0, min=0.0, precision=4,
                                 description="Detection distance in the template's units; 0 estimates it "
                                             "from the target's scale and density"),
        "thin": P.FloatProperty(name="Thinning", default=-1.0, min=-1.0, precision=4,
                                description="Thinning spacing in the template's units; 0 keeps every detected "
                                            "edge; -1 uses 0.4 mean edge lengths of the target"),
        "include": P.StringProperty(name="Include", default="",
                                    description="Only template keys matching one of these glob patterns "
                                                "(comma or space separated; empty: all)"),
        "exclude": P.StringProperty(name="Exclude", default="",
                                    description="Leave out template keys matching one of these glob patterns"),
        "existing": P.EnumProperty(name="Existing keys", default="REPLACE",
                                   items=[("REPLACE", "Replace", "Overwrite target keys of the same name"),
                                          ("KEEP", "Keep", "Leave target keys of the same name as they are")]),
        "align": P.EnumProperty(name="Align", items=ALIGN, default="TRANSFORMS",
                                description="How the target is put into the template's frame"),
        "markers_file": P.StringProperty(name="Marker file", default="", subtype="FILE_PATH",
                                         description="Marker pairs 'template_vertex target_vertex' a line, for a "
                                                     "target of another topology (else vebs_marker_<name> "
                                                     "vertex groups on both objects)"),
        "source_vertices": P.StringProperty(name="Template vertices", default="",
                                            description="Cut the template to inclusive vertex ranges, e.g. "
                                                        "0-14061 for ICT-FaceKit's face (as vebs transfer "
                                                        "--source-vertices; markers keep the uncut numbering)"),
        "show_edges": P.BoolProperty(name="Show virtual edges", default=False,
                                     description="Add an edges-only object with the virtual edges on the target"),
    }


OPTION_NAMES = tuple(option_properties())


class VEBS_PG_settings(bpy.types.PropertyGroup):
    __annotations__ = dict(
        template=bpy.props.PointerProperty(name="Template", type=bpy.types.Object,
                                           poll=lambda self, obj: obj.type == "MESH",
                                           description="The mesh whose shape keys are transferred"),
        target=bpy.props.PointerProperty(name="Target", type=bpy.types.Object,
                                         poll=lambda self, obj: obj.type == "MESH",
                                         description="The character that receives the keys"),
        last_report=bpy.props.StringProperty(name="Last run", default=""),
        **option_properties())


class VEBS_OT_generate_blendshapes(bpy.types.Operator):
    """Generate the target's shape keys from the template's by deformation transfer with virtual edges"""
    bl_idname = "vebs.generate_blendshapes"
    bl_label = "Generate Blendshapes"
    bl_options = {"REGISTER", "UNDO"}
    __annotations__ = dict(
        template=bpy.props.StringProperty(name="Template", description="Name of the template object"),
        target=bpy.props.StringProperty(name="Target", description="Name of the target object"),
        threads=bpy.props.IntProperty(name="Threads", default=0, min=0,
                                      description="Library worker threads (0: all cores)"),
        **option_properties())

    # -- preparing: everything read from Blender on the main thread ---------------------------------------
    def _fail(self, message):
        LAST.clear()
        LAST.update(message=message, error=message, cancelled=False)
        self.report({"ERROR"}, message)
        return {"CANCELLED"}

    def _object(self, role, name):
        if not name:
            raise ValueError("no %s object given (the operator's %s property: an object name)" % (role, role))
        obj = bpy.data.objects.get(name)
        if obj is None:
            raise ValueError("there is no object named %r (the %s)" % (name, role))
        if obj.type != "MESH":
            raise ValueError("the %s %r is not a mesh (its type is %s)" % (role, name, obj.type))
        return obj

    def _prepare(self):
        """A jobs.Job ready to run, or raises ValueError with the message for the user."""
        vebs = _library.load()
        if vebs is None:
            raise ValueError(_library.error())
        template, target = self._object("template", self.template), self._object("target", self.target)
        if template == target:
            raise ValueError("the template and the target are the same object %r" % template.name)
        if template.data == target.data:
            raise ValueError("the template %r and the target %r share one mesh (a linked duplicate): give the "
                             "target its own mesh (Object > Relations > Make Single User)"
                             % (template.name, target.name))
        for obj in (template, target):
            if obj.mode == "EDIT":
                raise ValueError("%r is in Edit Mode, whose changes Blender has not written to the mesh yet: "
                                 "leave Edit Mode first" % obj.name)
        if template.data.shape_keys is None or len(template.data.shape_keys.key_blocks) < 2:
            raise ValueError("the template %r has no shape keys to transfer: give it a basis (its neutral) and "
                             "one shape key per expression" % template.name)
        shapes = blendio.shape_keys(template, self.include, self.exclude)
        if not shapes:
            raise ValueError("no shape key of the template %r matches include %r and exclude %r"
                             % (template.name, self.include, self.exclude))
        source = dict(rest=blendio.rest_positions(template), **blendio.polygons(template))
        dest = dict(rest=blendio.rest_positions(target), **blendio.polygons(target))
        markers = None
        if self.markers_file:
            markers = vebs.read_markers(bpy.path.abspath(self.markers_file)).astype(np.int64)
        else:
            pairs, names = blendio.marker_groups(template, target)
            if names:
                markers = pairs
        same = (len(source["rest"]) == len(dest["rest"]) and np.array_equal(source["sizes"], dest["sizes"])
                and np.array_equal(source["indices"], dest["indices"]))
        if markers is None and not same:
            raise ValueError("the target %r has %d vertices and %d faces, the template %r %d and %d: a target of "
                             "another topology needs markers (vertex groups vebs_marker_<name> on both objects, one "
                             "vertex each, or a marker file)" % (target.name, len(dest["rest"]), len(dest["sizes"]),
                                                                 template.name, len(source["rest"]),
                                                                 len(source["sizes"])))
        if markers is not None:
            for column, (what, count) in enumerate((("template", len(source["rest"])), ("target", len(dest["rest"])))):
                if markers.size and markers[:, column].max() >= count:
                    raise ValueError("a marker names %s vertex %d, which has %d vertices"
                                     % (what, markers[:, column].max(), count))
        to_frame = self._frame(template, target, source, dest, markers if not same else None)
        labels = blendio.part_labels(target)
        source_labels = blendio.part_labels(template)
        if labels is None and source_labels is not None and same:
            labels = source_labels
        ranges = _ranges(self.source_vertices, len(source["rest"]))
        if ranges is not None and markers is None:
            raise ValueError("template vertices %r cut the template: that needs markers (a target of another "
                             "topology)" % self.source_vertices)
        options = {"ve": self.use_virtual_edges, "ve_mode": self.mode.lower(), "alpha": self.alpha, "eps": self.eps,
                   "tau_d": self.tau_d or None, "thin": None if self.thin < 0 else self.thin,
                   "source_ranges": ranges, "threads": self.threads}
        job = jobs.Job(vebs, source, shapes, dest, to_frame=to_frame, markers=markers, labels=labels,
                       source_labels=source_labels, options=options)
        job.target_name = target.name
        job.target_vertices = len(dest["rest"])
        return job

    def _frame(self, template, target, source, dest, markers):
        """The 4x4 matrix from the target's local space into the template's, None for the identity."""
        mt = np.array(template.matrix_world, dtype=np.float64)
        mg = np.array(target.matrix_world, dtype=np.float64)
        if self.align == "TRANSFORMS":
            if not np.allclose(mt, mg, rtol=0, atol=1e-7 * max(1.0, np.abs(mt).max())):
                similarity.similarity_parts(np.linalg.inv(mt) @ mg)  # refuses a mirror, a shear
            return None
        if markers is None:
            p, q = dest["rest"], source["rest"]
        else:
            p, q = dest["rest"][markers[:, 1]], source["rest"][markers[:, 0]]
        if similarity.is_similarity(mt) and similarity.is_similarity(mg):
            return similarity.umeyama(p, q)  # = the world fit, mapped into the local spaces (similarity.py)
        s = similarity.umeyama(similarity.apply(mg, p), similarity.apply(mt, q))
        return np.linalg.inv(mt) @ s @ mg

    # -- finishing: results written on the main thread -----------------------------------------------------
    def _finish(self, context, job):
        LAST.clear()
        LAST.update(cancelled=job.cancelled, error=job.error, report=job.report, progress_calls=job.progress_calls,
                    to_frame=job.to_frame)
        if job.cancelled:
            LAST["message"] = "libvebs: cancelled; %r is unchanged" % job.target_name
            self.report({"WARNING"}, LAST["message"])
            return {"CANCELLED"}
        if job.error:
            return self._fail("libvebs: %s" % job.error)
        target = bpy.data.objects.get(job.target_name)
        if target is None or target.type != "MESH" or len(target.data.vertices) != job.target_vertices:
            return self._fail("libvebs: the target %r changed while the keys were computed; nothing written"
                              % job.target_name)
        written, kept = blendio.write_shape_keys(target, job.results, replace=self.existing == "REPLACE")
        if self.show_edges and job.vedge_pairs is not None:
            blendio.edges_object(bpy, target, job.target["rest"], job.vedge_pairs)
        message = self._message(job, written, kept)
        LAST.update(message=message, keys=written, kept=kept)
        settings = getattr(context.scene, "vebs_settings", None)
        if settings is not None:
            settings.last_report = message
        self.report({"INFO"}, message)
        return {"FINISHED"}

    @staticmethod
    def _message(job, written, kept):
        r = job.report
        text = "libvebs: %d shape keys on %r in %.2f s" % (len(written), job.target_name, r["seconds"]["total"])
        if kept:
            text += " (%d existing kept)" % len(kept)
        text += ", %d virtual edges" % r["virtual_edges"]
        p = r.get("pairs")
        if p:
            text += "; new skin/mouth-socket pairs"
            if "plain" in p:
                text += ": plain %d, with virtual edges %d" % (p["plain"], p["ve"])
            else:
                text += ": %d" % p["ve"]
            if p["source"] is not None:
                text += " (template shapes %d; in the %d shapes whose template has none: %s%d)" % (
                    p["source"], p["clean_shapes"], "plain %d, with virtual edges " % p["plain_in_clean"]
                    if "plain_in_clean" in p else "", p["ve_in_clean"])
        return text

    # -- running ----------------------------------------------------------------------------------------
    def execute(self, context):
        """Runs to the end on this thread (scripts, background mode)."""
        try:
            job = self._prepare()
        except (ValueError, similarity.AlignmentError) as e:
            return self._fail(str(e))
        except Exception as e:
            return self._fail("libvebs: %s: %s" % (type(e).__name__, e))
        job.run()
        return self._finish(context, job)

    def invoke(self, context, event):
        """From the UI: the solve runs on a worker thread, the progress bar follows the library's progress
        callback, and Esc cancels (the callback then returns cancel; the target stays as it was)."""
        if bpy.app.background or context.window is None:
            return self.execute(context)
        try:
            self._job = self._prepare()
        except (ValueError, similarity.AlignmentError) as e:
            return self._fail(str(e))
        except Exception as e:
            return self._fail("libvebs: %s: %s" % (type(e).__name__, e))
        self._thread = threading.Thread(target=self._job.run, name="vebs", daemon=True)
        self._started = time.perf_counter()
        wm = context.window_manager
        wm.progress_begin(0, 100)
        self._timer = wm.event_timer_add(0.1, window=context.window)
        wm.modal_handler_add(self)
        self._thread.start()
        return {"RUNNING_MODAL"}

    def modal(self, context, event):
        job = self._job
        if event.type == "ESC":
            job.cancel()
        if event.type == "TIMER":
            context.window_manager.progress_update(int(100 * job.overall))
            context.workspace.status_text_set("libvebs: %s %d%% (Esc cancels)" % (job.stage or "preparing",
                                                                                  int(100 * job.overall)))
            if job.done.is_set():
                self._thread.join()
                self._end(context)
                return self._finish(context, job)
        return {"RUNNING_MODAL"}

    def cancel(self, context):
        """Blender ends the operator (the window closes): stop the worker and write nothing."""
        job = getattr(self, "_job", None)
        if job is not None:
            job.cancel()
            self._thread.join()
            self._end(context)

    def _end(self, context):
        wm = context.window_manager
        wm.event_timer_remove(self._timer)
        wm.progress_end()
        context.workspace.status_text_set(None)


class VEBS_PT_panel(bpy.types.Panel):
    bl_label = "libvebs"
    bl_idname = "VEBS_PT_panel"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "libvebs"

    def draw(self, context):
        layout = self.layout
        settings = context.scene.vebs_settings
        if _library.load() is None:
            box = layout.box()
            box.alert = True
            for k, line in enumerate(_wrap(_library.error(), 40)):
                box.label(text=line, icon="ERROR" if k == 0 else "NONE")
        layout.prop(settings, "template")
        layout.prop(settings, "target")
        col = layout.column()
        col.prop(settings, "use_virtual_edges")
        sub = col.column()
        sub.active = settings.use_virtual_edges
        for name in ("mode", "alpha", "tau_d", "thin", "show_edges"):
            sub.prop(settings, name)
        for name in ("eps", "include", "exclude", "existing", "align", "markers_file", "source_vertices"):
            col.prop(settings, name)
        row = layout.row()
        row.enabled = settings.template is not None and settings.target is not None
        op = row.operator(VEBS_OT_generate_blendshapes.bl_idname, icon="SHAPEKEY_DATA")
        op.template = settings.template.name if settings.template else ""
        op.target = settings.target.name if settings.target else ""
        for name in OPTION_NAMES:
            setattr(op, name, getattr(settings, name))
        if settings.last_report:
            for line in _wrap(settings.last_report, 40):
                layout.label(text=line)


def _ranges(text, count):
    """Inclusive vertex ranges "a-b, c-d" (or single vertices) as [(a, b), ...]; None for empty text."""
    if not text.strip():
        return None
    out = []
    for part in text.replace(" ", "").split(","):
        a, _, b = part.partition("-")
        if not a.isdigit() or not (b or a).isdigit():
            raise ValueError("template vertices: %r is not a range like 0-14061" % part)
        first, last = int(a), int(b or a)
        if first > last or last >= count:
            raise ValueError("template vertices: %d-%d is not a range within the template's %d vertices"
                             % (first, last, count))
        out.append((first, last))
    return out


def _wrap(text, width):
    words, lines, line = (text or "").split(), [], ""
    for w in words:
        if line and len(line) + 1 + len(w) > width:
            lines.append(line)
            line = w
        else:
            line = (line + " " + w).strip()
    return lines + ([line] if line else [])


CLASSES = (VEBS_PG_settings, VEBS_OT_generate_blendshapes, VEBS_PT_panel)


def register():
    for cls in CLASSES:
        bpy.utils.register_class(cls)
    bpy.types.Scene.vebs_settings = bpy.props.PointerProperty(type=VEBS_PG_settings)


def unregister():
    del bpy.types.Scene.vebs_settings
    for cls in reversed(CLASSES):
        bpy.utils.unregister_class(cls)
