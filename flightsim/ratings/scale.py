"""The thesis's motion rating scale and pilot questionnaire (Fig. 5.1), as data.

Each attribute is rated 1 to 5; the words at each end are the thesis's anchors, paraphrased.
Every attribute but amplitude runs from best (1) to worst (5); amplitude runs from "no motion
felt" (1) to "twice the motion expected or more" (5), so a correct amplitude sits in the middle
(``flightsim.sweep.validation.MAGNITUDE_ATTRIBUTES`` reads it that way).

Questions 1 to 6 take yes or no, with an optional remark after it ("yes, it helped"); question 7
(what the current favourite does better) is asked only when question 6 was answered no, and is
"n/a" otherwise, as the thesis's tables record it.
"""

from __future__ import annotations

from typing import NamedTuple

RATING_MIN, RATING_MAX = 1, 5


class Attribute(NamedTuple):
    key: str          # as the validation names it: column pilot_<key>
    label: str
    low: str          # what a 1 means
    high: str         # what a 5 means


ATTRIBUTES = (
    Attribute("smoothness", "Smoothness", "extremely smooth, no bumps or jerks",
              "extremely jerky, at the limit of tolerance"),
    Attribute("sense", "Sense", "definitely correct, as in the aircraft", "totally reversed"),
    Attribute("amplitude", "Amplitude", "no motion felt", "twice the motion expected or more"),
    Attribute("phase_lag", "Phase lag", "none felt", "180 deg or more"),
    Attribute("discomfort", "Discomfort", "none felt", "cannot continue the manoeuvre"),
    Attribute("disorientation", "Disorientation", "none felt", "cannot perform the manoeuvre"),
    Attribute("overall", "Overall", "excellent", "extremely poor"),
)
"""Table 5.7's seven attributes, in its column order."""


class Question(NamedTuple):
    key: str
    text: str
    yes_no: bool      # answered yes or no (then an optional remark), else free text


QUESTIONS = (
    Question("q1", "Did the motion come at the right time against the visual and instrument cues?", True),
    Question("q2", "Was the size of the motion right against the visual and instrument cues?", True),
    Question("q3", "Did any motion distract you?", True),
    Question("q4", "Did the motion help you fly the task?", True),
    Question("q5", "Did the motion add to the simulation?", True),
    Question("q6", "Is this configuration your favourite so far?", True),
    Question("q7", "What does your current favourite do better?", False),
)
"""Table 5.8's seven questions, in its order."""
FAVOURITE, BETTER = "q6", "q7"
"""Question 7 follows only a "no" to question 6."""
NOT_ASKED = "n/a"

RECORD = "ratings"
"""The MCAP metadata record that holds a flight's ratings: every attribute's key ("1".."5"), every
question's key (its answer), ``rated_utc``."""
