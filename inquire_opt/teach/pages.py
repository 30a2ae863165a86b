"""The study app's pages: Jinja2 templates (autoescaped; the pictures are SVG or <img>
markup that :mod:`inquire_opt.teach.draw` builds from numbers) and the page's script.  The
question card itself is the interaction type's widget (:mod:`inquire_opt.teach.widgets`)."""

from __future__ import annotations

from jinja2 import DictLoader, Environment, select_autoescape

__all__ = ["templates"]


_BASE = """<!doctype html>
<html lang="en"><head><meta charset="utf-8"><link rel="icon" href="/favicon.ico" type="image/svg+xml"><title>{% block title %}Teach the robot{% endblock %}</title>
<meta name="viewport" content="width=device-width, initial-scale=1">
<style>
body{font-family:system-ui,sans-serif;margin:0;background:#f4f4f6;color:#222}
header{background:#234;color:#fff;padding:10px 18px;display:flex;justify-content:space-between;align-items:center}
main{display:flex;gap:18px;padding:14px 18px;flex-wrap:wrap}
.card{background:#fff;border-radius:8px;padding:12px;box-shadow:0 1px 3px #0002;box-sizing:border-box;max-width:100%}
.ask{flex:3;min-width:min(420px,100%)}.belief{flex:1;min-width:min(320px,100%)}
.progressbar{height:6px;background:#dde}.progressbar div{height:6px;background:#2a6}
.option svg,.option img{max-width:100%;height:auto}
@media (max-width:600px){main{padding:8px;gap:8px}header{flex-direction:column;align-items:flex-start;gap:4px}.card{padding:8px}.options{gap:6px}}
.options{display:flex;gap:14px;flex-wrap:wrap}.option{text-align:center}
button{font-size:15px;padding:7px 14px;margin:6px 4px;border-radius:6px;border:1px solid #567;background:#eef;cursor:pointer}
button.primary{background:#2a6;color:#fff;border-color:#185}
button:disabled{opacity:.4;cursor:not-allowed} .loading .ask button,.sending .ask button{pointer-events:none;opacity:.45} button.skip{background:#fff;color:#555;border-color:#aaa}
.choices{margin-top:8px} .hint{font-size:12px;color:#777;margin:2px 4px} .text{white-space:pre-line;max-width:60em} b.letter{font-size:16px}
.error{color:#b00;font-weight:bold;min-height:1.2em}.prompt{font-size:18px;margin:4px 0 10px}
table.sliders td{padding:0 2px;text-align:center;font-size:11px} input[type=range]{width:70px}
.vertical input[type=range]{writing-mode:vertical-lr;direction:rtl;width:18px;height:80px}
.spinner{width:28px;height:28px;border:4px solid #ccd;border-top-color:#234;border-radius:50%;animation:spin 1s linear infinite;display:inline-block;vertical-align:middle}
@keyframes spin{to{transform:rotate(360deg)}} .alts{display:flex;gap:8px;flex-wrap:wrap} .alts .option{transform:scale(0.9)}
table.list td,table.list th{padding:3px 8px;border-bottom:1px solid #ddd;font-size:13px}
.belief svg.curves,.belief img,.belief svg.pizza{max-width:100%;height:auto}
</style></head><body>{% block body %}{% endblock %}</body></html>"""

_QUERY = """{% extends "base" %}{% block body %}
<header><b>Teach the robot ({{ domain }})</b>
<span id="progress">Question {{ k }} of {{ total }} &middot; <span id="remaining">{{ remaining }}</span> more after this one</span></header>
<div class="progressbar" id="progressbar" role="progressbar" aria-valuemin="0" aria-valuemax="{{ total }}" aria-valuenow="{{ k - 1 }}"><div style="width:{{ (100 * (k - 1) / total)|round(1) }}%"></div></div>
<main id="query" class="loading" data-k="{{ k }}" data-interaction="{{ name }}" data-fingerprint="{{ fingerprint }}">
<section class="card ask">
<p class="prompt" id="prompt">{{ prompt }}</p>
{{ widget_html|safe }}
<p><button id="skip" class="skip" data-answer='{"skip": true}'>Skip this question</button></p>
<p class="error" id="error"></p>
</section>
{% if show_belief %}<section class="card belief" id="belief"><h3>What the robot believes</h3>
<p>Learned weights (green: wants more of it, red: less):</p>{{ bars|safe }}
<p>Its best trajectory among the candidates so far:</p><div id="best">{{ best|safe }}</div>
<p style="font-size:12px;color:#666">answered {{ k - 1 }} of {{ total }}</p></section>{% endif %}
</main>
<script>
const BASE = {{ base|tojson }}, K = {{ k }}, EDITOR = {{ editor|tojson }};
const err = document.getElementById("error");
const card = document.getElementById("query");
// the answer buttons wait for every picture (the lander's animations load after the page)
Promise.all([...card.querySelectorAll("img")].map(im => im.complete ? null :
  new Promise(done => { im.addEventListener("load", done); im.addEventListener("error", done); })))
  .then(() => { card.classList.remove("loading"); document.body.dataset.ready = "1"; });
async function send(payload) {
  if (card.classList.contains("loading") || card.classList.contains("sending")) return;  // not yet, or in flight
  payload.query = K; err.textContent = ""; card.classList.add("sending");
  let r = null, j = {};
  try { r = await fetch(BASE + "/answer", {method: "POST", headers: {"Content-Type": "application/json"}, body: JSON.stringify(payload)});
        try { j = await r.json(); } catch (e) {} } catch (e) {}
  if (!r || !r.ok) { card.classList.remove("sending"); err.textContent = j.error || (r ? "refused (" + r.status + ")" : "the answer did not reach the server; try again"); return; }
  document.body.dataset.sent = "1"; location.reload();
}
document.querySelectorAll("[data-answer]").forEach(b => b.addEventListener("click", () => send(JSON.parse(b.dataset.answer))));
// keyboard: 1, 2, ... press the choice buttons in order (a person answering many comparisons)
document.addEventListener("keydown", ev => {
  if (ev.target.tagName === "INPUT" || ev.ctrlKey || ev.metaKey || ev.altKey) return;
  const choices = [...document.querySelectorAll("button.choice")], n = parseInt(ev.key, 10);
  if (n >= 1 && n <= choices.length) { ev.preventDefault(); choices[n - 1].click(); }
});
function controls() {
  if (EDITOR.kind === "point") return window.POINT || null;
  const u = []; for (let s = 0; s < EDITOR.segments; s++) u.push(EDITOR.channels.map(() => 0));
  document.querySelectorAll("input.u").forEach(i => { u[+i.name.split("-")[1]][+i.name.split("-")[2]] = parseFloat(i.value); });
  return u;
}
let timer = null;
function preview() {
  clearTimeout(timer);
  timer = setTimeout(async () => {
    const r = await fetch(BASE + "/preview", {method: "POST", headers: {"Content-Type": "application/json"}, body: JSON.stringify({query: K, controls: controls()})});
    const j = await r.json();
    if (!r.ok) { err.textContent = j.error; return; }
    document.getElementById("preview").innerHTML = j.html; document.getElementById("preview-summary").textContent = j.summary;
    document.body.dataset.previews = String(1 + (+document.body.dataset.previews || 0));
  }, 200);
}
if (EDITOR && EDITOR.kind === "sliders") {
  document.querySelectorAll("input.u").forEach(i => i.addEventListener("input", preview));
  document.querySelectorAll("button.alt").forEach(b => b.addEventListener("click", () => {
    const u = JSON.parse(b.dataset.controls);
    document.querySelectorAll("input.u").forEach(i => { i.value = u[+i.name.split("-")[1]][+i.name.split("-")[2]]; });
    preview();
  }));
}
if (EDITOR && EDITOR.kind === "point") {
  const svg = document.querySelector("#preview svg"), reach = EDITOR.reach;
  const toppings = JSON.parse(svg.dataset.toppings || "[]");
  const cand = svg.querySelector(".candidate"), ring = svg.querySelector(".ring");
  window.POINT = {{ start|tojson }};
  function place(x, y) {
    const n = Math.hypot(x, y); if (n > reach) { x *= reach / n; y *= reach / n; }
    x = Math.round(x * 100) / 100; y = Math.round(y * 100) / 100; window.POINT = [x, y];
    cand.setAttribute("cx", x); cand.setAttribute("cy", y); cand.setAttribute("visibility", "visible");
    let best = toppings[0], bd = Infinity;
    toppings.forEach(t => { const d = Math.hypot(t[0] - x, t[1] - y); if (d < bd) { bd = d; best = t; } });
    ring.setAttribute("cx", best[0]); ring.setAttribute("cy", best[1]); ring.setAttribute("visibility", "visible");
    document.getElementById("point-text").textContent = "topping at (" + x.toFixed(1) + ", " + y.toFixed(1) + ") cm, " + bd.toFixed(1) + " cm from the nearest";
    document.getElementById("preview-summary").textContent = "";
  }
  function at(ev) { const p = svg.createSVGPoint(); p.x = ev.clientX; p.y = ev.clientY; const q = p.matrixTransform(svg.getScreenCTM().inverse()); place(q.x, -q.y); }
  let drag = false;
  svg.addEventListener("pointerdown", ev => { drag = true; at(ev); });
  svg.addEventListener("pointermove", ev => { if (drag) at(ev); });
  window.addEventListener("pointerup", () => { drag = false; });
  if (window.POINT) place(window.POINT[0], window.POINT[1]);
}
const submit = document.getElementById("submit");
if (submit) submit.addEventListener("click", () => {
  const u = controls(); if (!u) { err.textContent = "place the topping first"; return; } send({controls: u});
});
</script>{% if widget_script %}<script>{{ widget_script|safe }}</script>{% endif %}{% endblock %}"""

_WAIT = """{% extends "base" %}{% block body %}
<header><b>Teach the robot</b><span>{{ answered }} of {{ total }} answered</span></header>
<main><section class="card ask" id="waiting">
{% if error %}<p class="error" id="failed">This session stopped with an error: {{ error }}. Please tell the researcher.</p>
{% elif done %}<h2 id="finished">Thank you: all {{ total }} questions answered.</h2>
<div class="text" id="thanks">{{ thanks }}</div>
{% if completion_code %}<p>Your completion code: <b id="completion-code">{{ completion_code }}</b></p>{% endif %}
<p>You can close this page.</p>
{% else %}<p><span class="spinner"></span> The robot is thinking: <span id="phase">{{ phase }}</span>...</p>
<script>
const BASE = {{ base|tojson }};
async function poll() {
  try { const r = await fetch(BASE + "/status"); const j = await r.json();
    document.getElementById("phase").textContent = j.phase;
    if (j.ready || j.done || j.error) { location.reload(); return; } } catch (e) {}
  setTimeout(poll, 300);
}
setTimeout(poll, 300);
</script>{% endif %}</section></main>{% endblock %}"""

_RESEARCHER = """{% extends "base" %}{% block title %}Study {{ study }}{% endblock %}{% block body %}
<header><b>Study {{ study }} (researcher view)</b><span>{{ config.domain }}, K = {{ config.n_queries }},
N = {{ config.n_trajectories }}, M = {{ config.n_weights }}, seed {{ config.seed }}</span></header>
<main><section class="card ask"><h3>Sessions</h3>
<table class="list" id="sessions"><tr><th>run</th><th>label</th><th>agent</th><th>answered</th><th>state</th><th>participant link</th></tr>
{% for s in sessions %}<tr class="session"><td>{{ s.run }}</td><td>{{ s.label }}</td><td>{{ s.agent }}</td>
<td>{{ s.answered }} / {{ config.n_queries }}</td><td>{{ s.state }}</td><td><a href="{{ s.link }}">{{ s.link }}</a></td></tr>{% endfor %}</table>
<form method="post" action="{{ base }}/sessions"><input name="label" placeholder="label (optional)">
<button class="primary" id="new-session">New participant session</button></form>
<p>Costs: {{ config.costs }}; agents: {{ config.agents|join(", ") }}. Export with <code>inquire-opt teach export {{ study }}</code>.</p>
</section></main>{% endblock %}"""

_CONSENT = """{% extends "base" %}{% block body %}
<header><b>Teach the robot</b><span>{{ total }} questions</span></header>
<main><section class="card ask" id="consent">
<h2>Before you start</h2>
<div class="text" id="instructions">{{ instructions }}</div>
<h3>Consent</h3>
<div class="text" id="consent-text">{{ consent }}</div>
<form method="post" action="{{ base }}/consent"><button class="primary" id="agree">I agree: start</button></form>
</section></main>{% endblock %}"""

_INDEX = """{% extends "base" %}{% block body %}<header><b>inquire-opt teach</b></header>
<main><section class="card ask"><p>Open the session link the researcher gave you.</p></section></main>{% endblock %}"""

templates = Environment(loader=DictLoader({"base": _BASE, "query": _QUERY, "wait": _WAIT, "researcher": _RESEARCHER,
                                           "index": _INDEX, "consent": _CONSENT}), autoescape=select_autoescape(default=True))
