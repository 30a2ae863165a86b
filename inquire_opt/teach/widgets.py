"""How a person answers a kind of question in the study app: widgets, named by the types.

A widget is a Jinja2 template for the question's card and an optional script; an
interaction type names its widget (:attr:`InteractionType.widget`, a ``"module:attr"``
reference, so a plugin type can ship its own) and checks what the widget sends back
(:meth:`InteractionType.parse_answer`).  Widgets know forms of answer, not types:

- ``CHOICE``: the shown trajectories (lettered A, B, ... when several) and one button per
  choice, labelled by :meth:`InteractionType.choice_labels`; sends ``{"choice": i}``.  The
  generic default, used by preferences, binary feedback, weak preferences and any type
  with a finite choice set;
- ``EDITOR``: a trajectory made by the person, with the domain's editor or by picking among
  alternatives; sends ``{"controls": ...}`` (the domain's S x k control array, or the
  pizza's [x, y]) or ``{"alternative": i}``.  Editors (the view's ``editor_spec``):
  ``"curve"`` (continuous controls: per control a line over the episode with a few handles
  to drag, or to move by the arrow keys; the S parts are interpolated between them),
  ``"sliders"`` (one slider per part and control: discrete controls) and ``"point"`` (the
  pizza: click or drag the topping).  For demonstrations (from the start state) and corrections
  (from the shown trajectory: the type's ``edits_shown``);
- ``ORDER``: the shown trajectories put in order by clicking them best first; sends
  ``{"order": [i, j, ...]}`` (rankings).

Every widget is given: ``pictures`` (HTML of the shown trajectories), ``letters``,
``labels`` (the type's choice labels, for a finite choice set), ``interaction`` (the type),
``prompt``, and for the editor ``editor``, ``start``, ``preview``, ``summary``,
``state_picture`` and ``alternatives``.  The page provides ``send(payload)``.
"""

from __future__ import annotations

from dataclasses import dataclass

from inquire_opt.errors import ConfigurationError
from inquire_opt.registry import load_entry_point

__all__ = ["Widget", "CHOICE", "EDITOR", "ORDER", "widget_of"]


@dataclass(frozen=True)
class Widget:
    """A question card's template (Jinja2, autoescaped) and script (JavaScript, run after
    the page's own, with ``send`` and ``K`` defined); ``needs_editor``: the page prepares the
    domain's editor and alternatives for it."""

    name: str
    template: str
    script: str = ""
    needs_editor: bool = False


CHOICE = Widget(
    "choice",
    """
<div class="options">{% for pic in pictures %}<div class="option" id="option-{{ loop.index0 }}">
{% if pictures|length > 1 %}<b class="letter">{{ letters[loop.index0] }}</b><br>{% endif %}{{ pic|safe }}</div>{% endfor %}</div>
<div class="choices">{% for label in labels %}<button class="primary choice" id="choice-{{ loop.index0 }}"
 data-answer='{"choice": {{ loop.index0 }}}' title="key {{ loop.index }}">{{ label }}</button>{% endfor %}</div>
<p class="hint" id="keys">Keys: {% for label in labels %}{{ loop.index }} for {{ label }}{{ "; " if not loop.last else "." }}{% endfor %}</p>
""",
)

EDITOR = Widget(
    "editor",
    """
{% if editor %}
<div class="options">
{% if interaction.edits_shown %}<div class="option"><b>The robot's try</b><br>{{ pictures[0]|safe }}</div>{% else %}
<div class="option"><b>Where it starts</b><br>{{ state_picture|safe }}</div>{% endif %}
<div class="option"><b>Yours</b> (changes as you edit)<br><div id="preview">{{ preview|safe }}</div><div id="preview-summary">{{ summary }}</div></div>
</div>
{% if editor.kind == "curve" %}
<p id="curve-help">{{ editor.help or "How hard the robot pushes over time, one line per control." }}
Drag a round handle up or down, or click one and use the arrow keys (left and right move to the next handle);
the line between the handles follows.</p>
<div class="curve-editor" id="curves">{% for c in editor.channels %}<div class="curve-row">
<span class="curve-label" style="color:{{ (editor.colors or ['#234'])[loop.index0 % (editor.colors or ['#234'])|length] }}">{{ c }}</span>
<svg class="curve" id="curve-{{ loop.index0 }}" data-c="{{ loop.index0 }}" viewBox="0 0 320 96" role="group"
 aria-label="{{ c }} over time"></svg></div>{% endfor %}</div>
<button id="curve-reset">Start again</button>
{% elif editor.kind == "sliders" %}
<p>Set each control for each part of the episode, from the first part (left) to the last (right).</p>
<table class="sliders vertical" id="sliders">{% for c in editor.channels %}{% set ci = loop.index0 %}<tr><td>{{ c }}</td>
{% for s in range(editor.segments) %}<td><input type="range" class="u" name="u-{{ s }}-{{ ci }}" min="{{ editor.low }}"
max="{{ editor.high }}" step="{{ editor.step }}" value="{{ start[s][ci] }}" aria-label="{{ c }}, part {{ s + 1 }}"></td>{% endfor %}</tr>{% endfor %}</table>
{% else %}<p>Click or drag on the pizza to place the new topping (green). <span id="point-text"></span></p>{% endif %}
{% if alternatives %}<p>Or start from one of these:</p><div class="alts">{% for alt in alternatives %}
<div class="option">{{ alt.picture|safe }}<br><button class="alt" data-controls='{{ alt.controls }}'>start from this</button></div>{% endfor %}</div>{% endif %}
<p><button class="primary" id="submit">Send your {{ interaction.label or interaction.name }}</button></p>
{% else %}
{% if interaction.edits_shown %}<div class="options"><div class="option"><b>The robot's try</b><br>{{ pictures[0]|safe }}</div></div>
<p>Pick the one that does the task better than the robot's try:</p>{% endif %}
<div class="options">{% for alt in alternatives %}<div class="option">{{ alt.picture|safe }}<br>
<button class="primary" data-answer='{"alternative": {{ loop.index0 }}}'>pick this one</button></div>{% endfor %}</div>
{% endif %}
""",
    script=r"""
(() => {
  if (!EDITOR) return;
  const previewBox = document.getElementById("preview"), summary = document.getElementById("preview-summary");
  let timer = null;
  function preview() {  // the domain re-simulates what the person set (debounced)
    clearTimeout(timer);
    timer = setTimeout(async () => {
      const r = await fetch(BASE + "/preview", {method: "POST", headers: {"Content-Type": "application/json"},
                                                body: JSON.stringify({query: K, controls: controls()})});
      const j = await r.json();
      if (!r.ok) { err.textContent = j.error; return; }
      previewBox.innerHTML = j.html; summary.textContent = j.summary;
      document.body.dataset.previews = String(1 + (+document.body.dataset.previews || 0));
    }, 200);
  }
  let controls = () => null, load = u => {};
  if (EDITOR.kind === "sliders") {
    const inputs = [...document.querySelectorAll("input.u")], idx = i => i.name.split("-").slice(1).map(Number);
    controls = () => { const u = []; for (let s = 0; s < EDITOR.segments; s++) u.push(EDITOR.channels.map(() => 0));
                       inputs.forEach(i => { const [s, c] = idx(i); u[s][c] = parseFloat(i.value); }); return u; };
    load = u => { inputs.forEach(i => { const [s, c] = idx(i); i.value = u[s][c]; }); preview(); };
    inputs.forEach(i => i.addEventListener("input", preview));
  }
  if (EDITOR.kind === "curve") {
    // a few handles per control, spread over the episode; the controls of the S parts are the start
    // (the robot's try, or 0) plus the handles' offsets, interpolated linearly between the handles
    const S = EDITOR.segments, C = EDITOR.channels.length, lo = EDITOR.low, hi = EDITOR.high;
    const NK = Math.max(1, Math.min(S, EDITOR.knots || 6)), gap = NK > 1 ? (S - 1) / (NK - 1) : 1;
    const pos = [...Array(NK).keys()].map(k => k * gap), W = 320, H = 96, L = 30, R = 8, T = 6, B = 16;
    const colors = EDITOR.colors || ["#234"], step = (hi - lo) / 20;
    const xOf = t => L + (W - L - R) * t / S, yOf = v => T + (H - T - B) * (hi - v) / (hi - lo);
    const vOf = y => Math.min(hi, Math.max(lo, hi - (y - T) * (hi - lo) / (H - T - B)));
    let base = [], knots = [];
    const at = (rows, p, c) => { const i = Math.min(Math.floor(p), S - 1), f = p - i;
                                 return i + 1 < S ? rows[i][c] * (1 - f) + rows[i + 1][c] * f : rows[i][c]; };
    const hat = (k, s) => NK === 1 ? 1 : Math.max(0, 1 - Math.abs(s - pos[k]) / gap);
    controls = () => { const u = [];
      for (let s = 0; s < S; s++) { u.push([]); for (let c = 0; c < C; c++) {
        let v = base[s][c]; for (let k = 0; k < NK; k++) v += (knots[k][c] - at(base, pos[k], c)) * hat(k, s);
        u[s].push(Math.round(1000 * Math.min(hi, Math.max(lo, v))) / 1000); } }
      return u; };
    const svgs = [...document.querySelectorAll("svg.curve")], NS = "http://www.w3.org/2000/svg";
    function el(name, attrs, parent) { const e = document.createElementNS(NS, name);
      Object.entries(attrs).forEach(([a, v]) => e.setAttribute(a, v)); parent.appendChild(e); return e; }
    svgs.forEach(svg => { const c = +svg.dataset.c, color = colors[c % colors.length];
      el("rect", {x: L, y: T, width: W - L - R, height: H - T - B, fill: "#fafafa", stroke: "#ccc"}, svg);
      [[hi, String(hi)], [0, "0"], [lo, String(lo)]].forEach(([v, t]) => { if (v < lo || v > hi) return;
        el("line", {x1: L, x2: W - R, y1: yOf(v), y2: yOf(v), stroke: v === 0 ? "#888" : "#e2e2e2", "stroke-dasharray": v === 0 ? "3 3" : ""}, svg);
        el("text", {x: L - 4, y: yOf(v) + 3, "font-size": 9, "text-anchor": "end"}, svg).textContent = t; });
      el("text", {x: L, y: H - 3, "font-size": 9}, svg).textContent = "start";
      el("text", {x: W - R, y: H - 3, "font-size": 9, "text-anchor": "end"}, svg).textContent = "end";
      el("polyline", {class: "line", fill: "none", stroke: color, "stroke-width": 2}, svg);
      for (let k = 0; k < NK; k++) {
        const h = el("circle", {class: "knot", r: 7, cx: xOf(pos[k] + 0.5), fill: "#fff", stroke: color, "stroke-width": 2.5,
                                tabindex: 0, role: "slider", "aria-valuemin": lo, "aria-valuemax": hi,
                                "aria-label": EDITOR.channels[c] + ", handle " + (k + 1) + " of " + NK}, svg);
        h.dataset.k = k; h.dataset.c = c;
      } });
    const handles = [...document.querySelectorAll("circle.knot")];
    function draw() {
      const u = controls();
      svgs.forEach(svg => { const c = +svg.dataset.c, pts = [];
        for (let s = 0; s < S; s++) pts.push(xOf(s) + "," + yOf(u[s][c]), xOf(s + 1) + "," + yOf(u[s][c]));
        svg.querySelector(".line").setAttribute("points", pts.join(" ")); });
      handles.forEach(h => { const v = knots[+h.dataset.k][+h.dataset.c];
        h.setAttribute("cy", yOf(v)); h.setAttribute("aria-valuenow", v.toFixed(2)); h.setAttribute("aria-valuetext", v.toFixed(2)); });
    }
    function set(k, c, v) { knots[k][c] = Math.round(100 * Math.min(hi, Math.max(lo, v))) / 100; draw(); preview(); }
    load = u => { base = u.map(r => r.slice()); knots = pos.map(p => EDITOR.channels.map((_, c) => at(base, p, c))); draw(); preview(); };
    let drag = null;
    function point(svg, ev) { const p = svg.createSVGPoint(); p.x = ev.clientX; p.y = ev.clientY; return p.matrixTransform(svg.getScreenCTM().inverse()); }
    svgs.forEach(svg => {
      svg.addEventListener("pointerdown", ev => {  // the handle nearest in time follows the pointer
        const q = point(svg, ev), c = +svg.dataset.c;
        let k = 0; pos.forEach((p, j) => { if (Math.abs(xOf(p + 0.5) - q.x) < Math.abs(xOf(pos[k] + 0.5) - q.x)) k = j; });
        drag = {svg, k, c}; svg.setPointerCapture(ev.pointerId); ev.preventDefault();
        handles.find(h => +h.dataset.k === k && +h.dataset.c === c).focus(); set(k, c, vOf(q.y)); });
      svg.addEventListener("pointermove", ev => { if (drag && drag.svg === svg) set(drag.k, drag.c, vOf(point(svg, ev).y)); });
      svg.addEventListener("pointerup", () => { drag = null; });
      svg.addEventListener("pointercancel", () => { drag = null; });
    });
    handles.forEach((h, i) => h.addEventListener("keydown", ev => {
      const k = +h.dataset.k, c = +h.dataset.c, v = knots[k][c];
      const moves = {ArrowUp: step, ArrowDown: -step, PageUp: 5 * step, PageDown: -5 * step};
      if (ev.key in moves) set(k, c, v + moves[ev.key]);
      else if (ev.key === "Home") set(k, c, lo); else if (ev.key === "End") set(k, c, hi);
      else if (ev.key === "ArrowRight" && i + 1 < handles.length) handles[i + 1].focus();
      else if (ev.key === "ArrowLeft" && i > 0) handles[i - 1].focus();
      else return;
      ev.preventDefault(); }));
    const first = EDITOR.start || START;
    document.getElementById("curve-reset").addEventListener("click", () => load(first));
    base = first.map(r => r.slice()); knots = pos.map(p => EDITOR.channels.map((_, c) => at(base, p, c))); draw();
  }
  if (EDITOR.kind === "point") {
    const svg = document.querySelector("#preview svg"), reach = EDITOR.reach;
    const toppings = JSON.parse(svg.dataset.toppings || "[]");
    const cand = svg.querySelector(".candidate"), ring = svg.querySelector(".ring");
    let point = START;
    controls = () => point;
    function place(x, y) {
      const n = Math.hypot(x, y); if (n > reach) { x *= reach / n; y *= reach / n; }
      x = Math.round(x * 100) / 100; y = Math.round(y * 100) / 100; point = [x, y];
      cand.setAttribute("cx", x); cand.setAttribute("cy", y); cand.setAttribute("visibility", "visible");
      let best = toppings[0], bd = Infinity;
      toppings.forEach(t => { const d = Math.hypot(t[0] - x, t[1] - y); if (d < bd) { bd = d; best = t; } });
      ring.setAttribute("cx", best[0]); ring.setAttribute("cy", best[1]); ring.setAttribute("visibility", "visible");
      document.getElementById("point-text").textContent = "the new topping is " + bd.toFixed(1) + " cm from the nearest one";
      summary.textContent = "";
    }
    function at(ev) { const p = svg.createSVGPoint(); p.x = ev.clientX; p.y = ev.clientY; const q = p.matrixTransform(svg.getScreenCTM().inverse()); place(q.x, -q.y); }
    let drag = false;
    svg.addEventListener("pointerdown", ev => { drag = true; at(ev); });
    svg.addEventListener("pointermove", ev => { if (drag) at(ev); });
    window.addEventListener("pointerup", () => { drag = false; });
    if (point) place(point[0], point[1]);
  }
  document.querySelectorAll("button.alt").forEach(b => b.addEventListener("click", () => load(JSON.parse(b.dataset.controls))));
  const submit = document.getElementById("submit");
  if (submit) submit.addEventListener("click", () => {
    const u = controls(); if (!u) { err.textContent = "place the topping first"; return; } send({controls: u});
  });
  window.editorControls = () => controls();
})();
""",
    needs_editor=True,
)

ORDER = Widget(
    "order",
    """
<div class="options">{% for pic in pictures %}<div class="option rankable" id="option-{{ loop.index0 }}" data-i="{{ loop.index0 }}">
<b class="letter">{{ letters[loop.index0] }}</b> <span class="rank" id="rank-{{ loop.index0 }}"></span><br>{{ pic|safe }}<br>
<button class="pick" data-i="{{ loop.index0 }}">{{ letters[loop.index0] }}</button></div>{% endfor %}</div>
<p>Click the letters from the best one to the worst one. Your order: <b id="order-text">none yet</b></p>
<button id="order-reset">Start again</button> <button class="primary" id="order-submit" disabled>Submit this order</button>
""",
    script="""
(() => {
  const order = [], n = document.querySelectorAll(".rankable").length, L = {{ letters|tojson }};
  const text = document.getElementById("order-text"), submit = document.getElementById("order-submit");
  function show() {
    text.textContent = order.length ? order.map(i => L[i]).join(" > ") : "none yet";
    document.querySelectorAll(".rank").forEach((s, i) => { const r = order.indexOf(i); s.textContent = r < 0 ? "" : "#" + (r + 1); });
    document.querySelectorAll("button.pick").forEach(b => { b.disabled = order.includes(+b.dataset.i); });
    submit.disabled = order.length !== n;
  }
  document.querySelectorAll("button.pick").forEach(b => b.addEventListener("click", () => {
    const i = +b.dataset.i; if (!order.includes(i)) order.push(i); if (order.length === n - 1) {
      for (let j = 0; j < n; j++) if (!order.includes(j)) order.push(j); } show(); }));
  document.getElementById("order-reset").addEventListener("click", () => { order.length = 0; show(); });
  submit.addEventListener("click", () => send({order: order.slice()}));
  show();
})();
""",
)


def widget_of(interaction) -> Widget:
    """The widget an interaction type names (its ``widget``: a :class:`Widget` or a
    ``"module:attr"`` reference to one)."""
    ref = getattr(interaction, "widget", None)
    widget = load_entry_point(ref) if isinstance(ref, str) else ref
    if not isinstance(widget, Widget):
        raise ConfigurationError(f"the {interaction.name} type's widget {ref!r} is not a teach.widgets.Widget")
    return widget
