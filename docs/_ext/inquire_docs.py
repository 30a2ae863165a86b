"""Pages generated from the code itself, so they cannot fall behind it.

- ``.. inquire-cli::`` renders every subcommand of ``inquire-opt`` (and their own
  subcommands) from :func:`inquire_opt.cli.parser.build_parser`: the description, the
  usage line and a table of every option with its help and default, as ``--help`` prints it;
- ``.. inquire-options:: KIND`` renders the options a plugin of KIND accepts, read from the
  registered classes (``domains``, ``teachers``, ``solvers``, ``beliefs``, ``agents``,
  ``agent-options``, ``acquisitions``);
- ``.. auc-table:: PATH`` renders one metric of a folder's ``auc.csv`` (``:metric:``,
  default distance) as a table, each cell "ours (paper)" where the paper's value stands
  beside it, so a results page shows the numbers of the files themselves.

No new dependency: docutils nodes built by hand.
"""

from __future__ import annotations

import argparse
import csv
import inspect
import sys
from pathlib import Path

from docutils import nodes
from docutils.parsers.rst import Directive, directives


def _table(header: list[str], rows: list[list[object]], widths: list[int] | None = None) -> nodes.table:
    """A docutils table; a cell is text (a paragraph) or a node."""
    table = nodes.table()
    group = nodes.tgroup(cols=len(header))
    table += group
    for w in widths or [1] * len(header):
        group += nodes.colspec(colwidth=w)

    def row(cells) -> nodes.row:
        out = nodes.row()
        for cell in cells:
            entry = nodes.entry()
            entry += cell if isinstance(cell, nodes.Node) else nodes.paragraph(text=str(cell))
            out += entry
        return out

    head = nodes.thead()
    head += row(header)
    group += head
    body = nodes.tbody()
    for r in rows:
        body += row(r)
    group += body
    return table


def _literal(text: str) -> nodes.paragraph:
    para = nodes.paragraph()
    para += nodes.literal(text=text)
    return para


def _section(document, ident: str, title: str) -> nodes.section:
    section = nodes.section(ids=[nodes.make_id(ident)], names=[nodes.fully_normalize_name(ident)])
    section += nodes.title(text=title)
    document.note_implicit_target(section)
    return section


# ----------------------------------------------------------------- the command line


def _subcommands(parser: argparse.ArgumentParser, prefix: str):
    """(full name, parser) of every subcommand below ``parser``, depth first."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                full = f"{prefix} {name}".strip()
                yield full, sub
                yield from _subcommands(sub, full)


def _option_rows(parser: argparse.ArgumentParser) -> list[list[object]]:
    formatter = parser._get_formatter()
    rows = []
    for action in parser._actions:
        if isinstance(action, (argparse._HelpAction, argparse._SubParsersAction)):
            continue
        if action.option_strings:
            flags = ", ".join(action.option_strings)
            if action.nargs != 0:
                flags += " " + formatter._format_args(action, formatter._get_default_metavar_for_optional(action))
        else:
            flags = formatter._format_args(action, formatter._get_default_metavar_for_positional(action))
        text = formatter._expand_help(action) if action.help else ""
        rows.append([_literal(flags), text])
    return rows


class CliDirective(Directive):
    """Every subcommand of ``inquire-opt``, from the parser the program uses."""

    has_content = False

    def run(self):
        from inquire_opt.cli.parser import build_parser

        document = self.state.document
        parser = build_parser()
        out = []
        for full, sub in _subcommands(parser, ""):
            section = _section(document, f"cli-{full.replace(' ', '-')}", f"inquire-opt {full}")
            if sub.description:
                section += nodes.paragraph(text=sub.description)
            usage = sub.format_usage().strip()
            section += nodes.literal_block(usage, usage)
            rows = _option_rows(sub)
            if rows:
                section += _table(["option", "what it sets"], rows, [3, 7])
            out.append(section)
        return out


# ----------------------------------------------------------------- plugin options


def _signature_rows(cls, skip=("self", "domain", "w_star", "trusted")) -> list[list[object]]:
    rows = []
    for name, p in inspect.signature(cls.__init__).parameters.items():
        if name in skip or p.kind in (p.VAR_KEYWORD, p.VAR_POSITIONAL):
            continue
        default = "(required)" if p.default is p.empty else repr(p.default)
        rows.append([_literal(name), _literal(default)])
    return rows


def _summary(obj) -> str:
    """The first paragraph of a class's own docstring, else of its module's."""
    doc = obj.__dict__.get("__doc__") if isinstance(obj, type) else None
    if not doc and isinstance(obj, type):
        doc = sys.modules[obj.__module__].__doc__
    doc = inspect.cleandoc(doc or "")
    return doc.split("\n\n", 1)[0].replace("\n", " ")


class OptionsDirective(Directive):
    """The options the registered plugins of one kind accept."""

    required_arguments = 1
    has_content = False

    def _text(self, text: str) -> nodes.paragraph:
        """``text`` as a paragraph of inline rst (a docstring's literals and emphasis)."""
        para = nodes.paragraph()
        inline, messages = self.state.inline_text(text, self.lineno)
        para += inline
        para += messages
        return para

    def run(self):
        kind = self.arguments[0]
        make = getattr(self, "_" + kind.replace("-", "_"), None)
        if make is None:
            raise self.error(f"inquire-options: unknown kind {kind!r}")
        return make()

    def _per_plugin(self, registry, rows_of) -> list[nodes.Node]:
        document = self.state.document
        out = []
        for name in registry.names():
            cls = registry.get(name)
            section = _section(document, f"option-{registry.kind}-{name}", name)
            section += self._text(f"{_summary(cls)} (``{cls.__module__}.{cls.__qualname__}``)")
            rows = rows_of(cls)
            if rows:
                section += _table(["option", "default"], rows, [4, 6])
            else:
                section += nodes.paragraph(text="No options.")
            out.append(section)
        return out

    def _domains(self):
        from inquire_opt.core.domain import DOMAINS

        return self._per_plugin(DOMAINS, _signature_rows)

    def _teachers(self):
        from inquire_opt.core.teacher import TEACHERS

        return self._per_plugin(TEACHERS, _signature_rows)

    def _solvers(self):
        from inquire_opt.learning.weight_solvers import SOLVERS

        return self._per_plugin(SOLVERS, lambda c: [[_literal(k), _literal(repr(v))] for k, v in c.options.items()])

    def _beliefs(self):
        from inquire_opt.learning.beliefs import BELIEFS

        return self._per_plugin(BELIEFS, lambda c: [[_literal(k), _literal(repr(v))] for k, v in c.options.items()])

    def _acquisitions(self):
        from inquire_opt.acquisition.base import ACQUISITIONS

        rows = [[_literal(n), self._text(_summary(type(ACQUISITIONS.get(n))))] for n in ACQUISITIONS.names()]
        return [_table(["name", "what it scores"], rows, [3, 7])]

    def _agents(self):
        from inquire_opt.core.interactions import INTERACTIONS
        from inquire_opt.learning.agents import AGENTS

        rows = []
        for name in AGENTS.names():
            spec = AGENTS.get(name)
            types = "every type offered" if spec.interactions is None else ", ".join(spec.interactions)
            options = ", ".join(f"{k}={v!r}" for k, v in dict(spec.options).items())
            rows.append(
                [
                    _literal(name),
                    types,
                    "yes" if spec.weighted else "",
                    self._text(spec.description),
                    _literal(options) if options else "",
                ]
            )
        for name in INTERACTIONS.names():
            kind = INTERACTIONS.get(name)
            rows.append([_literal(kind.agent_name), name, "", f"asks only {name} queries", ""])
        return [_table(["agent", "asks", "cost-weighted (Eq. 10)", "what it is", "its options"], rows, [3, 3, 2, 6, 3])]

    def _agent_options(self):
        import dataclasses

        from inquire_opt.core.interactions import INTERACTIONS
        from inquire_opt.learning.agent_options import OPTION_GROUPS

        rows = [
            [_literal(f.name), f"every agent (in its {cls.__name__})", _literal(repr(f.default))]
            for cls in OPTION_GROUPS.values()
            for f in dataclasses.fields(cls)
            if f.name != "workspace"
        ]
        for name in INTERACTIONS.names():
            kind = INTERACTIONS.get(name)
            parameters = inspect.signature(type(kind).__init__).parameters
            for option, parameter in kind.learner_options.items():
                p = parameters.get(parameter)
                default = "" if p is None or p.default is p.empty else _literal(repr(p.default))
                rows.append([_literal(option), f"agents asking {name} queries", default])
        return [_table(["agent option", "taken by", "default"], rows, [4, 4, 3])]


# ----------------------------------------------------------------- result tables


class AucTable(Directive):
    """One metric of an ``auc.csv``: a row per agent, a column per condition (and the mean
    over the paper's columns), "ours (paper)" where the file gives the paper's value."""

    required_arguments = 1
    option_spec = {"metric": directives.unchanged, "conditions": directives.unchanged}
    has_content = False

    def run(self):
        env = self.state.document.settings.env
        source = Path(env.doc2path(env.docname)).parent
        path = (source / self.arguments[0]).resolve()
        env.note_dependency(str(path))
        metric = self.options.get("metric", "distance")
        with path.open(newline="", encoding="utf-8") as f:
            rows = [r for r in csv.DictReader(f) if r["metric"] == metric]
        if not rows:
            raise self.error(f"auc-table: no {metric!r} rows in {path}")
        conditions = list(dict.fromkeys(r["condition"] for r in rows))
        if "conditions" in self.options:
            conditions = [c.strip() for c in self.options["conditions"].split(",")]
        agents = list(dict.fromkeys(r["agent"] for r in rows))
        cells = {(r["condition"], r["agent"]): r for r in rows}
        body = []
        for agent in agents:
            line = [_literal(agent)]
            for cond in conditions:
                r = cells.get((cond, agent))
                if r is None or not r["value"]:
                    line.append("")
                    continue
                text = f"{float(r['value']):.2f}"
                if r["paper"]:
                    text += f" ({float(r['paper']):.2f})"
                line.append(text)
            body.append(line)
        return [_table(["agent"] + [c.replace("_", " ") for c in conditions], body)]


def setup(app):
    app.add_directive("inquire-cli", CliDirective)
    app.add_directive("inquire-options", OptionsDirective)
    app.add_directive("auc-table", AucTable)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
