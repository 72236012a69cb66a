"""The transfer itself, on NumPy arrays only (no bpy), so that it can run on a worker thread while
Blender's window stays responsive: the template's rest pose and shapes and the target's rest pose in,
one array per shape in the target's local space out. Progress and cancellation go through the
library's progress callback (vebs.Context.set_progress)."""
import os
import threading
import time

import numpy as np

from . import similarity

#: Test-only: cancel at this (1-based) progress call, as Esc would (headless tests have no Esc).
CANCEL_AT_ENV = "VEBS_BLENDER_CANCEL_AT"

SKIN_MOUTH = "skin_mouth_socket"


class Cancelled(Exception):
    pass


class Job:
    """One run of the operator. `template` and `target` are dicts with "rest" ((n, 3) float32, local
    space), "sizes" and "indices" (the polygons); `shapes` an ordered dict name -> (n, 3) float32;
    `to_frame` the 4x4 matrix from the target's local space into the solve frame (the template's local
    space), None for the identity; `markers` (k, 2) vertex pairs or None; `labels` / `source_labels`
    per-vertex parts or None; `options` the keywords of vebs.Generator (ve, ve_mode, alpha, eps, tau_d,
    thin) plus "threads". Call run() (any thread), then read `results`, `report`, `error`, `cancelled`."""

    def __init__(self, vebs, template, shapes, target, to_frame=None, markers=None, labels=None,
                 source_labels=None, options=None):
        self.vebs = vebs
        self.template, self.shapes, self.target = template, shapes, target
        self.to_frame, self.markers = to_frame, markers
        self.labels, self.source_labels = labels, source_labels
        self.options = dict(options or {})
        self.cancel_event = threading.Event()
        at = os.environ.get(CANCEL_AT_ENV, "")
        self.cancel_at = int(at) if at.strip().isdigit() else 0
        self.progress_calls = 0
        self.stage, self.fraction = "", 0.0
        self._step, self._steps = 0, 2  # detection and assembly, then the solves and counts
        self.results, self.report, self.error, self.cancelled = None, None, None, False
        self.vedge_pairs = None
        self.done = threading.Event()

    # -- progress -------------------------------------------------------------------------------------
    def cancel(self):
        self.cancel_event.set()

    @property
    def overall(self):
        """The whole run's progress in [0, 1]."""
        return min(1.0, (self._step + self.fraction) / self._steps)

    def _progress(self, stage, fraction):
        """The library's progress hook of the run with virtual edges: records the stage for the
        progress bar; a true return cancels the running call."""
        self.stage, self.fraction = stage, float(fraction)
        return self._cancel_only(stage, fraction)

    def _next_step(self):
        if self.cancel_event.is_set():
            raise Cancelled()
        self._step += 1
        self.fraction = 0.0

    # -- the run ----------------------------------------------------------------------------------------
    def run(self):
        try:
            self._run()
        except Cancelled:
            self.cancelled, self.results = True, None
        except self.vebs.Error as e:
            if e.status == "VEBS_ERROR_CANCELLED":
                self.cancelled, self.results = True, None
            else:
                self.error = str(e)
        except (ValueError, TypeError) as e:
            self.error = str(e)
        except Exception as e:  # reported in Blender, never raised into its event loop
            self.error = "%s: %s" % (type(e).__name__, e)
        finally:
            self.done.set()

    def _mesh(self, vebs, ctx, part, positions):
        return vebs.Mesh.from_polygons(positions, part["sizes"], part["indices"], ctx)

    def _run(self):
        vebs = self.vebs
        t0 = time.perf_counter()
        o = self.options
        compare = o.get("ve", True) and self.labels is not None
        rest = self.target["rest"]
        if self.to_frame is not None:
            rest = similarity.apply(self.to_frame, rest)
        options = {k: o[k] for k in ("ve", "ve_mode", "alpha", "eps", "tau_d", "thin", "source_ranges") if k in o}
        with vebs.Context(threads=o.get("threads", 0), progress=self._progress) as ctx, \
                self._mesh(vebs, ctx, self.template, self.template["rest"]) as source, \
                self._mesh(vebs, ctx, self.target, rest) as target:
            common = dict(labels=self.labels, source_labels=self.source_labels, ctx=ctx)
            if self.markers is not None:
                common["markers"] = self.markers
            with vebs.Generator(source, target, **common, **options) as g:
                self.vedge_pairs = g.vedges.pairs if g.vedges is not None else None
                self._next_step()
                plain = None
                if compare:  # on a second thread, beside the solves and counts with virtual edges
                    # the marker fit again only when the template is cut (the plain run cuts its own copy)
                    corr = dict(markers=self.markers) if options.get("source_ranges") else dict(corr=g.corr)
                    plain = _Thread(self._plain, vebs, source, target, corr, options)
                try:
                    out, info = g.solve(self.shapes, batch=True)
                finally:
                    if plain is not None:
                        plain.join()
                report = dict(g.report, shapes=info["shapes"])
                report["seconds"] = dict(g.report["seconds"], **info["seconds"])
                if plain is not None:
                    report["plain_shapes"], plain_seconds = plain.result()
                    report["seconds"].update(plain_seconds)
        if self.cancel_event.is_set():
            raise Cancelled()
        back = None if self.to_frame is None else np.linalg.inv(self.to_frame)
        self.results = {name: (a if back is None else similarity.apply(back, a)).astype(np.float32)
                        for name, a in out.items()}
        report["seconds"]["total"] = time.perf_counter() - t0
        report["pairs"] = self._pair_summary(report)
        self.report = report
        self._step, self.fraction = self._steps, 0.0

    def _cancel_only(self, stage, fraction):
        """The progress hook of the plain run (and the end of _progress): counts toward
        VEBS_BLENDER_CANCEL_AT and returns whether the run is cancelled; the plain run leaves the
        progress bar to the run with virtual edges."""
        self.progress_calls += 1
        if self.cancel_at and self.progress_calls >= self.cancel_at:
            self.cancel_event.set()
        return self.cancel_event.is_set()

    def _plain(self, vebs, source, target, corr, options):  # corr: {"corr": ...} or {"markers": ...}
        """Plain transfer (no virtual edges) of the same shapes for the report, in a context of its
        own: per shape, the new skin / mouth-socket pairs of its result against the target's rest pose
        (the template's were counted with virtual edges already). Returns (rows, seconds)."""
        seconds = {}
        t = time.perf_counter()
        with vebs.Context(threads=self.options.get("threads", 0), progress=self._cancel_only) as ctx, \
                vebs.Generator(source, target, ctx=ctx, **corr, **dict(options, ve=False)) as p:
            seconds["plain_assemble"] = time.perf_counter() - t
            plain, info = p.solve(self.shapes, batch=True)
            seconds["plain_solve"] = info["seconds"]["solve"]
            t = time.perf_counter()
            rows = {}
            p_, q_ = vebs.pipeline.PART_PAIRS[SKIN_MOUTH]
            with vebs.Intersector(target, self.labels, ctx) as isect:
                for name, pose in plain.items():
                    isect.update(pose)
                    rows[name] = {"new_pairs": {SKIN_MOUTH: {"result": isect.count(p_, q_, only_new=True)}}}
            seconds["plain_measure"] = time.perf_counter() - t
        return rows, seconds

    @staticmethod
    def _pair_summary(report):
        """New skin / mouth-socket pairs summed over the shapes: with virtual edges, plain (when
        compared) and in the template's own shapes; and with virtual edges over the shapes whose
        template shape has none."""
        rows = report.get("shapes", {})
        if not rows or not any(SKIN_MOUTH in r.get("new_pairs", {}) for r in rows.values()):
            return None
        summary = {"ve": 0, "source": None, "clean_shapes": 0, "ve_in_clean": 0}
        for name, r in rows.items():
            c = r["new_pairs"][SKIN_MOUTH]
            summary["ve"] += c["result"]
            if "source" in c:
                summary["source"] = (summary["source"] or 0) + c["source"]
                if c["source"] == 0:
                    summary["clean_shapes"] += 1
                    summary["ve_in_clean"] += c["result"]
        plain = report.get("plain_shapes")
        if plain:
            summary["plain"] = sum(r["new_pairs"][SKIN_MOUTH]["result"] for r in plain.values())
            summary["plain_in_clean"] = sum(
                r["new_pairs"][SKIN_MOUTH]["result"] for k, r in plain.items()
                if rows[k]["new_pairs"][SKIN_MOUTH].get("source", 1) == 0)
        return summary


class _Thread:
    """fn(*args) on a thread of its own; result() joins it and returns its value or raises its exception."""

    def __init__(self, fn, *args):
        self._value = self._error = None

        def body():
            try:
                self._value = fn(*args)
            except BaseException as e:  # handed to the caller of result()
                self._error = e

        self._thread = threading.Thread(target=body, name="vebs-plain", daemon=True)
        self._thread.start()

    def join(self):
        self._thread.join()

    def result(self):
        self.join()
        if self._error is not None:
            raise self._error
        return self._value
