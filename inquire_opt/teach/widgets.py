"""How a person answers a kind of question in the study app: widgets, named by the types.

A widget is a Jinja2 template for the question's card and an optional script; an
interaction type names its widget (:attr:`InteractionType.widget`, a ``"module:attr"``
reference, so a plugin type can ship its own) and checks what the widget sends back
(:meth:`InteractionType.parse_answer`).  Widgets know forms of answer, not types:

- ``CHOICE``: the shown trajectories (lettered A, B, ... when several) and one button per
  choice, labelled by :meth:`InteractionType.choice_labels`; sends ``{"choice": i}``.  The
  generic default, used by preferences, binary feedback, weak preferences and any type
  with a finite choice set;
- ``EDITOR``: a trajectory made by the person, with the domain's editor (sliders, the
  pizza's point) or by picking among alternatives; sends ``{"controls": ...}`` or
  ``{"alternative": i}``.  For demonstrations (from the start state) and corrections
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


CHOICE = Widget("choice", """
<div class="options">{% for pic in pictures %}<div class="option" id="option-{{ loop.index0 }}">
{% if pictures|length > 1 %}<b class="letter">{{ letters[loop.index0] }}</b><br>{% endif %}{{ pic|safe }}</div>{% endfor %}</div>
<div class="choices">{% for label in labels %}<button class="primary choice" id="choice-{{ loop.index0 }}"
 data-answer='{"choice": {{ loop.index0 }}}' title="key {{ loop.index }}">{{ label }}</button>{% endfor %}</div>
<p class="hint">Keys 1{% if labels|length > 1 %} to {{ labels|length }}{% endif %} answer too.</p>
""")

EDITOR = Widget("editor", """
{% if editor %}
<div class="options">
{% if interaction.edits_shown %}<div class="option"><b>shown</b><br>{{ pictures[0]|safe }}</div>{% else %}
<div class="option"><b>start</b><br>{{ state_picture|safe }}</div>{% endif %}
<div class="option"><b>yours</b> (preview)<br><div id="preview">{{ preview|safe }}</div><div id="preview-summary">{{ summary }}</div></div>
</div>
{% if editor.kind == "sliders" %}
<p>Controls: one slider per segment ({{ editor.segments }} segments, each held for a while), values in [-1, 1].</p>
<table class="sliders vertical" id="sliders">{% for c in editor.channels %}{% set ci = loop.index0 %}<tr><td>{{ c }}</td>
{% for s in range(editor.segments) %}<td><input type="range" class="u" name="u-{{ s }}-{{ ci }}" min="{{ editor.low }}"
max="{{ editor.high }}" step="{{ editor.step }}" value="{{ start[s][ci] }}" aria-label="{{ c }} segment {{ s + 1 }}"></td>{% endfor %}</tr>{% endfor %}</table>
{% else %}<p>Click or drag on the pizza to place the new topping (green). <span id="point-text"></span></p>{% endif %}
{% if alternatives %}<p>Or start from a nearby alternative:</p><div class="alts">{% for alt in alternatives %}
<div class="option">{{ alt.picture|safe }}<br><button class="alt" data-controls='{{ alt.controls }}'>start from this</button></div>{% endfor %}</div>{% endif %}
<button class="primary" id="submit">Submit {{ interaction.label or interaction.name }}</button>
{% else %}
{% if interaction.edits_shown %}<div class="options"><div class="option"><b>shown</b><br>{{ pictures[0]|safe }}</div></div>
<p>Pick the alternative that does the task better than the one shown:</p>{% endif %}
<div class="options">{% for alt in alternatives %}<div class="option">{{ alt.picture|safe }}<br>
<button class="primary" data-answer='{"alternative": {{ loop.index0 }}}'>pick this one</button></div>{% endfor %}</div>
{% endif %}
""", needs_editor=True)

ORDER = Widget("order", """
<div class="options">{% for pic in pictures %}<div class="option rankable" id="option-{{ loop.index0 }}" data-i="{{ loop.index0 }}">
<b class="letter">{{ letters[loop.index0] }}</b> <span class="rank" id="rank-{{ loop.index0 }}"></span><br>{{ pic|safe }}<br>
<button class="pick" data-i="{{ loop.index0 }}">{{ letters[loop.index0] }}</button></div>{% endfor %}</div>
<p>Click the trajectories from the best to the worst. Your order: <b id="order-text">none yet</b></p>
<button id="order-reset">Start again</button> <button class="primary" id="order-submit" disabled>Submit this order</button>
""", script="""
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
""")


def widget_of(interaction) -> Widget:
    """The widget an interaction type names (its ``widget``: a :class:`Widget` or a
    ``"module:attr"`` reference to one)."""
    ref = getattr(interaction, "widget", None)
    widget = load_entry_point(ref) if isinstance(ref, str) else ref
    if not isinstance(widget, Widget):
        raise ConfigurationError(f"the {interaction.name} type's widget {ref!r} is not a teach.widgets.Widget")
    return widget
