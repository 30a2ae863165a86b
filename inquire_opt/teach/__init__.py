"""A person as the teacher: ``inquire-opt teach``, a browser study app, and a terminal teacher.

- :mod:`~inquire_opt.teach.study`: studies, participant sessions and answers in SQLite (WAL);
- :mod:`~inquire_opt.teach.session`: a participant's learning run (``run_unit`` itself) with
  a :class:`PersonTeacher`, in a thread, resumable by replay from the seed;
- :mod:`~inquire_opt.teach.views` and :mod:`~inquire_opt.teach.draw`: how trajectories are
  shown (SVG curves, the pizza, the lander's rendered frames) and edited;
- :mod:`~inquire_opt.teach.answers`: checking a person's answers (4xx with a message);
- :mod:`~inquire_opt.teach.app` and :mod:`~inquire_opt.teach.pages`: the Starlette app;
- :mod:`~inquire_opt.teach.export`: a study as a run folder; :mod:`~inquire_opt.teach.terminal`.

Needs the ``teach`` extra (``pip install "inquire-opt[teach]"``: Starlette, uvicorn, Jinja2, Pillow).
"""
