"""The study app's pages: Jinja2 templates (autoescaped; the pictures are SVG or <img>
markup that :mod:`inquire_opt.teach.draw` builds from numbers) and the page's script.  The
question card itself is the interaction type's widget (:mod:`inquire_opt.teach.widgets`)."""

from __future__ import annotations

import base64

from jinja2 import DictLoader, Environment, select_autoescape

from inquire_opt.teach.texts import FAVICON

__all__ = ["templates"]


_BASE = """<!doctype html>
<html lang="en"><head><meta charset="utf-8"><link rel="icon" href="{{ favicon }}" type="image/svg+xml"><title>{% block title %}Teach the robot{% endblock %}</title>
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
.practice-note{background:#fff6d5;border:1px solid #e0c060;border-radius:6px;padding:6px 10px}
.curve-editor{display:flex;flex-wrap:wrap;gap:4px 14px}.curve-row{flex:1 1 300px;max-width:420px}
.curve-label{font-size:13px;font-weight:bold} svg.curve{width:100%;height:auto;touch-action:none;display:block}
svg.curve circle.knot{cursor:ns-resize} svg.curve circle.knot:focus{outline:none;stroke-width:4;fill:#ffe} table.example td{vertical-align:top;padding:4px 10px 4px 0}
.vertical input[type=range]{writing-mode:vertical-lr;direction:rtl;width:18px;height:80px}
.spinner{width:28px;height:28px;border:4px solid #ccd;border-top-color:#234;border-radius:50%;animation:spin 1s linear infinite;display:inline-block;vertical-align:middle}
@keyframes spin{to{transform:rotate(360deg)}} .alts{display:flex;gap:8px;flex-wrap:wrap} .alts .option{transform:scale(0.9)}
table.list td,table.list th{padding:3px 8px;border-bottom:1px solid #ddd;font-size:13px}
.belief svg.curves,.belief img,.belief svg.pizza{max-width:100%;height:auto}
</style></head><body>{% block body %}{% endblock %}</body></html>"""

_QUERY = """{% extends "base" %}{% block body %}
<header><b>Teach the robot{% if title %}: {{ title }}{% endif %}</b>
{% if practice %}<span id="progress">Practice question &middot; then {{ total }} questions</span>
{% else %}<span id="progress">Question {{ k }} of {{ total }} &middot; <span id="remaining">{{ remaining }}</span> more after this one</span>{% endif %}</header>
<div class="progressbar" id="progressbar" role="progressbar" aria-valuemin="0" aria-valuemax="{{ total }}" aria-valuenow="{{ [k - 1, 0]|max }}"><div style="width:{{ (100 * ([k - 1, 0]|max) / total)|round(1) }}%"></div></div>
<main id="query" class="loading{% if practice %} practice{% endif %}" data-k="{{ k }}" data-interaction="{{ name }}" data-fingerprint="{{ fingerprint }}">
<section class="card ask">
{% if practice %}<p class="practice-note" id="practice-note"><b>Practice.</b> This question does not count: it shows how
questions work. Answer it as you would a real one; the real questions start after it.</p>{% endif %}
<p class="prompt" id="prompt">{{ prompt }}</p>
{{ widget_html|safe }}
<p><button id="skip" class="skip" data-answer='{"skip": true}'>Skip this question</button></p>
<p class="error" id="error" role="alert"></p>
</section>
{% if show_belief %}<section class="card belief" id="belief"><h3>What the robot believes</h3>
<p>How much it thinks each thing matters to you (green: more of it is better, red: less of it):</p>{{ bars|safe }}
<p>Its best try so far:</p><div id="best">{{ best|safe }}</div>
<p style="font-size:12px;color:#666">{% if practice %}the practice question teaches it nothing{% else %}answered {{ k - 1 }} of {{ total }}{% endif %}</p></section>{% endif %}
</main>
<script>
const BASE = {{ base|tojson }}, K = {{ k }}, EDITOR = {{ editor|tojson }}, START = {{ start|tojson }};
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
{% if example %}<h3>An example</h3><div id="example">{{ example|safe }}</div>{% endif %}
{% if practice %}<p id="practice-first">You will answer one practice question first; it does not count.</p>{% endif %}
<h3>Consent</h3>
<div class="text" id="consent-text">{{ consent }}</div>
<form method="post" action="{{ base }}/consent"><button class="primary" id="agree">I agree: start</button></form>
</section></main>{% endblock %}"""

_INDEX = """{% extends "base" %}{% block body %}<header><b>inquire-opt teach</b></header>
<main><section class="card ask"><p>Open the session link the researcher gave you.</p></section></main>{% endblock %}"""

templates = Environment(
    loader=DictLoader(
        {"base": _BASE, "query": _QUERY, "wait": _WAIT, "researcher": _RESEARCHER, "index": _INDEX, "consent": _CONSENT}
    ),
    autoescape=select_autoescape(default=True),
)
#: the icon inline, so that no page asks for /favicon.ico (which a reverse proxy on a path would not route)
templates.globals["favicon"] = "data:image/svg+xml;base64," + base64.b64encode(FAVICON).decode("ascii")
