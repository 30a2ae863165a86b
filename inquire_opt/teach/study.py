"""Studies, sessions and answers in SQLite (WAL): the study app's only state on disk.

A study is a name, an :class:`~inquire_opt.running.config.ExperimentConfig` (domain,
agents, N, M, K, costs, seed, ...; its teacher is ``"person"``) and a researcher token.
A session is one participant: an unguessable token (``secrets.token_urlsafe``), the run
index it plays (run r of task 0, so the participants of a study are the runs of an
experiment), and its agent (between subjects: the study's agents in turn or balanced, see
:func:`assign_agent`).
Every answer is one row, committed before the next query is computed or shown;
a session is resumed by replaying its answers from the seed (the learner's draws are
seeded, so the replay reaches the same next query).

Tables::

    studies  (name, config JSON, researcher token, created)
    sessions (token, study, run, agent, label, created, finished, records JSON, timing JSON, withdrawn)
    answers  (token, k, interaction, answer JSON, ready_at, viewed_at, answered_at)
    shown    (token, k, ready_at, viewed_at): when query k was first ready and first seen
    texts    (study, texts JSON): the researcher's consent, instructions, thank-you text,
             completion code and whether to hide what the robot believes
    consents (token, at): when the participant agreed (the questions start after it)
    practice (token, interaction, answer JSON, viewed_at, answered_at): the practice question's
             answer, apart from the answers the learner reads (:mod:`inquire_opt.teach.practice`)
    designs  (study, design JSON): how sessions get their agents (``assignment``: ``"rotate"``,
             the agents in turn, or ``"balanced"``, a seeded permutation of the agents in every
             block of as many sessions) and the study file it was made from

A session the researcher withdraws keeps its row and answers (``withdrawn`` set: its link
answers nothing more, the export leaves it out); a deleted one is gone with its answers.
One database may hold several studies, each with its own researcher token.
"""

from __future__ import annotations

import json
import secrets
import sqlite3
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from inquire_opt._io import jsonable
from inquire_opt.core.teacher import TEACHERS
from inquire_opt.errors import ConfigurationError
from inquire_opt.running.config import ExperimentConfig
from inquire_opt.running.seeds import SeedKey, rng_for

__all__ = ["Store", "SessionRow", "study_config", "new_token", "config_changes", "assign_agent", "ASSIGNMENTS"]

_SCHEMA = """
CREATE TABLE IF NOT EXISTS studies (name TEXT PRIMARY KEY, config TEXT NOT NULL, researcher_token TEXT NOT NULL UNIQUE,
                                    created REAL NOT NULL);
CREATE TABLE IF NOT EXISTS sessions (token TEXT PRIMARY KEY, study TEXT NOT NULL REFERENCES studies(name),
                                     run INTEGER NOT NULL, agent TEXT NOT NULL, label TEXT NOT NULL DEFAULT '',
                                     created REAL NOT NULL, finished REAL, records TEXT, timing TEXT,
                                     UNIQUE (study, run));
CREATE TABLE IF NOT EXISTS answers (token TEXT NOT NULL REFERENCES sessions(token), k INTEGER NOT NULL,
                                    interaction TEXT NOT NULL, answer TEXT NOT NULL, ready_at REAL,
                                    viewed_at REAL, answered_at REAL NOT NULL, PRIMARY KEY (token, k));
CREATE TABLE IF NOT EXISTS shown (token TEXT NOT NULL, k INTEGER NOT NULL, ready_at REAL, viewed_at REAL,
                                  PRIMARY KEY (token, k));
CREATE TABLE IF NOT EXISTS texts (study TEXT PRIMARY KEY REFERENCES studies(name), texts TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS consents (token TEXT PRIMARY KEY REFERENCES sessions(token), at REAL NOT NULL);
CREATE TABLE IF NOT EXISTS practice (token TEXT PRIMARY KEY REFERENCES sessions(token), interaction TEXT NOT NULL,
                                     answer TEXT NOT NULL, viewed_at REAL, answered_at REAL NOT NULL);
CREATE TABLE IF NOT EXISTS designs (study TEXT PRIMARY KEY REFERENCES studies(name), design TEXT NOT NULL);
"""

# a study's teacher is a person: the app hands each session its PersonTeacher (ExperimentConfig
# checks a teacher's name and options against the registry)
if "person" not in TEACHERS:
    TEACHERS.register("person", "inquire_opt.teach.session:PersonTeacher")

#: how sessions get their agents: in turn, or balanced in seeded blocks
ASSIGNMENTS = ("rotate", "balanced")
#: the seed key of the balanced assignment's permutations, ``(SeedKey.ASSIGNMENT, block)`` under the study's seed
_ASSIGN_KEY = SeedKey.ASSIGNMENT

#: what a participant reads, set per study (``teach --consent FILE`` and the like); empty: the defaults
TEXT_KEYS = ("consent", "instructions", "thanks", "completion_code", "hide_belief", "practice")


def new_token() -> str:
    """An unguessable link token (192 random bits)."""
    return secrets.token_urlsafe(24)


def study_config(
    domain: str,
    *,
    agents=("inquire",),
    n_trajectories: int = 1000,
    n_weights: int = 100,
    n_queries: int = 20,
    n_test_states: int = 3,
    **options: Any,
) -> ExperimentConfig:
    """A study's resolved configuration: an experiment whose runs are the participants.

    Performance is the sample-set metric (``performance="samples"``: no optimiser per
    answer); distance and performance are measured against the domain's reference
    weights of task 0 (what participants are asked to teach; see the README).  The teacher is
    ``"person"``: the app gives each session its :class:`~inquire_opt.teach.session.PersonTeacher`."""
    options.setdefault("performance", "samples")
    config = ExperimentConfig(
        domain=domain,
        agents=tuple(agents),
        n_trajectories=n_trajectories,
        n_weights=n_weights,
        n_queries=n_queries,
        n_test_states=n_test_states,
        runs=1,
        teacher="person",
        **options,
    ).resolve()
    return config


def assign_agent(agents, run: int, seed: int, assignment: str = "rotate") -> str:
    """The agent of session ``run``: ``"rotate"`` gives ``agents[run % A]``; ``"balanced"``
    permutes the agents afresh in every block of ``A`` sessions (seed ``(11, block)``), so after
    every whole block each agent has as many sessions, and the order is not guessable."""
    agents = tuple(agents)
    if assignment == "rotate":
        return agents[run % len(agents)]
    if assignment == "balanced":
        block, place = divmod(run, len(agents))
        return agents[int(rng_for(seed, _ASSIGN_KEY, block).permutation(len(agents))[place])]
    raise ConfigurationError(f"assignment must be one of {', '.join(ASSIGNMENTS)}, got {assignment!r}")


def config_changes(old: Any, new: Any, path: str = "") -> str:
    """What differs between two JSON configurations, as ``key old -> new`` (empty: nothing)."""
    if isinstance(old, dict) and isinstance(new, dict):
        parts = [
            config_changes(old.get(k), new.get(k), f"{path}.{k}" if path else str(k))
            for k in sorted(set(old) | set(new))
        ]
        return "; ".join(p for p in parts if p)
    if old == new:
        return ""
    return f"{path or 'value'} {json.dumps(old, default=str)[:60]} -> {json.dumps(new, default=str)[:60]}"


_SESSION_COLUMNS = "token, study, run, agent, label, created, finished, withdrawn"


@dataclass(frozen=True)
class SessionRow:
    token: str
    study: str
    run: int
    agent: str
    label: str
    created: float
    finished: float | None
    withdrawn: float | None = None


class Store:
    """The SQLite file of a study app; safe to use from several threads (one connection, a lock)."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        if self.path.is_dir():
            raise ConfigurationError(
                f"the study database {str(self.path)!r} is a directory; give a file, "
                f"e.g. {str(self.path / 'teach.sqlite')!r}"
            )
        self._lock = threading.RLock()
        try:
            self._db = sqlite3.connect(str(self.path), check_same_thread=False, isolation_level=None, timeout=30)
            tables = {r[0] for r in self._db.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
            if tables and "studies" not in tables:
                self._db.close()
                raise ConfigurationError(
                    f"{str(self.path)!r} is an SQLite database of something else (tables "
                    f"{', '.join(sorted(tables)[:5])}), not a study database"
                )
            self._db.execute("PRAGMA journal_mode=WAL")
            self._db.execute("PRAGMA synchronous=FULL")
            self._db.execute("PRAGMA foreign_keys=ON")
            self._db.executescript(_SCHEMA)
            columns = {r[1] for r in self._db.execute("PRAGMA table_info(sessions)")}
            if "withdrawn" not in columns:  # a database of an earlier version
                self._db.execute("ALTER TABLE sessions ADD COLUMN withdrawn REAL")
        except sqlite3.DatabaseError as exc:
            raise ConfigurationError(f"{str(self.path)!r} is not an SQLite study database ({exc})") from None

    def close(self) -> None:
        with self._lock:
            self._db.close()

    def _rows(self, sql: str, args: tuple = ()) -> list[tuple]:
        with self._lock:
            return self._db.execute(sql, args).fetchall()

    def _write(self, sql: str, args: tuple = ()) -> int:
        with self._lock:
            self._db.execute("BEGIN IMMEDIATE")
            try:
                cur = self._db.execute(sql, args)
                self._db.execute("COMMIT")
            except BaseException:
                self._db.execute("ROLLBACK")
                raise
            return cur.rowcount

    # ------------------------------------------------------------------ studies
    def create_study(self, name: str, config: ExperimentConfig) -> str:
        """Create study ``name`` (its researcher token is returned); an existing study
        with the same configuration is kept, one with another is an error."""
        if not name or not all(c.isalnum() or c in "-_." for c in name):
            raise ConfigurationError(f"a study name is letters, digits, '-', '_' or '.', got {name!r}")
        body = json.dumps(config.to_json(), sort_keys=True, default=jsonable)
        found = self._rows("SELECT config, researcher_token FROM studies WHERE name = ?", (name,))
        if found:
            changed = config_changes(json.loads(found[0][0]), json.loads(body))
            if changed:
                raise ConfigurationError(
                    f"study {name!r} exists in {self.path} with another configuration "
                    f"({changed}); choose another study name or keep its settings"
                )
            return found[0][1]
        token = new_token()
        self._write("INSERT INTO studies VALUES (?, ?, ?, ?)", (name, body, token, time.time()))
        return token

    def study_names(self) -> list[str]:
        return [r[0] for r in self._rows("SELECT name FROM studies ORDER BY created")]

    def study(self, name: str) -> ExperimentConfig:
        found = self._rows("SELECT config FROM studies WHERE name = ?", (name,))
        if not found:
            raise ConfigurationError(f"no study {name!r} in {self.path}; it has {self.study_names() or 'none'}")
        return ExperimentConfig.from_json(json.loads(found[0][0]))

    def researcher_token(self, name: str) -> str:
        self.study(name)
        return self._rows("SELECT researcher_token FROM studies WHERE name = ?", (name,))[0][0]

    def study_of_researcher(self, token: str) -> str | None:
        found = self._rows("SELECT name FROM studies WHERE researcher_token = ?", (token,))
        return found[0][0] if found else None

    # ----------------------------------------------------------------- sessions
    def create_session(self, study: str, label: str = "") -> SessionRow:
        """A new participant: the next run index, its agent by the study's assignment
        (:func:`assign_agent`)."""
        config = self.study(study)
        assignment = self.design(study).get("assignment", "rotate")
        with self._lock:
            run = self._rows("SELECT COALESCE(MAX(run) + 1, 0) FROM sessions WHERE study = ?", (study,))[0][0]
            agent = assign_agent(config.agents, run, config.seed, assignment)
            token = new_token()
            self._write(
                "INSERT INTO sessions (token, study, run, agent, label, created) VALUES (?, ?, ?, ?, ?, ?)",
                (token, study, run, agent, str(label)[:80], time.time()),
            )
        created = self.session(token)
        if created is None:  # written just above: gone only when the database was changed under us
            raise ConfigurationError(f"session {run} of study {study!r} vanished from {self.path} as it was made")
        return created

    def session(self, token: str) -> SessionRow | None:
        found = self._rows(f"SELECT {_SESSION_COLUMNS} FROM sessions WHERE token = ?", (str(token),))
        return SessionRow(*found[0]) if found else None

    def sessions(self, study: str) -> list[SessionRow]:
        rows = self._rows(f"SELECT {_SESSION_COLUMNS} FROM sessions WHERE study = ? ORDER BY run", (study,))
        return [SessionRow(*r) for r in rows]

    def withdraw_session(self, token: str) -> bool:
        """Close a session: its link answers nothing more and the export leaves it out (its
        answers are kept); False when there is no such session or it was withdrawn before."""
        return (
            self._write("UPDATE sessions SET withdrawn = ? WHERE token = ? AND withdrawn IS NULL", (time.time(), token))
            > 0
        )

    def delete_session(self, token: str) -> bool:
        """Remove a session with its answers and times (one transaction); False when there is none."""
        with self._lock:
            self._db.execute("BEGIN IMMEDIATE")
            try:
                for table in ("answers", "shown", "consents", "practice"):
                    self._db.execute(f"DELETE FROM {table} WHERE token = ?", (token,))
                gone = self._db.execute("DELETE FROM sessions WHERE token = ?", (token,)).rowcount
                self._db.execute("COMMIT")
            except BaseException:
                self._db.execute("ROLLBACK")
                raise
        return gone > 0

    # ------------------------------------------------------------------ designs
    def set_design(self, study: str, design: dict) -> None:
        """How ``study``'s sessions get their agents and the study file it came from."""
        if design.get("assignment", "rotate") not in ASSIGNMENTS:
            raise ConfigurationError(
                f"assignment must be one of {', '.join(ASSIGNMENTS)}, got {design.get('assignment')!r}"
            )
        self._write("INSERT OR REPLACE INTO designs VALUES (?, ?)", (study, json.dumps(design, sort_keys=True)))

    def design(self, study: str) -> dict:
        found = self._rows("SELECT design FROM designs WHERE study = ?", (study,))
        return json.loads(found[0][0]) if found else {}

    def finish(self, token: str, records: list[dict], timing: dict) -> None:
        self._write(
            "UPDATE sessions SET finished = ?, records = ?, timing = ? WHERE token = ? AND finished IS NULL",
            (time.time(), json.dumps(records, default=jsonable), json.dumps(timing, default=jsonable), token),
        )

    def results(self, token: str) -> tuple[list[dict], dict] | None:
        found = self._rows("SELECT records, timing FROM sessions WHERE token = ? AND finished IS NOT NULL", (token,))
        return (json.loads(found[0][0]), json.loads(found[0][1])) if found else None

    # ------------------------------------------------------------------ answers
    def answers(self, token: str) -> list[dict]:
        rows = self._rows(
            "SELECT k, interaction, answer, ready_at, viewed_at, answered_at FROM answers WHERE token = ? ORDER BY k",
            (token,),
        )
        return [
            {"k": k, "interaction": i, "answer": json.loads(a), "ready_at": r, "viewed_at": v, "answered_at": t}
            for k, i, a, r, v, t in rows
        ]

    def count_answers(self, token: str) -> int:
        return self._rows("SELECT COUNT(*) FROM answers WHERE token = ?", (token,))[0][0]

    def save_answer(self, token: str, k: int, interaction: str, answer: Any) -> None:
        """Commit answer ``k`` (1-based) of a session; it must be the next one."""
        with self._lock:
            have = self.count_answers(token)
            if k != have + 1:
                raise ConfigurationError(f"answer {k} of a session that has {have} answers")
            shown = self._rows("SELECT ready_at, viewed_at FROM shown WHERE token = ? AND k = ?", (token, k))
            ready, viewed = shown[0] if shown else (None, None)
            self._write(
                "INSERT INTO answers VALUES (?, ?, ?, ?, ?, ?, ?)",
                (token, k, interaction, json.dumps(answer, default=jsonable), ready, viewed, time.time()),
            )

    def mark_ready(self, token: str, k: int) -> None:
        """Query ``k`` is computed and can be shown (the first time counts; nothing for a deleted session)."""
        self._write(
            "INSERT OR IGNORE INTO shown (token, k, ready_at) SELECT ?, ?, ? "
            "WHERE EXISTS (SELECT 1 FROM sessions WHERE token = ?)",
            (token, k, time.time(), token),
        )

    def set_texts(self, study: str, texts: dict) -> None:
        """The participant's texts of ``study`` (keys of :data:`TEXT_KEYS`; others are an error)."""
        unknown = sorted(set(texts) - set(TEXT_KEYS))
        if unknown:
            raise ConfigurationError(f"unknown study text {unknown[0]!r}; known: {', '.join(TEXT_KEYS)}")
        self._write("INSERT OR REPLACE INTO texts VALUES (?, ?)", (study, json.dumps(texts, sort_keys=True)))

    def texts(self, study: str) -> dict:
        found = self._rows("SELECT texts FROM texts WHERE study = ?", (study,))
        return json.loads(found[0][0]) if found else {}

    def consent(self, token: str) -> None:
        self._write("INSERT OR IGNORE INTO consents VALUES (?, ?)", (token, time.time()))

    def consented(self, token: str) -> float | None:
        found = self._rows("SELECT at FROM consents WHERE token = ?", (token,))
        return found[0][0] if found else None

    def save_practice(self, token: str, interaction: str, answer: Any, viewed_at: float | None) -> None:
        """Commit the practice question's answer (once; the learner never reads it)."""
        self._write(
            "INSERT OR IGNORE INTO practice VALUES (?, ?, ?, ?, ?)",
            (token, interaction, json.dumps(answer, default=jsonable), viewed_at, time.time()),
        )

    def practice_answer(self, token: str) -> dict | None:
        found = self._rows("SELECT interaction, answer, viewed_at, answered_at FROM practice WHERE token = ?", (token,))
        if not found:
            return None
        interaction, answer, viewed, answered = found[0]
        return {"interaction": interaction, "answer": json.loads(answer), "viewed_at": viewed, "answered_at": answered}

    def mark_viewed(self, token: str, k: int) -> None:
        self._write(
            "UPDATE shown SET viewed_at = ? WHERE token = ? AND k = ? AND viewed_at IS NULL", (time.time(), token, k)
        )
