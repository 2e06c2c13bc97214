"""Panel front end of the workbench: widgets, charts and their callbacks.

No numerics here: every number on the page comes from
:class:`vvtlab.app._session.Workbench` (which calls the library).  Long
steps run in a worker thread (``asyncio.to_thread``) while the page shows a
progress bar, so the page and the server stay responsive.
"""

from __future__ import annotations

import asyncio
import functools
import html
import traceback
from collections.abc import Callable
from pathlib import Path
from typing import Any

from vvtlab._messages import INPUT_ERRORS, error_message
from vvtlab.app import _backend
from vvtlab.app._dropper import limited_dropper
from vvtlab.app._session import Workbench, safe_name
from vvtlab.app._settings import PI_DEFAULTS, SETUPS, IdentifySettings
from vvtlab.app._uploads import format_size

__all__ = ["create_app"]

_COLORS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e")
_BODE_TITLE = "Bode magnitude of the identified map"
_FIT_TITLE = "time-domain fit of the {shown} (deviation from the mean; first 3 s shown)"


def _labelled(cls: Any, label: str, **kw: Any) -> Any:
    """A Panel widget ``cls`` with its ``label``: the ``label`` parameter where Panel has
    it (1.9 deprecates ``name`` for it, and ``button_type`` for ``color``), ``name`` on
    the older Panels ``vvtlab[app]`` allows (>= 1.5)."""
    params = cls.param
    kw["label" if "label" in params else "name"] = label
    if "button_type" in kw and "color" in params:
        kw["color"] = kw.pop("button_type")
    return cls(**kw)

def _fig(title: str, *, x_label: str, y_label: str, x_log: bool = False,
         y_log: bool = False, height: int = 260, window: bool = False) -> Any:
    from bokeh.models import Range1d
    from bokeh.plotting import figure

    extra: dict[str, Any] = {"x_range": Range1d(start=0.0, end=3.0)} if window else {}
    fig = figure(title=title, height=height, sizing_mode="stretch_width", **extra,
                 x_axis_type="log" if x_log else "linear",
                 y_axis_type="log" if y_log else "linear",
                 tools="pan,wheel_zoom,box_zoom,reset,save")
    fig.xaxis.axis_label = x_label
    fig.yaxis.axis_label = y_label
    fig.toolbar.logo = None
    return fig


def _renamed_note(path: Path, text: str, default: str, suffix: str) -> str:
    """Say so when a saved file got a numbered name because the plain one was taken."""
    plain = safe_name(text, default=default, suffix=suffix)
    return "" if path.name == plain else f" ({plain} already exists and was kept)"


def _small_legend(fig: Any, location: str) -> None:
    fig.legend.location = location
    fig.legend.label_text_font_size = "8pt"


def _legend_below(fig: Any, items: list[tuple[str, Any]]) -> None:
    """A legend below the axes, where it hides no data (the Bode roll-off, the record)."""
    from bokeh.models.annotations import Legend

    fig.add_layout(Legend(items=[(label, [r]) for label, r in items],
                          orientation="horizontal", label_text_font_size="8pt"), "below")


def _guard_message(label: str, exc: BaseException) -> str:
    """The page's one-line message for an exception in the action ``label``.

    Bad input (:data:`vvtlab._messages.INPUT_ERRORS`) reads exactly as the
    CLI's ``error:`` line; anything else also names the exception's type and
    is logged with its traceback on the server.
    """
    text = error_message(exc)
    if not isinstance(exc, INPUT_ERRORS):
        traceback.print_exception(exc)
        text = f"{type(exc).__name__}: {text}"
    return f"{label}: {text}" if label else text


def _guarded(label: str) -> Callable[[Callable[..., Any]], Callable[..., Any]]:
    """Decorate a widget callback: any exception becomes a message on the page.

    The server keeps serving: nothing raised in one page's action reaches
    Panel or Bokeh (a failing next-tick callback would otherwise leave the
    page stuck on its "…" status).
    """
    def wrap(method: Callable[..., Any]) -> Callable[..., Any]:
        if asyncio.iscoroutinefunction(method):
            @functools.wraps(method)
            async def run_async(self: WorkbenchUI, *args: Any, **kwargs: Any) -> Any:
                try:
                    return await method(self, *args, **kwargs)
                except Exception as exc:
                    self._fail(label, exc)
                    return None
            return run_async

        @functools.wraps(method)
        def run(self: WorkbenchUI, *args: Any, **kwargs: Any) -> Any:
            try:
                return method(self, *args, **kwargs)
            except Exception as exc:
                self._fail(label, exc)
                return None
        return run
    return wrap


class WorkbenchUI:
    """All widgets of one browser session, bound to one :class:`Workbench`.

    A fresh page holds only the load step; the charts and the identify and
    design steps are built when the first record is loaded
    (:meth:`_build_steps`), so that many pages load at once without each
    building every chart (issue 16).
    """

    def __init__(self, bench: Workbench) -> None:
        import panel as pn

        self.pn = pn
        self.bench = bench
        self._generation = 0
        self._lock = asyncio.Lock()
        self._pending: tuple[str, bytes] | None = None  # an upload that needs dt
        self._last_upload: bytes | None = None
        self._built = self._attached = False
        # the order and the OCC bound follow the data until the user sets them (issue 20)
        self._auto_order = True
        self._auto_ybar = True
        self._ybar_set: float | None = None

        # ---- shared status line -------------------------------------------
        self.status = pn.pane.Alert("Load a record to begin: upload a file or load the "
                                    "bundled example.", alert_type="info",
                                    css_classes=["vvt-status"], sizing_mode="stretch_width")
        self.progress = pn.indicators.Progress(active=False, visible=False,
                                               sizing_mode="stretch_width", height=12,
                                               css_classes=["vvt-progress"])

        # ---- step 1: load --------------------------------------------------
        limit = f"{max(1, bench.max_upload_bytes // 1000)}KB"  # FilePond: 1 KB = 1000 B
        self.dropper = limited_dropper(pn)(
            max_bytes=bench.max_upload_bytes, on_refused=self._on_refused,
            multiple=False, max_file_size=limit, chunk_size=4_000_000, layout="compact",
            css_classes=["vvt-upload"], width=420, previews=[])
        self.upload_dt = _labelled(
            pn.widgets.FloatInput, "dt (s) for files without a time column t", value=None,
            step=0.001, width=200, css_classes=["vvt-dt"])
        self.upload_tcol = _labelled(
            pn.widgets.TextInput, "time column, if not t", placeholder="e.g. ts", width=150)
        self.example_button = _labelled(pn.widgets.Button, "Load the virtual-bench example",
                                                button_type="primary",
                                                css_classes=["vvt-example"])
        self.dropper.param.watch(self._on_upload, "value")
        self.upload_dt.param.watch(self._on_read_options, "value")
        self.upload_tcol.param.watch(self._on_read_options, "value")
        self.example_button.on_click(self._on_example)
        # A fresh page has few panes and layouts (each costs every page load, issue
        # 16); _build_steps appends the record chart to step 1 and steps 2 and 3.
        head = pn.pane.HTML(
            "<h2>vvtlab workbench — identification and control design</h2>"
            "<h3>1 · Load a record</h3>CSV, MATLAB .mat, NPZ or MDF4 (at most "
            f"{format_size(bench.max_upload_bytes)}); the file's name is never used "
            "as a path on the server. Steps 2 (identify) and 3 (design and export) "
            "appear once a record is loaded.", sizing_mode="stretch_width")
        self._load_step = pn.Column(
            head, self.status, self.progress,
            pn.Row(self.dropper, self.upload_dt, self.upload_tcol, self.example_button),
            css_classes=["vvt-step-load"], sizing_mode="stretch_width")
        self._page = pn.Column(self._load_step, sizing_mode="stretch_width", max_width=1300)

    def _build_steps(self) -> None:
        """Build the record chart and the identify and design steps (once)."""
        if self._built:
            return
        pn = self.pn
        self.record_info = pn.pane.Markdown("", css_classes=["vvt-record"],
                                            sizing_mode="stretch_width")
        self._build_record_chart()
        self._build_identify()
        self._build_design()
        self._built = True

    def _attach_steps(self) -> None:
        """Put the built steps on the page (once), after their first data is in: a raw
        Bokeh source that joins the document and changes its data in the same tick can
        reach the browser empty (seen in the browser test, about 1 run in 6)."""
        if self._attached:
            return
        pn = self.pn
        self._load_step.extend([self.record_info, self.record_fig])
        self._page.extend([
            pn.layout.Divider(),
            pn.Column(*self._identify_layout(), css_classes=["vvt-step-identify"],
                      sizing_mode="stretch_width"),
            pn.layout.Divider(),
            pn.Column(*self._design_layout(), css_classes=["vvt-step-design"],
                      sizing_mode="stretch_width")])
        self._attached = True

    def _build_record_chart(self) -> None:
        from bokeh.models import ColumnDataSource

        # named, so that the browser test can see the data arrive
        self.record_src = ColumnDataSource({"t": [], "y": []}, name="vvt-record-input")
        self.record_src2 = ColumnDataSource({"t": [], "y": []}, name="vvt-record-output")
        self.record_fig = _fig("record (first 3 s; pan or zoom for the rest)",
                               x_label="time (s)", y_label="value", window=True)
        u = self.record_fig.line("t", "y", source=self.record_src, color=_COLORS[0])
        y = self.record_fig.scatter("t", "y", source=self.record_src2, color=_COLORS[1],
                                    size=3)
        _legend_below(self.record_fig, [("input", u), ("output", y)])

    def _build_identify(self) -> None:
        pn = self.pn
        self.input_sel = _labelled(pn.widgets.Select, "input (fast channel)", options=[], width=180)
        self.input2_sel = _labelled(pn.widgets.Select, "second input r2 (general setup)",
                                            options=[""], value="", width=200)
        self.output_sel = _labelled(pn.widgets.Select, "output", options=[], width=180)
        self.setup_sel = _labelled(pn.widgets.Select, "setup", options=list(SETUPS),
                                           value="open-loop", width=160)
        self.controller_in = _labelled(pn.widgets.TextInput, "controller in the loop",
                                                  placeholder="P:0.5 or PI:0.2,0.1",
                                                  width=180)
        self.prbs_in = _labelled(pn.widgets.IntInput, "PRBS order (0: unknown)", value=0,
                                           start=0, end=20, width=160)
        self.method_sel = _labelled(pn.widgets.Select, "Markov estimator",
                                            options=["auto", "prbs", "white", "general"],
                                            value="auto", width=140)
        self.markov_slider = _labelled(pn.widgets.IntSlider, "Markov parameters q", start=4,
                                                  end=300, value=60, step=1,
                                                  css_classes=["vvt-markov"], width=360)
        self.order_slider = _labelled(pn.widgets.IntSlider, "model order n", start=1, end=20,
                                                 value=2, step=1,
                                                 css_classes=["vvt-order"], width=360)
        self.order_note = pn.pane.Markdown(
            "The order starts at the data's own choice (the largest singular-value gap, "
            "checked by the fit) at the first identification.", css_classes=["vvt-order-note"],
            sizing_mode="stretch_width")
        self.identify_button = _labelled(pn.widgets.Button, "Identify", button_type="primary",
                                                 css_classes=["vvt-identify"])
        self._build_identify_charts()
        self.model_info = pn.pane.Markdown("No model yet.", css_classes=["vvt-model"],
                                           sizing_mode="stretch_width")
        self.save_name = _labelled(pn.widgets.TextInput, "model file name", value="model",
                                              width=200, css_classes=["vvt-save-name"])
        self.save_button = _labelled(pn.widgets.Button, "Save model", button_type="success",
                                             disabled=True, css_classes=["vvt-save"])
        self.save_info = pn.pane.Markdown("", css_classes=["vvt-saved"])
        self.identify_button.on_click(self._on_identify)
        self.markov_slider.param.watch(self._on_identify, "value_throttled")
        self.order_slider.param.watch(self._on_order, "value_throttled")
        self.save_button.on_click(self._on_save)
        self.input_sel.param.watch(self._on_channels, "value")
        self.output_sel.param.watch(self._on_channels, "value")

    def _build_identify_charts(self) -> None:
        from bokeh.models import ColumnDataSource

        self.sv_src = ColumnDataSource({"k": [], "s": []})
        self.sv_kept = ColumnDataSource({"k": [], "s": []})
        self.sv_fig = _fig("data-matrix singular values (order selection)",
                           x_label="state index", y_label="value", y_log=True)
        self.sv_fig.scatter("k", "s", source=self.sv_src, size=7, color="#999999",
                            legend_label="discarded")
        self.sv_fig.scatter("k", "s", source=self.sv_kept, size=9, color=_COLORS[0],
                            legend_label="kept")
        self.bode_src = ColumnDataSource({"f": [], "mag_m": [], "mag_d": [], "ph_m": [],
                                          "ph_d": []})
        self.bode_mag = _fig(_BODE_TITLE, x_label="frequency (Hz)",
                             y_label="magnitude (dB)", x_log=True, height=250)
        data = self.bode_mag.line("f", "mag_d", source=self.bode_src, color=_COLORS[1],
                                  line_width=2)
        model = self.bode_mag.line("f", "mag_m", source=self.bode_src, color=_COLORS[0],
                                   line_width=2, line_dash="dashed")
        # below the axes, so that no curve is hidden (the 5-30 Hz roll-off was)
        _legend_below(self.bode_mag, [("data (Markov parameters)", data),
                                      ("identified model", model)])
        self.bode_ph = _fig("Bode phase", x_label="frequency (Hz)",
                            y_label="phase (deg)", x_log=True, height=200)
        self.bode_ph.line("f", "ph_d", source=self.bode_src, color=_COLORS[1], line_width=2)
        self.bode_ph.line("f", "ph_m", source=self.bode_src, color=_COLORS[0], line_width=2,
                          line_dash="dashed")
        self.bode_ph.x_range = self.bode_mag.x_range
        self.fit_src = ColumnDataSource({"t": [], "y": [], "yhat": []})
        self.fit_fig = _fig(_FIT_TITLE.format(shown="identified model"), x_label="time (s)",
                            y_label="output", window=True)
        meas = self.fit_fig.scatter("t", "y", source=self.fit_src, size=3, color=_COLORS[1])
        fit = self.fit_fig.line("t", "yhat", source=self.fit_src, color=_COLORS[0])
        _legend_below(self.fit_fig, [("measured", meas), ("identified model", fit)])
        _small_legend(self.sv_fig, "top_right")

    def _build_design(self) -> None:
        pn = self.pn
        from bokeh.models import ColumnDataSource

        self.design_kind = _labelled(pn.widgets.RadioButtonGroup, "controller",
                                                       options=["OCC", "PI"], value="OCC")
        # Ȳ is set from each identified model (vvtlab.design.suggest_ybar: 2x its Kalman
        # floor) until the user types one; 6 is the example's hand-tuned value.
        self.ybar_in = _labelled(pn.widgets.FloatInput, "Ȳ (output variance bound)", value=6.0,
                                             start=0.0, width=170, css_classes=["vvt-ybar"])
        self.ybar_note = pn.pane.Markdown("", css_classes=["vvt-ybar-note"],
                                          sizing_mode="stretch_width")
        self.w_in = _labelled(pn.widgets.FloatInput, "W (disturbance)", value=1.0, width=130)
        self.v_in = _labelled(pn.widgets.FloatInput, "V (measurement)", value=0.01, width=130)
        self.r_in = _labelled(pn.widgets.TextInput, "R (control weight[s])", value="1,20",
                                        width=130)
        self.integrator_sel = _labelled(pn.widgets.Select, "integrator",
                                                options=["none", "multi-input", "series"],
                                                value="multi-input", width=140)
        kp, ki = PI_DEFAULTS["hil"]  # the example's bench; a record of another bench sets its own
        self.kp_in = _labelled(pn.widgets.FloatInput, "PI kp", value=kp, width=120)
        self.ki_in = _labelled(pn.widgets.FloatInput, "PI ki (1/s)", value=ki, width=120)
        self.step_in = _labelled(pn.widgets.FloatInput, "step size (°CA)", value=10.0, width=130)
        self.bench_sel = _labelled(pn.widgets.Select, "virtual bench", width=150,
                                           options=["", *_backend.bench_names()], value="")
        self.rpm_in = _labelled(pn.widgets.FloatInput, "engine speed (rpm)", value=1500.0,
                                            start=100.0, width=140)
        self.design_button = _labelled(pn.widgets.Button, "Design and simulate",
                                               button_type="primary", disabled=True,
                                               css_classes=["vvt-design"])
        self.design_info = pn.pane.Markdown("Identify a model first.",
                                            css_classes=["vvt-design-info"],
                                            sizing_mode="stretch_width")
        self.step_src = ColumnDataSource({"t": [], "ref": [], "model": [], "bench": []})
        self.step_fig = _fig("closed-loop step response (identified plant and virtual bench "
                             "with the designed controller)", x_label="time (s)",
                             y_label="cam phase (°CA)")
        self.step_fig.line("t", "ref", source=self.step_src, color="#777777",
                           legend_label="reference")
        self.step_fig.line("t", "model", source=self.step_src, color=_COLORS[0],
                           line_width=2, legend_label="identified model")
        self.step_fig.line("t", "bench", source=self.step_src, color=_COLORS[1],
                           line_width=2, legend_label="virtual bench")
        self.step_fig.legend.location = "bottom_right"
        self.export_fmt = _labelled(pn.widgets.Select, "export as", options=["JSON", "C"],
                                            value="JSON", width=100)
        self.export_name = _labelled(pn.widgets.TextInput, "controller file name",
                                                value="controller", width=180)
        self.export_button = _labelled(pn.widgets.Button, "Export controller", disabled=True,
                                               button_type="success",
                                               css_classes=["vvt-export"])
        self.export_info = pn.pane.Markdown("", css_classes=["vvt-exported"])
        self.design_button.on_click(self._on_design)
        self.export_button.on_click(self._on_export)
        self.design_kind.param.watch(self._on_kind, "value")
        self.ybar_in.param.watch(self._on_ybar, "value")
        self._on_kind()

    # ---- layout ---------------------------------------------------------------
    def layout(self) -> Any:
        """The page (a Panel column); steps 2 and 3 join it when a record is loaded."""
        return self._page

    def _identify_layout(self) -> list[Any]:
        pn = self.pn
        return [
            pn.pane.Markdown("### 2 · Identify (multi-rate q-Markov COVER)"),
            pn.Row(self.input_sel, self.input2_sel, self.output_sel, self.setup_sel,
                   self.controller_in),
            pn.Row(self.prbs_in, self.method_sel, self.identify_button),
            pn.Row(self.markov_slider, self.order_slider), self.order_note,
            pn.Row(pn.Column(self.sv_fig, sizing_mode="stretch_width", css_classes=["vvt-sv"]),
                   pn.Column(self.bode_mag, self.bode_ph, sizing_mode="stretch_width",
                             css_classes=["vvt-bode"]),
                   sizing_mode="stretch_width"),
            self.fit_fig,
            self.model_info,
            pn.Row(self.save_name, self.save_button), self.save_info]

    def _design_layout(self) -> list[Any]:
        pn = self.pn
        return [
            pn.pane.Markdown("### 3 · Design and export a controller"),
            self.design_kind,
            pn.Row(self.ybar_in, self.w_in, self.v_in, self.r_in, self.integrator_sel),
            self.ybar_note,
            pn.Row(self.kp_in, self.ki_in, self.step_in, self.bench_sel, self.rpm_in,
                   self.design_button),
            self.design_info, self.step_fig,
            pn.Row(self.export_fmt, self.export_name, self.export_button), self.export_info]

    # ---- helpers ----------------------------------------------------------------
    def _say(self, text: str, kind: str = "info") -> None:
        self.status.object = html.escape(text)
        self.status.alert_type = kind  # type: ignore[assignment]

    def _fail(self, label: str, exc: BaseException) -> None:
        """Show the one-line message of a failed action (the CLI's wording)."""
        self._say(_guard_message(label, exc), "danger")

    def _in_doc(self, func: Callable[[], None], label: str) -> None:
        """Run ``func`` holding the Bokeh document lock (raw Bokeh sources need it).

        After an ``await`` an async callback no longer holds the lock, so the
        chart updates are queued as a next-tick callback of the session's
        document; outside a server (a notebook) they run at once.  An
        exception in ``func`` is shown as the failure of the action ``label``.
        """
        def run() -> None:
            try:
                func()
            except Exception as exc:
                self._fail(label, exc)

        doc = self.pn.state.curdoc
        if doc is not None and doc.session_context is not None:
            doc.add_next_tick_callback(run)
        else:
            run()

    async def _run(self, label: str, func: Callable[[], Any]) -> Any:
        """Run ``func`` in a worker thread with the progress bar on."""
        self.progress.visible = True
        self.progress.active = True
        self._say(f"{label} …", "info")
        try:
            return await asyncio.to_thread(func)
        finally:
            self.progress.active = False
            self.progress.visible = False

    def _show_record(self) -> None:
        """Fill the widgets from the loaded record; ``guess_settings`` needs no metadata."""
        self._build_steps()
        bench = self.bench
        self.record_info.object = bench.record_summary()
        guess = bench.guess_settings()
        self.input_sel.options = bench.input_channels()
        self.input_sel.value = guess["input"] or None
        self.input2_sel.options = ["", *bench.input_channels()]
        self.input2_sel.value = ""
        self.output_sel.options = bench.output_channels()
        self.output_sel.value = guess["output"]
        self.setup_sel.value = guess["setup"]
        self.controller_in.value = guess["controller"]
        self.prbs_in.value = guess["prbs_order"] or 0
        if guess["bench"] in self.bench_sel.options:
            self.bench_sel.value = guess["bench"]
        if guess["rpm"] is not None:
            self.rpm_in.value = guess["rpm"]
        if guess["pi"] is not None:
            self.kp_in.value, self.ki_in.value = guess["pi"]
        self._plot_record()
        self.result_cleared()
        self._attach_steps()

    def _plot_record(self) -> None:
        bench = self.bench
        rec = bench.record
        assert rec is not None
        y, ty = bench.channel_data(self.output_sel.value)
        t = rec.time
        if self.input_sel.value:
            self.record_src.data = {"t": t, "y": bench.channel_data(self.input_sel.value)[0]}
        else:  # a record without fast channels: only the output is drawn
            self.record_src.data = {"t": [], "y": []}
        t_out = t if ty is None else ty
        self.record_src2.data = {"t": t_out, "y": y}
        span = t if t.size else t_out
        if span.size:
            self._window(self.record_fig, float(span[0]), float(span[-1]))

    @staticmethod
    def _window(fig: Any, start: float, end: float, span: float = 3.0) -> None:
        """Show the first ``span`` seconds (PRBS records are dense); pan/zoom for more."""
        fig.x_range.start = start
        fig.x_range.end = min(end, start + span)

    @_guarded("could not draw the record")
    def _on_channels(self, *_: Any) -> None:
        if self.bench.record is not None and self.output_sel.value:
            self._plot_record()

    def result_cleared(self) -> None:
        self.sv_src.data = {"k": [], "s": []}
        self.sv_kept.data = {"k": [], "s": []}
        self.bode_src.data = {"f": [], "mag_m": [], "mag_d": [], "ph_m": [], "ph_d": []}
        self.fit_src.data = {"t": [], "y": [], "yhat": []}
        self.model_info.object = "No model yet."
        self.save_button.disabled = True
        self.design_button.disabled = True
        self.export_button.disabled = True

    # ---- callbacks ---------------------------------------------------------------
    @_guarded("could not load the example")
    async def _on_example(self, *_: Any) -> None:
        await self._run("Loading the example", self.bench.load_example)
        self._in_doc(self._record_loaded, "could not show the record")

    def _record_loaded(self) -> None:
        self._auto_order = self._auto_ybar = True
        self._show_record()
        guess = self.bench.guess_settings()
        if not self.bench.input_channels():
            self._say(f"Loaded {self.bench.source}, but it has no fast (uniformly sampled) "
                      "channel to use as the input; identification needs one.", "warning")
        elif guess["from_metadata"]:
            self._say(f"Loaded {self.bench.source}. Choose the settings and press Identify.",
                      "success")
        else:
            self._say(f"Loaded {self.bench.source}. The file does not say how it was "
                      "recorded: check the input, output and setup (a closed-loop "
                      "experiment needs its controller), then press Identify.", "success")

    def _on_refused(self, name: str, size: int) -> None:
        self._say(f"upload refused: the file is larger than the limit of "
                  f"{format_size(self.bench.max_upload_bytes)} (received "
                  f"{format_size(size)} so far)", "danger")

    @_guarded("")  # an upload's message names the file and the reader itself
    async def _on_upload(self, event: Any) -> None:
        # the widget updates its dict in place: a new upload is a new bytes object
        new = [(name, data) for name, data in dict(event.new or {}).items()
               if data is not self._last_upload]
        if new:
            self._last_upload = new[-1][1]
            await self._read(*new[-1])

    @_guarded("")
    async def _on_read_options(self, *_: Any) -> None:
        """The dt or time-column field changed: read a refused upload again."""
        if self._pending is not None:
            await self._read(*self._pending)

    async def _read(self, name: str, data: bytes) -> None:
        self._pending = None
        dt = self.upload_dt.value
        tcol = (self.upload_tcol.value or "").strip() or None
        try:
            await self._run("Reading the upload",
                            lambda: self.bench.load_upload(data, name, dt=dt, time_column=tcol))
        except ValueError as exc:
            hint = ""
            if "time column" in str(exc):  # kept until the dt or time-column field is set
                self._pending = (name, data)
                hint = (" — enter the sample period in the dt field (or the time column's "
                        "name) and the file is read again")
            self._say(f"{error_message(exc)}{hint}", "danger")
            return
        self._in_doc(self._record_loaded, "could not show the record")

    def _settings(self) -> IdentifySettings:
        return IdentifySettings(
            input=",".join(c for c in (str(self.input_sel.value or ""),
                                        str(self.input2_sel.value or "")) if c),
            output=str(self.output_sel.value),
            markov=int(self.markov_slider.value or 0),
            order=int(self.order_slider.value or 0),
            setup=str(self.setup_sel.value),
            controller=(self.controller_in.value or "").strip() or None,
            prbs_order=int(self.prbs_in.value or 0) or None, method=str(self.method_sel.value))

    @_guarded("identification failed")
    async def _on_identify(self, *_: Any) -> None:
        if self.bench.record is None:
            self._say("No record loaded: upload a file or load the example first.", "warning")
            return
        settings = self._settings()
        self._generation += 1
        gen = self._generation
        bench = self.bench
        auto = self._auto_order
        w, v, kp, ki = self.w_in.value, self.v_in.value, self.kp_in.value, self.ki_in.value

        def work() -> Any:
            try:
                result = bench.compute_identification(settings, auto_order=auto)
            except ValueError:
                if not auto:
                    raise
                # scoring every order failed (e.g. one candidate cannot be realized): the
                # slider's order, whose own error (if any) is then the one shown
                result = bench.compute_identification(settings)
            try:  # the OCC bound for this model; the design step says if it cannot be had
                ybar = bench.ybar_suggestion(W=w, V=v, kp=kp, ki=ki, result=result)
            except ValueError:
                ybar = None
            return result, bench.identification_view(settings, result), ybar

        try:
            async with self._lock:  # one identification at a time per page
                if gen != self._generation:  # superseded while waiting
                    return
                order = "chosen from the data" if auto else settings.order
                result, view, ybar = await self._run(f"Identifying (q = {settings.markov}, "
                                                     f"n = {order})", work)
        except Exception as exc:
            if gen == self._generation:  # a superseded request fails silently
                self._fail("identification failed", exc)
                self._in_doc(self.result_cleared, "identification failed")
            return
        if gen != self._generation:  # a newer request superseded this one
            return
        bench.accept(result, settings)

        def show() -> None:
            self._show_view(view)
            self._show_ybar(ybar)
            self._say(f"Identified: order {view.order}, {settings.markov} Markov "
                      "parameters.", "success")

        self._in_doc(show, "could not show the identification")

    @_guarded("identification failed")
    async def _on_order(self, *_: Any) -> None:
        """The user moved the order slider: from now on the slider's order is used."""
        self._auto_order = False
        await self._on_identify()

    def _on_ybar(self, event: Any) -> None:
        """The user typed a Ȳ: it is kept (no longer set from each identified model)."""
        if event.new != self._ybar_set:
            self._auto_ybar = False
            self.ybar_note.object = "Ȳ as typed."

    def _show_ybar(self, suggestion: Any) -> None:
        """Put the identified model's OCC bound in the Ȳ field (unless the user set one)."""
        if suggestion is None or not self._auto_ybar:
            return
        value = float(f"{float(suggestion.ybar[0]):.3g}")
        self._ybar_set = value
        self.ybar_in.value = value
        self.ybar_note.object = f"{html.escape(suggestion.reason)} (type another to override)"

    def _show_view(self, view: _backend.IdentificationView) -> None:
        self.order_slider.end = max(2, min(20, int(self.markov_slider.value or 2) - 1))
        self.order_slider.value = view.order
        self.order_note.object = html.escape(view.order_note)
        k = list(range(1, len(view.singular_values) + 1))
        s = list(view.singular_values)
        n = view.order
        self.sv_src.data = {"k": k[n:], "s": s[n:]}
        self.sv_kept.data = {"k": k[:n], "s": s[:n]}
        self.bode_src.data = {"f": view.freq_hz, "mag_m": view.mag_model_db,
                              "mag_d": view.mag_data_db, "ph_m": view.phase_model_deg,
                              "ph_d": view.phase_data_deg}
        self.bode_mag.title.text = f"Bode magnitude, {view.shown}: identified model vs data"
        self.bode_ph.title.text = f"Bode phase, {view.shown}"
        self.fit_fig.title.text = _FIT_TITLE.format(shown=view.shown)
        self.fit_src.data = {"t": view.fit_time, "y": view.fit_measured,
                             "yhat": view.fit_model}
        if len(view.fit_time):
            self._window(self.fit_fig, float(view.fit_time[0]), float(view.fit_time[-1]))
        self.model_info.object = view.summary
        self.save_button.disabled = False
        self.design_button.disabled = False

    @_guarded("could not save the model")
    async def _on_save(self, *_: Any) -> None:
        path = await self._run("Saving the model",
                               lambda: self.bench.save_model(self.save_name.value or ""))
        rel = path.relative_to(self.bench.workdir)
        note = _renamed_note(path, self.save_name.value or "", "model", ".json")
        self.save_info.object = f"Saved `{rel}` in the server's working folder{note}."
        self._say(f"Saved the model to {rel}{note}", "success")

    def _on_kind(self, *_: Any) -> None:
        occ = self.design_kind.value == "OCC"
        for w in (self.ybar_in, self.ybar_note, self.w_in, self.v_in, self.r_in,
                  self.integrator_sel):
            w.visible = occ
        for w in (self.kp_in, self.ki_in):
            w.visible = not occ

    @_guarded("design failed")
    async def _on_design(self, *_: Any) -> None:
        bench = self.bench
        kind = str(self.design_kind.value)
        opts = {"ybar": self.ybar_in.value, "W": self.w_in.value, "V": self.v_in.value,
                "R": self.r_in.value, "integrator": self.integrator_sel.value,
                "kp": self.kp_in.value, "ki": self.ki_in.value,
                "step": self.step_in.value, "bench": self.bench_sel.value,
                "rpm": self.rpm_in.value}
        self.export_button.disabled = True
        view = await self._run(f"Designing {kind} and simulating the step",
                               lambda: bench.design_controller(kind, opts))

        def show() -> None:
            self.step_src.data = {"t": view.time, "ref": view.reference, "model": view.model,
                                  "bench": view.bench}
            self.design_info.object = view.summary
            self.export_button.disabled = False
            if view.reached:
                self._say(f"{kind} controller designed.", "success")
            else:
                self._say(f"{kind} controller designed, but the loop does not reach the "
                          f"reference. {view.advice}", "warning")

        self._in_doc(show, "could not show the design")

    @_guarded("could not export the controller")
    async def _on_export(self, *_: Any) -> None:
        bench = self.bench
        fmt = str(self.export_fmt.value)
        path: Path = await self._run(
            f"Exporting the controller as {fmt}",
            lambda: bench.export_controller(self.export_name.value or "", fmt))
        rel = path.relative_to(bench.workdir)
        note = _renamed_note(path, self.export_name.value or "", "controller", path.suffix)
        self.export_info.object = f"Exported `{rel}` in the server's working folder{note}."
        self._say(f"Exported the controller to {rel}{note}", "success")


def create_app(workdir: str | Path = ".", *, max_upload_bytes: int | None = None) -> Any:
    """Build the workbench page for one session (a Panel layout).

    Parameters
    ----------
    workdir : path-like
        Folder the session writes into.
    max_upload_bytes : int, optional
        Upload size limit (default :data:`vvtlab.app.DEFAULT_MAX_UPLOAD_BYTES`).

    Returns
    -------
    panel.layout.Column
        Servable with ``panel serve`` or displayable in a Jupyter notebook.
    """
    from vvtlab.app._uploads import DEFAULT_MAX_UPLOAD_BYTES

    bench = Workbench(Path(workdir),
                      max_upload_bytes=max_upload_bytes or DEFAULT_MAX_UPLOAD_BYTES)
    return WorkbenchUI(bench).layout()
