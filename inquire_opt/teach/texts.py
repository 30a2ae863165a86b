"""What a participant reads when the researcher writes nothing of their own: the consent, the
instructions (the task's goal in plain words, from the domain's view), and the app's icon."""

from __future__ import annotations

from inquire_opt.teach.views import View

__all__ = ["DEFAULT_CONSENT", "default_instructions", "FAVICON"]

#: the app's icon (a robot's head), so no page asks for a missing /favicon.ico
FAVICON = (b'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 16 16"><rect x="2" y="4" width="12" height="10" '
           b'rx="2" fill="#234"/><circle cx="6" cy="9" r="1.5" fill="#fff"/><circle cx="10" cy="9" r="1.5" '
           b'fill="#fff"/><rect x="7" y="1" width="2" height="3" fill="#234"/></svg>')

#: what the study asks of the participant when the researcher gives no consent text of their own
DEFAULT_CONSENT = ("This study records your answers and how long each one takes; it records no name and nothing "
                   "else about you. You can stop at any time by closing this page, and you may skip any question.")


def default_instructions(view: View, total: int) -> str:
    """The default instructions: the task's goal in plain words (the view's) and how to answer."""
    return (f"{view.goal}\n\nYou will answer {total} questions. Each shows one or more ways the robot could do the "
            "task and asks you about them: which is better, whether one is good, or to show or improve one. "
            "Answer by what you think does the task best; there are no wrong answers. If you cannot answer a "
            "question, skip it.")
