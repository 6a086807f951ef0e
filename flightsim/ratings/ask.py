"""Asking the rating scale and the questionnaire, one line an answer, re-asking on a bad one."""

from __future__ import annotations

import sys
from collections.abc import Callable

from flightsim.errors import FlightsimError
from flightsim.ratings.scale import ATTRIBUTES, BETTER, FAVOURITE, NOT_ASKED, QUESTIONS, RATING_MAX, RATING_MIN


def rating(text: str) -> int | None:
    """A rating typed as a whole number from 1 to 5, else None."""
    text = text.strip()
    if not text.isdigit() or not RATING_MIN <= int(text) <= RATING_MAX:
        return None
    return int(text)


def yes_no(text: str) -> str | None:
    """``yes`` or ``no`` (``y``, ``n``, any case) with the remark after it, normalised to
    ``yes``/``no`` or ``yes, REMARK``; None if the line does not start with either."""
    text = text.strip()
    word, _, rest = text.replace(",", " ", 1).partition(" ")
    answer = {"y": "yes", "yes": "yes", "n": "no", "no": "no"}.get(word.lower())
    if answer is None:
        return None
    rest = rest.strip(" ,;:-")
    return f"{answer}, {rest}" if rest else answer


def ask(readline: Callable[[], str] | None = None, say: Callable[[str], None] | None = None) -> dict[str, str]:
    """The seven ratings and the answers, asked one by one (``say`` a prompt, ``readline`` the
    answer); a bad answer is named and asked again. Returns the ratings record (strings).
    Raises ``FlightsimError`` if the input ends first (nothing is stored then)."""
    readline = readline or sys.stdin.readline
    say = say or (lambda s: print(s, file=sys.stderr, flush=True))

    def get(prompt: str, parse: Callable[[str], object], what: str, hint: str):
        while True:
            say(prompt)
            line = readline()
            if not line:
                raise FlightsimError(f"ratings: the input ended at {what}; nothing was stored")
            value = parse(line)
            if value is not None:
                return value
            say(f"  not an answer to {what}: {line.strip()!r}; {hint}")

    out: dict[str, str] = {}
    say(f"Rate the motion, {RATING_MIN} to {RATING_MAX} for each attribute:")
    for a in ATTRIBUTES:
        out[a.key] = str(get(f"{a.label} ({RATING_MIN} {a.low} ... {RATING_MAX} {a.high}): ", rating, a.label,
                             f"give a whole number from {RATING_MIN} to {RATING_MAX}"))
    say("Questions (1 to 6: yes or no, then a remark if you like):")
    for i, q in enumerate(QUESTIONS, start=1):
        if q.key == BETTER and out[FAVOURITE].startswith("yes"):
            out[q.key] = NOT_ASKED
        elif q.yes_no:
            out[q.key] = get(f"{i}. {q.text} ", yes_no, f"question {i}", "start with yes or no")
        else:
            out[q.key] = get(f"{i}. {q.text} ", lambda s: s.strip() or None, f"question {i}", "type a few words")
    return out
